"""Shapes for initial regions and embedded solids (set-up time, NumPy).

All lengths are in metres, in the grid's own coordinates: (x, y) in 2D planar, (r, z) in
axisymmetric mode (r >= 0 is the distance from the symmetry axis, z is vertical) and
(x, y, z) in 3D.  The last coordinate is always the vertical one.  Every shape is a closed
point set (its boundary belongs to it).

Shapes are frozen dataclasses; :func:`shape_from_spec` builds them from the plain dicts the
case-file layer produces, e.g. ``{"shape": "box", "lo": [0, 0], "hi": [1, 0.5]}``:

=========  ==================================================================  ===============
shape      keys                                                                 dimensions
=========  ==================================================================  ===============
box        lo, hi (one number per axis, hi > lo)                                2D, axisym, 3D
polygon    points: [[x, y], ...] (>= 3, simple, either orientation)             2D, axisym
sphere     center (one number per axis), radius > 0                              2D (a disk),
           (axisymmetric: the center must lie on the axis, center[0] = 0)        axisym, 3D
cylinder   radius > 0, z = [z_lo, z_hi] (optional: unbounded),                   axisym, 3D
           center = [x, y] in 3D (vertical axis); omit it (or [0]) in axisym
below      level: everything with vertical coordinate <= level                  2D, axisym, 3D
plane      point, normal: the half-space (x - point) . normal <= 0              2D, axisym, 3D
           (as a solid, the normal points into the fluid)
ring       r_inner >= 0, r_outer > r_inner, z = [z_lo, z_hi] (optional);         axisym, 3D
           3D: center = [x, y] of the vertical axis
=========  ==================================================================  ===============

Invalid specs raise ``ValueError`` with a one-line message naming the key.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Union

import numpy as np

__all__ = [
    "Box", "Polygon", "Sphere", "Cylinder", "Below", "Plane", "Ring", "Shape",
    "SHAPE_NAMES", "shape_from_spec", "shapes_from_specs", "polygon_signed_area",
]

_INF = math.inf


def polygon_signed_area(points) -> float:
    """Signed area (m^2) of a closed polygon given as an (n, 2) array: > 0 if counter-clockwise."""
    p = np.asarray(points, dtype=float)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _pts(points) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim == 1:
        p = p[None, :]
    return p


# --------------------------------------------------------------------------------------
# shape dataclasses
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Box:
    """Axis-aligned box lo <= x <= hi (m); entries may be +-inf."""
    lo: tuple[float, ...]
    hi: tuple[float, ...]

    def __post_init__(self):
        object.__setattr__(self, "lo", tuple(float(v) for v in self.lo))
        object.__setattr__(self, "hi", tuple(float(v) for v in self.hi))
        if len(self.lo) != len(self.hi) or any(not h > l for l, h in zip(self.lo, self.hi)):
            raise ValueError(f"box: need len(lo) == len(hi) and hi > lo on every axis (got lo={self.lo}, hi={self.hi})")

    @property
    def ndim(self) -> int:
        return len(self.lo)

    def contains(self, points) -> np.ndarray:
        """Boolean mask of the points (array (..., ndim), m) inside the closed box."""
        p = _pts(points)
        return np.all((p >= np.asarray(self.lo)) & (p <= np.asarray(self.hi)), axis=-1)


@dataclass(frozen=True)
class Polygon:
    """Simple 2D polygon (m), possibly non-convex; in axisymmetric mode in the (r, z) plane
    (any part at r < 0 is ignored by the grid routines).

    Vertices are stored counter-clockwise, without a repeated last point; construction
    raises ValueError for fewer than 3 distinct or collinear points and for crossing or
    touching edges.
    """
    points: tuple[tuple[float, float], ...]

    def __post_init__(self):
        p = np.asarray(self.points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
            raise ValueError("polygon: 'points' must be a list of at least 3 [x, y] pairs")
        p = _dedupe(p)
        dv = p - p[0]
        k = int(np.argmax(np.sum(dv * dv, axis=1)))
        if p.shape[0] < 3 or np.all(dv[:, 0] * dv[k, 1] - dv[:, 1] * dv[k, 0] == 0):
            raise ValueError("polygon: 'points' enclose no area (need >= 3 distinct, non-collinear points)")
        if _segments_intersect(p):
            raise ValueError("polygon: 'points' must describe a simple polygon (edges may not cross or touch)")
        if polygon_signed_area(p) < 0:
            p = p[::-1]
        object.__setattr__(self, "points", tuple((float(x), float(y)) for x, y in p))

    ndim = 2

    @property
    def array(self) -> np.ndarray:
        return np.asarray(self.points, dtype=float)

    @property
    def area(self) -> float:
        return polygon_signed_area(self.array)

    def contains(self, points) -> np.ndarray:
        """Boolean mask of the points (..., 2) inside (even-odd rule; boundary points may go either way)."""
        q = _pts(points)
        x, y = q[..., 0], q[..., 1]
        v = self.array
        inside = np.zeros(x.shape, dtype=bool)
        for (xa, ya), (xb, yb) in zip(v, np.roll(v, -1, axis=0)):
            cond = (ya > y) != (yb > y)
            with np.errstate(divide="ignore", invalid="ignore"):
                xc = xa + (y - ya) * (xb - xa) / (yb - ya)
            inside ^= cond & (x < xc)
        return inside


@dataclass(frozen=True)
class Sphere:
    """Ball |x - center| <= radius (m): a disk in 2D planar; in axisymmetric mode center = (0, z_c)."""
    center: tuple[float, ...]
    radius: float

    def __post_init__(self):
        object.__setattr__(self, "center", tuple(float(v) for v in self.center))
        object.__setattr__(self, "radius", float(self.radius))
        if not self.radius > 0:
            raise ValueError(f"sphere: 'radius' must be > 0 (got {self.radius})")

    @property
    def ndim(self) -> int:
        return len(self.center)

    def contains(self, points) -> np.ndarray:
        p = _pts(points)
        return np.sum((p - np.asarray(self.center)) ** 2, axis=-1) <= self.radius ** 2


@dataclass(frozen=True)
class Cylinder:
    """Vertical cylinder: horizontal distance to the axis <= radius, z[0] <= z <= z[1] (m).

    ``center`` is (x, y) in 3D and (0.0,) in axisymmetric mode (then the shape is r <= radius).
    """
    center: tuple[float, ...]
    radius: float
    z: tuple[float, float] = (-_INF, _INF)

    def __post_init__(self):
        object.__setattr__(self, "center", tuple(float(v) for v in self.center))
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "z", (float(self.z[0]), float(self.z[1])))
        if not self.radius > 0:
            raise ValueError(f"cylinder: 'radius' must be > 0 (got {self.radius})")
        if not self.z[1] > self.z[0]:
            raise ValueError(f"cylinder: 'z' must be [z_lo, z_hi] with z_hi > z_lo (got {list(self.z)})")
        if len(self.center) not in (1, 2):
            raise ValueError("cylinder: 'center' is [x, y] in 3D or [0] in axisymmetric mode")

    @property
    def ndim(self) -> int:
        return len(self.center) + 1

    def contains(self, points) -> np.ndarray:
        p = _pts(points)
        d2 = np.sum((p[..., :-1] - np.asarray(self.center)) ** 2, axis=-1)
        return (d2 <= self.radius ** 2) & (p[..., -1] >= self.z[0]) & (p[..., -1] <= self.z[1])


@dataclass(frozen=True)
class Ring:
    """Annulus r_inner <= (horizontal distance to the axis) <= r_outer, z[0] <= z <= z[1] (m).

    ``center`` is (0.0,) in axisymmetric mode and the (x, y) of the vertical axis in 3D.
    """
    r_inner: float
    r_outer: float
    z: tuple[float, float] = (-_INF, _INF)
    center: tuple[float, ...] = (0.0,)

    def __post_init__(self):
        object.__setattr__(self, "r_inner", float(self.r_inner))
        object.__setattr__(self, "r_outer", float(self.r_outer))
        object.__setattr__(self, "z", (float(self.z[0]), float(self.z[1])))
        object.__setattr__(self, "center", tuple(float(v) for v in self.center))
        if not (self.r_inner >= 0 and self.r_outer > self.r_inner):
            raise ValueError(f"ring: need 0 <= r_inner < r_outer (got {self.r_inner}, {self.r_outer})")
        if not self.z[1] > self.z[0]:
            raise ValueError(f"ring: 'z' must be [z_lo, z_hi] with z_hi > z_lo (got {list(self.z)})")
        if len(self.center) not in (1, 2):
            raise ValueError("ring: 'center' is [x, y] in 3D or [0] in axisymmetric mode")

    @property
    def ndim(self) -> int:
        return len(self.center) + 1

    def contains(self, points) -> np.ndarray:
        p = _pts(points)
        d2 = np.sum((p[..., :-1] - np.asarray(self.center)) ** 2, axis=-1)
        return ((d2 <= self.r_outer ** 2) & (d2 >= self.r_inner ** 2)
                & (p[..., -1] >= self.z[0]) & (p[..., -1] <= self.z[1]))


@dataclass(frozen=True)
class Below:
    """Half-space: vertical (last) coordinate <= level (m)."""
    level: float

    def __post_init__(self):
        object.__setattr__(self, "level", float(self.level))

    def contains(self, points) -> np.ndarray:
        return _pts(points)[..., -1] <= self.level


@dataclass(frozen=True)
class Plane:
    """Half-space (x - point) . normal <= 0 (m); ``normal`` is stored as a unit vector.

    As a solid, the normal points out of the solid, into the fluid.
    """
    point: tuple[float, ...]
    normal: tuple[float, ...]

    def __post_init__(self):
        n = np.asarray(self.normal, dtype=float)
        if len(self.point) != n.size:
            raise ValueError("plane: 'point' and 'normal' must have the same length")
        nn = float(np.sqrt(np.sum(n * n)))
        if not nn > 0 or not np.isfinite(nn):
            raise ValueError(f"plane: 'normal' must be a finite non-zero vector (got {list(self.normal)})")
        object.__setattr__(self, "point", tuple(float(v) for v in self.point))
        object.__setattr__(self, "normal", tuple(float(v) for v in n / nn))

    @property
    def ndim(self) -> int:
        return len(self.point)

    @property
    def offset(self) -> float:
        """c in the form normal . x <= c (m)."""
        return float(np.dot(self.normal, self.point))

    def contains(self, points) -> np.ndarray:
        return _pts(points) @ np.asarray(self.normal) <= self.offset


Shape = Union[Box, Polygon, Sphere, Cylinder, Below, Plane, Ring]


def _dedupe(p: np.ndarray) -> np.ndarray:
    """Drop consecutive duplicate vertices (and a closing copy of the first vertex)."""
    keep = np.any(p != np.roll(p, -1, axis=0), axis=1)
    return p[keep]


def _segments_intersect(p: np.ndarray) -> bool:
    """True if the closed polygon p (n, 2) is not simple."""
    n = p.shape[0]
    a = p
    b = np.roll(p, -1, axis=0)

    def orient(o, u, v):  # sign of the cross product (u - o) x (v - o)
        return np.sign((u[..., 0] - o[..., 0]) * (v[..., 1] - o[..., 1])
                       - (u[..., 1] - o[..., 1]) * (v[..., 0] - o[..., 0]))

    def on_seg(o, u, v):  # v collinear with o-u: is it within the bounding box of o-u?
        return ((np.minimum(o[..., 0], u[..., 0]) <= v[..., 0]) & (v[..., 0] <= np.maximum(o[..., 0], u[..., 0]))
                & (np.minimum(o[..., 1], u[..., 1]) <= v[..., 1]) & (v[..., 1] <= np.maximum(o[..., 1], u[..., 1])))

    # adjacent edges i, i+1 share b[i] = a[i+1]: they must not fold back onto each other
    c = b[(np.arange(n) + 1) % n]
    fold = (orient(a, b, c) == 0) & (np.sum((b - a) * (c - b), axis=1) < 0)
    if np.any(fold):
        return True
    if n < 4:
        return False
    # candidate pairs: edges whose bounding boxes overlap (sweep over x), tested in chunks
    xmin, xmax = np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0])
    ymin, ymax = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    order = np.argsort(xmin, kind="stable")
    xs = xmin[order]
    end = np.searchsorted(xs, xmax[order], side="right")
    cnt = np.maximum(end - (np.arange(n) + 1), 0)
    csum = np.cumsum(cnt)
    budget = 2_000_000
    pos = 0
    while pos < n:
        stop = int(np.searchsorted(csum, (csum[pos - 1] if pos else 0) + budget, side="right"))
        stop = max(stop, pos + 1)
        c = cnt[pos:stop]
        rows = np.repeat(np.arange(pos, stop), c)
        off = np.arange(rows.size) - np.repeat(np.cumsum(c) - c, c)
        i, j = order[rows], order[rows + 1 + off]
        keep = (ymin[i] <= ymax[j]) & (ymin[j] <= ymax[i])
        dij = np.abs(i - j)
        keep &= (dij != 1) & (dij != n - 1)
        i, j = i[keep], j[keep]
        pos = stop
        if i.size == 0:
            continue
        ai, bi, aj, bj = a[i], b[i], a[j], b[j]
        d1, d2 = orient(ai, bi, aj), orient(ai, bi, bj)
        d3, d4 = orient(aj, bj, ai), orient(aj, bj, bi)
        cross = (d1 * d2 < 0) & (d3 * d4 < 0)
        touch = (((d1 == 0) & on_seg(ai, bi, aj)) | ((d2 == 0) & on_seg(ai, bi, bj))
                 | ((d3 == 0) & on_seg(aj, bj, ai)) | ((d4 == 0) & on_seg(aj, bj, bi)))
        if np.any(cross | touch):
            return True
    return False


# --------------------------------------------------------------------------------------
# spec dicts -> shapes
# --------------------------------------------------------------------------------------
SHAPE_NAMES = ("box", "polygon", "sphere", "cylinder", "below", "plane", "ring")

_REQUIRED = {
    "box": ("lo", "hi"), "polygon": ("points",), "sphere": ("center", "radius"),
    "cylinder": ("radius",), "below": ("level",), "plane": ("point", "normal"),
    "ring": ("r_inner", "r_outer"),
}
_OPTIONAL = {"cylinder": ("center", "z"), "ring": ("center", "z")}

#: keys of region specs that are not geometry (the case layer adds them); ignored by default
NON_GEOMETRY_KEYS = ("component", "velocity", "name", "label")


def _num(name: str, key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}: {key!r} must be a number (got {v!r})")
    f = float(v)
    if not math.isfinite(f):
        raise ValueError(f"{name}: {key!r} must be finite (got {v!r})")
    return f


def _vec(name: str, key: str, v: Any, n: int, what: str = "") -> tuple[float, ...]:
    if isinstance(v, (str, bytes)) or not isinstance(v, (list, tuple, np.ndarray)):
        raise ValueError(f"{name}: {key!r} must be a list of {n} numbers{what} (got {v!r})")
    if len(v) != n:
        raise ValueError(f"{name}: {key!r} must be a list of {n} numbers{what} (got {len(v)}: {list(v)!r})")
    return tuple(_num(name, f"{key}[{i}]", x) for i, x in enumerate(v))


def _zpair(name: str, spec: Mapping, key: str = "z") -> tuple[float, float]:
    if key not in spec:
        return (-_INF, _INF)
    z = _vec(name, key, spec[key], 2, " [z_lo, z_hi]")
    if not z[1] > z[0]:
        raise ValueError(f"{name}: {key!r} must be [z_lo, z_hi] with z_hi > z_lo (got {list(z)})")
    return z


def shape_from_spec(spec: Mapping[str, Any], ndim: int, axisymmetric: bool = False,
                    ignore: Iterable[str] = NON_GEOMETRY_KEYS) -> Shape:
    """Build a shape from a plain dict (see the module docstring for the keys).

    ``ndim`` (2 or 3) and ``axisymmetric`` describe the grid the shape is meant for; keys in
    ``ignore`` (by default the non-geometry keys of region specs) are skipped, any other
    unknown key is an error.  Raises ``ValueError`` with a one-line message.
    """
    if ndim not in (2, 3):
        raise ValueError(f"ndim must be 2 or 3 (got {ndim!r})")
    if axisymmetric and ndim != 2:
        raise ValueError("axisymmetric shapes are 2D (r, z)")
    if not isinstance(spec, Mapping):
        raise ValueError(f"a shape spec must be a table/dict with a 'shape' key (got {type(spec).__name__})")
    if "shape" not in spec:
        raise ValueError(f"shape spec: missing key 'shape'; allowed: {', '.join(SHAPE_NAMES)}")
    name = spec["shape"]
    if name not in SHAPE_NAMES:
        raise ValueError(f"shape spec: 'shape' = {name!r} is unknown; allowed: {', '.join(SHAPE_NAMES)}")
    ignore = set(ignore)
    req, opt = _REQUIRED[name], _OPTIONAL.get(name, ())
    allowed = ("shape",) + req + opt
    for k in spec:
        if k not in allowed and k not in ignore:
            raise ValueError(f"{name}: unknown key {k!r}; allowed keys: {', '.join(allowed)}")
    for k in req:
        if k not in spec:
            raise ValueError(f"{name}: missing key {k!r}; required keys: {', '.join(req)}")
    mode = "axisymmetric" if axisymmetric else f"{ndim}D"

    if name == "box":
        lo = _vec(name, "lo", spec["lo"], ndim)
        hi = _vec(name, "hi", spec["hi"], ndim)
        if any(not h > l for l, h in zip(lo, hi)):
            raise ValueError(f"box: 'hi' must be greater than 'lo' on every axis (got lo={list(lo)}, hi={list(hi)})")
        return Box(lo, hi)

    if name == "polygon":
        if ndim != 2:
            raise ValueError("polygon: 'shape' = 'polygon' is 2D only; in 3D use box, plane, below, sphere, "
                             "cylinder or ring")
        pts = spec["points"]
        if isinstance(pts, (str, bytes)) or not isinstance(pts, (list, tuple, np.ndarray)) or len(pts) < 3:
            raise ValueError(f"polygon: 'points' must be a list of at least 3 [x, y] pairs (got {pts!r})")
        p = np.array([_vec(name, f"points[{i}]", q, 2, " [x, y]") for i, q in enumerate(pts)])
        return Polygon(tuple(map(tuple, p)))  # checks: distinct, non-collinear, simple

    if name == "sphere":
        c = _vec(name, "center", spec["center"], ndim)
        r = _num(name, "radius", spec["radius"])
        if not r > 0:
            raise ValueError(f"sphere: 'radius' must be > 0 (got {r})")
        if axisymmetric and c[0] != 0.0:
            raise ValueError(f"sphere: 'center' must lie on the axis in axisymmetric mode, [0, z] "
                             f"(got r = {c[0]}); an off-axis sphere would be a torus")
        return Sphere(c, r)

    if name == "cylinder":
        r = _num(name, "radius", spec["radius"])
        if not r > 0:
            raise ValueError(f"cylinder: 'radius' must be > 0 (got {r})")
        z = _zpair(name, spec)
        if axisymmetric:
            if "center" in spec and spec["center"] is not None:
                c = spec["center"]
                ok = isinstance(c, (list, tuple, np.ndarray)) and len(c) == 1 and _num(name, "center[0]", c[0]) == 0.0
                if not ok:
                    raise ValueError(f"cylinder: 'center' must be omitted (or [0]) in axisymmetric mode: the "
                                     f"cylinder is r <= radius (got {c!r})")
            return Cylinder((0.0,), r, z)
        if ndim == 2:
            raise ValueError("cylinder: 'shape' = 'cylinder' needs a 3D or axisymmetric grid; in 2D planar use "
                             "a box (or a sphere for a disk)")
        if "center" not in spec or spec["center"] is None:
            raise ValueError("cylinder: missing key 'center'; a 3D cylinder needs center = [x, y] of its vertical axis")
        c = _vec(name, "center", spec["center"], 2, " [x, y]")
        return Cylinder(c, r, z)

    if name == "below":
        return Below(_num(name, "level", spec["level"]))

    if name == "plane":
        p = _vec(name, "point", spec["point"], ndim)
        n = _vec(name, "normal", spec["normal"], ndim)
        if not any(v != 0 for v in n):
            raise ValueError(f"plane: 'normal' must be a non-zero vector (got {list(n)})")
        return Plane(p, n)

    if name == "ring":
        a = _num(name, "r_inner", spec["r_inner"])
        b = _num(name, "r_outer", spec["r_outer"])
        if not a >= 0:
            raise ValueError(f"ring: 'r_inner' must be >= 0 (got {a})")
        if not b > a:
            raise ValueError(f"ring: 'r_outer' must exceed r_inner = {a} (got {b})")
        z = _zpair(name, spec)
        if axisymmetric:
            if "center" in spec and spec["center"] is not None:
                c = spec["center"]
                ok = isinstance(c, (list, tuple, np.ndarray)) and len(c) == 1 and _num(name, "center[0]", c[0]) == 0.0
                if not ok:
                    raise ValueError(f"ring: 'center' must be omitted (or [0]) in axisymmetric mode (got {c!r})")
            return Ring(a, b, z, (0.0,))
        if ndim == 2:
            raise ValueError("ring: 'shape' = 'ring' needs an axisymmetric (or 3D) grid; in 2D planar use two boxes")
        if "center" not in spec or spec["center"] is None:
            raise ValueError("ring: missing key 'center'; a 3D ring needs center = [x, y] of its vertical axis")
        c = _vec(name, "center", spec["center"], 2, " [x, y]")
        return Ring(a, b, z, c)

    raise AssertionError(mode)  # pragma: no cover


def shapes_from_specs(specs, ndim: int, axisymmetric: bool = False) -> tuple[Shape, ...]:
    """Build several shapes; a single dict or shape is accepted too.  Shapes pass through."""
    if isinstance(specs, Mapping) or _is_shape(specs):
        specs = [specs]
    return tuple(s if _is_shape(s) else shape_from_spec(s, ndim, axisymmetric) for s in specs)


def _is_shape(s) -> bool:
    return isinstance(s, (Box, Polygon, Sphere, Cylinder, Below, Plane, Ring))
