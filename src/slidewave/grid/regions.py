"""Cell and face fill fractions of shapes on a MAC grid (set-up time, NumPy).

``fill_fraction(grid, shape)`` is the fraction (dimensionless, in [0, 1]) of each cell's
volume inside the shape; ``face_fraction(grid, shape, d)`` the fraction of each face's area
(faces normal to axis d).  In axisymmetric mode both are r-weighted: the measure of a set S
is the integral of r dr dz over S (per radian), and on z-faces the integral of r dr.

Methods (all vectorised over cells):

* 2D shapes made of straight edges (polygon, box, below, plane; in axisymmetric mode also
  cylinder and ring, which are boxes in the (r, z) half-plane) are turned into one polygon
  and integrated exactly with Green's theorem, edge by edge and grid row by grid row: the
  area (or the first moment in r) of polygon ∩ cell is the contour integral of a clamped
  primitive along the polygon's edges.  Exact up to round-off, any polygon (non-convex too).
* 2D disks: exact circle/rectangle areas (quadrant areas combined by inclusion-exclusion);
  axisymmetric spheres: exact (the r-weighted measure of a ball slice is a clipped parabola).
* 3D box, below, plane: exact (for planes the cut volume of a box is integrated in closed
  form piece by piece; stable for normals with tiny components).
* 3D cylinder and ring: exact (circle/rectangle area times the z overlap).
* 3D sphere: faces exact (a face's slice of a ball is a disk); cut cells by Gauss-Legendre
  quadrature in z of the exact slice areas, split at every height where the slice changes
  topology and with an end-point clustering map (14 points per piece): ~1e-13 per cell.

Faces lying on a shape's boundary (e.g. a box edge on a grid line) count as inside: the
shapes are closed sets.  Coordinates within ``SNAP_COORD * dx`` of a grid line are moved onto
it first, so that such coincidences are decided exactly.  Fractions within ``SNAP`` of 0 or 1
are set to 0 or 1.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from .mac import Grid
from .shapes import (Below, Box, Cylinder, Plane, Polygon, Ring, Shape, Sphere, shape_from_spec,
                     _is_shape)

__all__ = ["fill_fraction", "face_fraction", "polygon_of", "SNAP", "SNAP_COORD"]

SNAP = 1e-13        #: fractions this close to 0 or 1 are set to 0 or 1 (round-off)
SNAP_COORD = 1e-10  #: polygon vertices this close to a grid line (relative to dx) are put on it

_CHUNK = 1 << 21    # elements per temporary array in the vectorised loops


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------
def fill_fraction(grid: Grid, shape: Shape | Mapping) -> np.ndarray:
    """Fraction of each cell's volume inside ``shape``; array of ``grid.shape`` in [0, 1].

    ``shape`` is a shape object or a spec dict (see :mod:`slidewave.grid.shapes`).  In
    axisymmetric mode the fraction is r-weighted (fraction of the cell's integral of r dr dz).
    """
    shape = _coerce(grid, shape)
    if grid.ndim == 2:
        if isinstance(shape, Sphere):
            f = _sphere_axi_cells(grid, shape) if grid.axisymmetric else _disk_cells(grid, shape)
        else:
            P = polygon_of(grid, shape)
            xn, yn = grid.nodes(0), grid.nodes(1)
            m = _poly_cells(P, xn, yn, grid.axisymmetric)
            f = m / _cell_measure2d(grid)
    else:
        f = _cells3d(grid, shape)
    return _finish(f)


def face_fraction(grid: Grid, shape: Shape | Mapping, d: int) -> np.ndarray:
    """Fraction of the area of each face normal to axis ``d`` inside ``shape`` (closed set).

    Array of ``grid.face_shape(d)`` in [0, 1]; r-weighted on z-faces in axisymmetric mode.
    A face lying on the shape's boundary counts as inside.
    """
    shape = _coerce(grid, shape)
    if not 0 <= d < grid.ndim:
        raise ValueError(f"axis d must be in [0, {grid.ndim - 1}] (got {d})")
    if grid.ndim == 2:
        if isinstance(shape, Sphere):
            f = _sphere_axi_faces(grid, shape, d) if grid.axisymmetric else _disk_faces(grid, shape, d)
        else:
            P = polygon_of(grid, shape)
            f = _poly_faces(P, grid, d)
    else:
        f = _faces3d(grid, shape, d)
    return _finish(f)


def polygon_of(grid: Grid, shape: Shape) -> np.ndarray:
    """Counter-clockwise polygon (n, 2) equal to a 2D straight-edged shape inside the grid.

    Unbounded shapes (below, plane, boxes with infinite sides) are cut to the grid's extent
    padded by two cells, so the extra edges lie outside the grid.  Vertices within
    ``SNAP_COORD * dx`` of a grid line are moved onto it.  An empty result has shape (0, 2).
    """
    if grid.ndim != 2:
        raise ValueError("polygon_of needs a 2D grid")
    pad = [2.0 * h for h in grid.dx]
    blo = np.array([grid.lo[0] - pad[0], grid.lo[1] - pad[1]])
    bhi = np.array([grid.hi[0] + pad[0], grid.hi[1] + pad[1]])
    if isinstance(shape, Polygon):
        P = shape.array.copy()
    elif isinstance(shape, Box):
        lo = np.maximum(np.asarray(shape.lo), blo)
        hi = np.minimum(np.asarray(shape.hi), bhi)
        P = _rect(lo, hi) if np.all(hi > lo) else np.zeros((0, 2))
    elif isinstance(shape, Below):
        top = min(shape.level, bhi[1])
        P = _rect(blo, np.array([bhi[0], top])) if top > blo[1] else np.zeros((0, 2))
    elif isinstance(shape, Plane):
        P = _clip_halfplane(_rect(blo, bhi), np.asarray(shape.normal), shape.offset)
    elif isinstance(shape, Cylinder) and grid.axisymmetric:
        return polygon_of(grid, Box((-shape.radius, shape.z[0]), (shape.radius, shape.z[1])))
    elif isinstance(shape, Ring) and grid.axisymmetric:
        return polygon_of(grid, Box((shape.r_inner, shape.z[0]), (shape.r_outer, shape.z[1])))
    else:
        raise ValueError(f"{type(shape).__name__.lower()} is not a straight-edged 2D shape")
    if P.shape[0] == 0:
        return P
    P = _snap_vertices(P, grid)
    keep = np.any(P != np.roll(P, -1, axis=0), axis=1)
    P = P[keep]
    if P.shape[0] < 3:
        return np.zeros((0, 2))
    return P


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------
def _coerce(grid: Grid, shape) -> Shape:
    if isinstance(shape, Mapping):
        shape = shape_from_spec(shape, grid.ndim, grid.axisymmetric)
    if not _is_shape(shape):
        raise ValueError(f"expected a shape or a shape spec dict (got {type(shape).__name__})")
    _check_dims(grid, shape)
    return shape


def _check_dims(grid: Grid, s: Shape) -> None:
    nd, axi = grid.ndim, grid.axisymmetric
    name = type(s).__name__.lower()
    if isinstance(s, Polygon) and nd != 2:
        raise ValueError("polygon: polygons exist only on 2D grids")
    if isinstance(s, (Box, Sphere, Plane)) and s.ndim != nd:
        raise ValueError(f"{name}: has {s.ndim} coordinates but the grid is {nd}D")
    if isinstance(s, Sphere) and axi and s.center[0] != 0.0:
        raise ValueError("sphere: in axisymmetric mode the center must lie on the axis (r = 0)")
    if isinstance(s, (Cylinder, Ring)):
        if nd == 2 and not axi:
            raise ValueError(f"{name}: needs a 3D or axisymmetric grid")
        if axi and s.center != (0.0,):
            raise ValueError(f"{name}: in axisymmetric mode the axis is r = 0 (center must be [0])")
        if nd == 3 and len(s.center) != 2:
            raise ValueError(f"{name}: a 3D {name} needs center = [x, y]")


def _finish(f: np.ndarray) -> np.ndarray:
    f = np.clip(f, 0.0, 1.0)
    f[f < SNAP] = 0.0
    f[f > 1.0 - SNAP] = 1.0
    return f


def _rect(lo, hi) -> np.ndarray:
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]], dtype=float)


def _clip_halfplane(P: np.ndarray, n: np.ndarray, c: float) -> np.ndarray:
    """Sutherland-Hodgman: the part of the convex polygon P with n . x <= c."""
    out = []
    m = P.shape[0]
    f = P @ n - c
    for k in range(m):
        a, b = P[k], P[(k + 1) % m]
        fa, fb = f[k], f[(k + 1) % m]
        if fa <= 0:
            out.append(a)
        if (fa < 0 < fb) or (fb < 0 < fa):
            t = fa / (fa - fb)
            out.append(a + t * (b - a))
    if len(out) < 3:
        return np.zeros((0, 2))
    Q = np.array(out)
    from .shapes import polygon_signed_area
    if polygon_signed_area(Q) <= 0:
        return np.zeros((0, 2))
    return Q


def _snap_vertices(P: np.ndarray, grid: Grid) -> np.ndarray:
    P = P.copy()
    for d in range(2):
        nodes = grid.nodes(d)
        h = grid.dx[d]
        k = np.clip(np.rint((P[:, d] - grid.lo[d]) / h), 0, grid.shape[d]).astype(int)
        close = np.abs(P[:, d] - nodes[k]) <= SNAP_COORD * h
        P[close, d] = nodes[k][close]
    return P


def _cell_measure2d(grid: Grid) -> np.ndarray:
    """Integral of 1 (planar) or r (axisymmetric) over each cell, broadcastable to grid.shape."""
    xn = grid.nodes(0)
    dy = grid.dx[1]
    if grid.axisymmetric:
        return (0.5 * (xn[1:] - xn[:-1]) * (xn[1:] + xn[:-1]) * dy)[:, None]
    return np.full((1, 1), grid.dx[0] * dy)


def _overlap(a0, a1, b0, b1):
    """Length of [a0, a1] ∩ [b0, b1] (>= 0), broadcasting."""
    return np.maximum(0.0, np.minimum(a1, b1) - np.maximum(a0, b0))


def _accumulate_rows(out: np.ndarray, rows: np.ndarray, vals: np.ndarray) -> None:
    """out[rows[i], :] += vals[i, :] for repeated rows (sorted reduction, faster than add.at)."""
    if rows.size == 0:
        return
    order = np.argsort(rows, kind="stable")
    r = rows[order]
    v = vals[order]
    starts = np.flatnonzero(np.r_[True, r[1:] != r[:-1]])
    out[r[starts]] += np.add.reduceat(v, starts, axis=0)


# --------------------------------------------------------------------------------------
# 2D polygons: Green's theorem, edge pieces per grid strip
# --------------------------------------------------------------------------------------
def _strip_pieces(ua, va, ub, vb, un):
    """Cut edges (ua, va) -> (ub, vb) at the strip boundaries ``un`` (sorted) along u.

    Returns (k, ulo, uhi, vlo, vhi, sgn): strip index, the piece's u-range (ulo < uhi), v at
    ulo and uhi, and the direction sign(ub - ua).  Edges with ua == ub are dropped.
    """
    m = ua != ub
    ua, va, ub, vb = ua[m], va[m], ub[m], vb[m]
    ns = un.size - 1
    umin, umax = np.minimum(ua, ub), np.maximum(ua, ub)
    k0 = np.clip(np.searchsorted(un, umin, side="right") - 1, 0, ns - 1)
    k1 = np.clip(np.searchsorted(un, umax, side="left") - 1, 0, ns - 1)
    valid = (umax > un[0]) & (umin < un[-1])
    cnt = np.where(valid, np.maximum(k1 - k0 + 1, 0), 0)
    e = np.repeat(np.arange(ua.size), cnt)
    start = np.cumsum(cnt) - cnt
    k = k0[e] + np.arange(e.size) - start[e]
    lo = np.maximum(umin[e], un[k])
    hi = np.minimum(umax[e], un[k + 1])
    keep = hi > lo
    e, k, lo, hi = e[keep], k[keep], lo[keep], hi[keep]
    a_u, a_v, b_u, b_v = ua[e], va[e], ub[e], vb[e]

    def v_at(u):
        t = (u - a_u) / (b_u - a_u)
        v = a_v + t * (b_v - a_v)
        return np.where(u == a_u, a_v, np.where(u == b_u, b_v, v))

    return k, lo, hi, v_at(lo), v_at(hi), np.sign(b_u - a_u)


def _mean_F(p, q, x0, x1, axisym):
    """Mean over x uniform in [p, q] of F(x) = integral of w from x0 to clamp(x, x0, x1).

    w = 1 (planar) or w = x (axisymmetric, x = r).  Broadcasting; p <= q.
    """
    m0 = np.clip(p, x0, x1)
    m1 = np.clip(q, x0, x1)
    right = np.maximum(q, x1) - np.maximum(p, x1)
    L = q - p
    if axisym:
        mid = 0.5 * ((m1 * m1 + m1 * m0 + m0 * m0) / 3.0 - x0 * x0)
        full = 0.5 * (x1 - x0) * (x1 + x0)
        point = 0.5 * (m0 - x0) * (m0 + x0)
    else:
        mid = 0.5 * (m0 + m1) - x0
        full = x1 - x0
        point = m0 - x0
    pos = L > 0
    Ls = np.where(pos, L, 1.0)
    return np.where(pos, ((m1 - m0) * mid + right * full) / Ls, point)


def _poly_cells(P, xn, yn, axisym):
    """Measure (area, or integral of r dr dz) of polygon ∩ each cell; array (nx, ny)."""
    nx, ny = xn.size - 1, yn.size - 1
    out = np.zeros((ny, nx))
    if P.shape[0] == 0:
        return out.T
    Q = np.roll(P, -1, axis=0)
    k, ylo, yhi, xa, xb, sgn = _strip_pieces(P[:, 1], P[:, 0], Q[:, 1], Q[:, 0], yn)
    p, q = np.minimum(xa, xb), np.maximum(xa, xb)
    x0, x1 = xn[:-1], xn[1:]
    w = sgn * (yhi - ylo)
    step = max(1, _CHUNK // max(nx, 1))
    for s in range(0, k.size, step):
        sl = slice(s, s + step)
        vals = w[sl, None] * _mean_F(p[sl, None], q[sl, None], x0, x1, axisym)
        _accumulate_rows(out, k[sl], vals)
    return out.T


def _face_pieces_measure(k, ulo, uhi, vlo, vhi, sgn, vn, orient, weighted, nstrips):
    """Measure of the closed polygon on the lines v = vn, per strip along u; (nstrips, vn.size).

    Green's theorem: orient * sum over edge pieces of the integral of H(v - V) w(u) du, with
    H(0) = 1/2; pieces lying on a line add half their measure so that boundary parts of a
    face count as inside.
    """
    out = np.zeros((nstrips, vn.size))
    if k.size == 0:
        return out

    def wint(a, b):
        return (b - a) * (0.5 * (a + b) if weighted else 1.0)

    step = max(1, _CHUNK // max(vn.size, 1))
    for s in range(0, k.size, step):
        sl = slice(s, s + step)
        ul, uh, vl, vh, sg = ulo[sl, None], uhi[sl, None], vlo[sl, None], vhi[sl, None], sgn[sl, None]
        V = vn[None, :]
        dv = vh - vl
        flat = dv == 0
        t = (V - vl) / np.where(flat, 1.0, dv)
        tc = np.clip(t, 0.0, 1.0)
        us = np.where(tc >= 1.0, uh, ul + tc * (uh - ul))
        inc = dv > 0
        a = np.where(inc, us, ul)
        b = np.where(inc, uh, us)
        full = wint(ul, uh)
        meas = np.where(flat, np.where(vl > V, full, np.where(vl == V, 0.5 * full, 0.0)), wint(a, b))
        vals = orient * sg * meas + np.where(flat & (vl == V), 0.5 * full, 0.0)
        _accumulate_rows(out, k[sl], vals)
    return out


def _poly_faces(P, grid: Grid, d: int) -> np.ndarray:
    xn, yn = grid.nodes(0), grid.nodes(1)
    nx, ny = grid.shape
    if P.shape[0] == 0:
        return np.zeros(grid.face_shape(d))
    Q = np.roll(P, -1, axis=0)
    if d == 0:  # faces x = X_i, segments in y; strips are grid rows
        pcs = _strip_pieces(P[:, 1], P[:, 0], Q[:, 1], Q[:, 0], yn)
        m = _face_pieces_measure(*pcs, xn, +1.0, False, ny).T   # (nx + 1, ny)
        return m / grid.dx[1]
    pcs = _strip_pieces(P[:, 0], P[:, 1], Q[:, 0], Q[:, 1], xn)  # faces y = Y_j; strips are columns
    m = _face_pieces_measure(*pcs, yn, -1.0, grid.axisymmetric, nx)  # (nx, ny + 1)
    if grid.axisymmetric:
        meas = (0.5 * (xn[1:] - xn[:-1]) * (xn[1:] + xn[:-1]))[:, None]
    else:
        meas = grid.dx[0]
    return m / meas


# --------------------------------------------------------------------------------------
# circles and disks
# --------------------------------------------------------------------------------------
def _S(x):
    """Primitive of sqrt(1 - x^2) on [-1, 1]."""
    return 0.5 * (x * np.sqrt(np.maximum(0.0, 1.0 - x * x)) + np.arcsin(x))


_S_M1 = -0.25 * math.pi


def _Q1(X, Y):
    """Area of the unit disk ∩ {x <= X, y <= Y}."""
    X = np.clip(X, -1.0, 1.0)
    Y = np.clip(Y, -1.0, 1.0)
    w = np.sqrt(np.maximum(0.0, 1.0 - Y * Y))
    Xc = np.clip(X, -w, w)
    mid = Y * (Xc + w)
    lower = mid + _S(Xc) - _S(-w)
    upper = (_S(X) - _S_M1) + mid + (_S(np.minimum(X, -w)) - _S_M1) + (_S(np.maximum(X, w)) - _S(w))
    return np.where(Y >= 0.0, upper, lower)


def _disk_rect_area(cx, cy, rho, x0, x1, y0, y1):
    """Area of the disk (center (cx, cy), radius rho >= 0) ∩ [x0, x1] x [y0, y1]; broadcasting.

    Rectangles wholly inside or outside are decided first; the others use the quadrant
    areas of the unit disk combined by inclusion-exclusion.
    """
    cx, cy, rho, x0, x1, y0, y1 = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                                        for v in (cx, cy, rho, x0, x1, y0, y1)))
    box = (x1 - x0) * (y1 - y0)
    fx = np.maximum(np.abs(x0 - cx), np.abs(x1 - cx))
    fy = np.maximum(np.abs(y0 - cy), np.abs(y1 - cy))
    r2 = rho * rho
    inside = (fx * fx + fy * fy <= r2) & (rho > 0)
    nx_ = np.maximum(0.0, np.maximum(x0 - cx, cx - x1))
    ny_ = np.maximum(0.0, np.maximum(y0 - cy, cy - y1))
    cut = ~inside & (nx_ * nx_ + ny_ * ny_ < r2)
    out = np.where(inside, box, 0.0)
    if np.any(cut):
        c = np.nonzero(cut)
        rs = rho[c]
        u0, u1 = (x0[c] - cx[c]) / rs, (x1[c] - cx[c]) / rs
        v0, v1 = (y0[c] - cy[c]) / rs, (y1[c] - cy[c]) / rs
        A = rs * rs * ((_Q1(u1, v1) - _Q1(u0, v1)) - (_Q1(u1, v0) - _Q1(u0, v0)))
        out[c] = np.clip(A, 0.0, box[c])
    return out


def _chord_overlap(c_perp, rho, X, c_along, a0, a1):
    """Length of the chord of a circle on the line (perp coordinate X) inside [a0, a1]."""
    s2 = rho * rho - (X - c_perp) ** 2
    s = np.sqrt(np.maximum(s2, 0.0))
    return np.where(s2 > 0, _overlap(c_along - s, c_along + s, a0, a1), 0.0)


def _disk_cells(grid: Grid, s: Sphere) -> np.ndarray:
    xn, yn = grid.nodes(0), grid.nodes(1)
    (cx, cy), r = s.center, s.radius
    A = _disk_rect_area(cx, cy, r, xn[:-1, None], xn[1:, None], yn[None, :-1], yn[None, 1:])
    return A / (grid.dx[0] * grid.dx[1])


def _disk_faces(grid: Grid, s: Sphere, d: int) -> np.ndarray:
    xn, yn = grid.nodes(0), grid.nodes(1)
    (cx, cy), r = s.center, s.radius
    if d == 0:
        L = _chord_overlap(cx, r, xn[:, None], cy, yn[None, :-1], yn[None, 1:])
        return L / grid.dx[1]
    L = _chord_overlap(cy, r, yn[None, :], cx, xn[:-1, None], xn[1:, None])
    return L / grid.dx[0]


def _J(c, z0, z1, zc, rho):
    """Integral over z in [z0, z1] of max(rho^2 - (z - zc)^2 - c, 0)."""
    w2 = rho * rho - c
    w = np.sqrt(np.maximum(w2, 0.0))
    u0 = np.clip(z0 - zc, -w, w)
    u1 = np.clip(z1 - zc, -w, w)
    return np.where(w2 > 0, (u1 - u0) * (w2 - (u1 * u1 + u1 * u0 + u0 * u0) / 3.0), 0.0)


def _sphere_axi_cells(grid: Grid, s: Sphere) -> np.ndarray:
    rn, zn = grid.nodes(0), grid.nodes(1)
    zc, R = s.center[1], s.radius
    r0, r1 = rn[:-1, None], rn[1:, None]
    z0, z1 = zn[None, :-1], zn[None, 1:]
    V = 0.5 * (_J(r0 * r0, z0, z1, zc, R) - _J(r1 * r1, z0, z1, zc, R))
    meas = 0.5 * (r1 - r0) * (r1 + r0) * (z1 - z0)
    f = V / meas
    fz = np.maximum(np.abs(z0 - zc), np.abs(z1 - zc))
    inside = r1 * r1 + fz * fz <= R * R
    nz_ = np.maximum(0.0, np.maximum(z0 - zc, zc - z1))
    outside = r0 * r0 + nz_ * nz_ >= R * R
    return np.where(inside, 1.0, np.where(outside, 0.0, f))


def _sphere_axi_faces(grid: Grid, s: Sphere, d: int) -> np.ndarray:
    rn, zn = grid.nodes(0), grid.nodes(1)
    zc, R = s.center[1], s.radius
    if d == 0:  # r = R_i faces: unweighted length in z
        return _chord_overlap(0.0, R, rn[:, None], zc, zn[None, :-1], zn[None, 1:]) / grid.dx[1]
    r0, r1 = rn[:-1, None], rn[1:, None]
    s2 = R * R - (zn[None, :] - zc) ** 2
    return (np.clip(s2, r0 * r0, r1 * r1) - r0 * r0) / ((r1 - r0) * (r1 + r0))


# --------------------------------------------------------------------------------------
# 3D
# --------------------------------------------------------------------------------------
def _meanclamp(p, q):
    """Mean of clamp(x, 0, 1) for x uniform in [p, q] (p <= q)."""
    m0 = np.clip(p, 0.0, 1.0)
    m1 = np.clip(q, 0.0, 1.0)
    right = np.maximum(q, 1.0) - np.maximum(p, 1.0)
    L = q - p
    pos = L > 0
    return np.where(pos, ((m1 - m0) * 0.5 * (m0 + m1) + right) / np.where(pos, L, 1.0), m0)


def _unitbox_halfspace(c, a, closed_tol: float = 0.0) -> np.ndarray:
    """Fraction of the unit box [0, 1]^k with sum_i a_i s_i <= c (c array, a: k constants).

    k = 0 is a point (closed test c >= -closed_tol).  Exact piecewise-polynomial evaluation,
    stable for coefficients of very different sizes.
    """
    a = np.asarray(a, dtype=float)
    c = np.asarray(c, dtype=float) - np.sum(np.minimum(a, 0.0))
    a = np.abs(a)
    amax = float(a.max()) if a.size else 0.0
    a = np.sort(a[a > 1e-14 * amax]) if amax > 0 else np.zeros(0)
    if a.size == 0:
        return (c >= -closed_tol).astype(float)
    if a.size == 1:
        return np.clip(c / a[0], 0.0, 1.0)
    tot = float(a.sum())
    out = np.where(c <= 0.0, 0.0, 1.0)
    cut = (c > 0.0) & (c < tot)
    cc = c[cut]
    if a.size == 2:
        out[cut] = _meanclamp((cc - a[0]) / a[1], cc / a[1])
        return out
    a1, a2, a3 = a

    def G(beta):
        return _meanclamp((beta - a2) / a3, beta / a3)

    S = np.stack([np.zeros_like(cc),
                  np.clip((cc - (a2 + a3)) / a1, 0.0, 1.0),
                  np.clip((cc - a3) / a1, 0.0, 1.0),
                  np.clip((cc - a2) / a1, 0.0, 1.0),
                  np.clip(cc / a1, 0.0, 1.0),
                  np.ones_like(cc)], axis=-1)
    sa, sb = S[:, :-1], S[:, 1:]
    col = cc[:, None]
    g = G(col - a1 * sa) + 4.0 * G(col - a1 * 0.5 * (sa + sb)) + G(col - a1 * sb)
    out[cut] = np.sum((sb - sa) * g, axis=1) / 6.0
    return out


def _axis_arrays(grid: Grid, d: int, kind: str):
    """(lo, hi) of the cells along d ('cell') or the node coordinate twice ('node')."""
    n = grid.nodes(d)
    if kind == "cell":
        return n[:-1], n[1:]
    return n, n


def _bcast(v: np.ndarray, d: int, nd: int = 3) -> np.ndarray:
    sh = [1] * nd
    sh[d] = v.size
    return v.reshape(sh)


def _box_frac(lo, hi, a0, a1, face: bool, tol: float):
    """1D fraction of [a0, a1] inside [lo, hi]; for face axes (a0 == a1) the closed test."""
    if face:
        return ((a0 >= lo - tol) & (a0 <= hi + tol)).astype(float)
    return _overlap(lo, hi, a0, a1) / (a1 - a0)


def _as_plane3d(s: Shape) -> Plane | None:
    if isinstance(s, Below):
        return Plane((0.0, 0.0, s.level), (0.0, 0.0, 1.0))
    if isinstance(s, Plane):
        return s
    return None


def _snap_value(grid: Grid, d: int, v: float) -> float:
    """v moved onto the nearest grid node along d if within SNAP_COORD * dx (finite v only)."""
    if not math.isfinite(v):
        return v
    nodes = grid.nodes(d)
    k = int(np.clip(np.rint((v - grid.lo[d]) / grid.dx[d]), 0, grid.shape[d]))
    return float(nodes[k]) if abs(v - nodes[k]) <= SNAP_COORD * grid.dx[d] else v


def _snap3d(grid: Grid, s: Shape) -> Shape:
    """Axis-aligned coordinates of a 3D shape moved onto grid nodes when within round-off."""
    if isinstance(s, Box):
        return Box(tuple(_snap_value(grid, d, v) for d, v in enumerate(s.lo)),
                   tuple(_snap_value(grid, d, v) for d, v in enumerate(s.hi)))
    if isinstance(s, Below):
        return Below(_snap_value(grid, 2, s.level))
    if isinstance(s, Cylinder):
        return Cylinder(s.center, s.radius, tuple(_snap_value(grid, 2, v) for v in s.z))
    if isinstance(s, Ring):
        return Ring(s.r_inner, s.r_outer, tuple(_snap_value(grid, 2, v) for v in s.z), s.center)
    return s


def _cells3d(grid: Grid, s: Shape) -> np.ndarray:
    s = _snap3d(grid, s)
    pl = _as_plane3d(s)
    if pl is not None:
        return _plane3d(grid, pl, None)
    if isinstance(s, Box):
        f = np.ones(grid.shape)
        for d in range(3):
            a0, a1 = _axis_arrays(grid, d, "cell")
            f = f * _bcast(_box_frac(s.lo[d], s.hi[d], a0, a1, False, 0.0), d)
        return f
    if isinstance(s, (Cylinder, Ring)):
        return _cyl3d(grid, s, None)
    if isinstance(s, Sphere):
        return _sphere3d_cells(grid, s)
    raise ValueError(f"{type(s).__name__.lower()} is not supported on 3D grids")


def _faces3d(grid: Grid, s: Shape, d: int) -> np.ndarray:
    s = _snap3d(grid, s)
    pl = _as_plane3d(s)
    if pl is not None:
        return _plane3d(grid, pl, d)
    if isinstance(s, Box):
        f = np.ones(grid.face_shape(d))
        for e in range(3):
            kind = "node" if e == d else "cell"
            a0, a1 = _axis_arrays(grid, e, kind)
            f = f * _bcast(_box_frac(s.lo[e], s.hi[e], a0, a1, e == d, SNAP_COORD * grid.dx[e]), e)
        return f
    if isinstance(s, (Cylinder, Ring)):
        return _cyl3d(grid, s, d)
    if isinstance(s, Sphere):
        return _sphere3d_faces(grid, s, d)
    raise ValueError(f"{type(s).__name__.lower()} is not supported on 3D grids")


def _plane3d(grid: Grid, pl: Plane, d: int | None) -> np.ndarray:
    """Cells (d None) or faces normal to d of the half-space n . x <= c."""
    n = np.asarray(pl.normal)
    c = pl.offset
    coef, corner = [], 0.0
    for e in range(3):
        nodes = grid.nodes(e)
        base = nodes if e == d else nodes[:-1]
        corner = corner + _bcast(n[e] * base, e)
        if e != d:
            coef.append(n[e] * grid.dx[e])
    tol = SNAP_COORD * max(abs(n[e]) * grid.dx[e] for e in range(3))
    crel = c - corner
    shape = grid.shape if d is None else grid.face_shape(d)
    return _unitbox_halfspace(np.broadcast_to(crel, shape).copy(), coef, tol).reshape(shape)


def _cyl_disk(s, x0, x1, y0, y1):
    """Area of the cylinder's (or ring's) horizontal section ∩ rectangles."""
    cx, cy = s.center
    if isinstance(s, Ring):
        A = _disk_rect_area(cx, cy, s.r_outer, x0, x1, y0, y1)
        if s.r_inner > 0:
            A = A - _disk_rect_area(cx, cy, s.r_inner, x0, x1, y0, y1)
        return np.maximum(A, 0.0)
    return _disk_rect_area(cx, cy, s.radius, x0, x1, y0, y1)


def _cyl_chord(s, c_perp, X, c_along, a0, a1):
    if isinstance(s, Ring):
        L = _chord_overlap(c_perp, s.r_outer, X, c_along, a0, a1)
        if s.r_inner > 0:
            L = L - _chord_overlap(c_perp, s.r_inner, X, c_along, a0, a1)
        return np.maximum(L, 0.0)
    return _chord_overlap(c_perp, s.radius, X, c_along, a0, a1)


def _cyl3d(grid: Grid, s, d: int | None) -> np.ndarray:
    xn, yn, zn = (grid.nodes(e) for e in range(3))
    dx, dy, dz = grid.dx
    cx, cy = s.center
    zlo, zhi = s.z
    if d == 2:
        zf = ((zn >= zlo - SNAP_COORD * dz) & (zn <= zhi + SNAP_COORD * dz)).astype(float)
    else:
        zf = _overlap(zlo, zhi, zn[:-1], zn[1:]) / dz
    if d is None or d == 2:
        H = _cyl_disk(s, xn[:-1, None], xn[1:, None], yn[None, :-1], yn[None, 1:]) / (dx * dy)
    elif d == 0:
        H = _cyl_chord(s, cx, xn[:, None], cy, yn[None, :-1], yn[None, 1:]) / dy
    else:
        H = _cyl_chord(s, cy, yn[None, :], cx, xn[:-1, None], xn[1:, None]) / dx
    return H[:, :, None] * zf[None, None, :]


# Gauss-Legendre nodes on [0, 1] mapped by t = sin^2(pi s / 2): clusters nodes at both ends,
# which makes the square-root end-point singularities of the slice functions analytic.
_GL_S, _GL_W = np.polynomial.legendre.leggauss(14)
_GL_S = 0.5 * (_GL_S + 1.0)
_GL_W = 0.5 * _GL_W
_QT = np.sin(0.5 * np.pi * _GL_S) ** 2
_QW = _GL_W * 0.5 * np.pi * np.sin(np.pi * _GL_S)


def _sphere_z_pieces(s: Sphere, x0, x1, y0, y1, z0, z1):
    """Quadrature for the cut cells of a ball (1D arrays of cell bounds, length m).

    The z-range of each cell is split wherever the slice circle (radius sqrt(R^2 - (z-zc)^2))
    touches a cell edge line or passes a cell corner, and at the poles; the non-empty pieces
    get the mapped Gauss-Legendre rule.  Returns (cell, z, w): the cell index (p,) of each
    piece and its heights and weights (p, q).
    """
    cx, cy, cz = s.center
    R = s.radius
    za = np.maximum(z0, cz - R)
    zb = np.maximum(np.minimum(z1, cz + R), za)
    ex0, ex1, ey0, ey1 = x0 - cx, x1 - cx, y0 - cy, y1 - cy
    crit = [np.abs(ex0), np.abs(ex1), np.abs(ey0), np.abs(ey1),
            np.hypot(ex0, ey0), np.hypot(ex0, ey1), np.hypot(ex1, ey0), np.hypot(ex1, ey1)]
    cand = [za, zb, np.full_like(za, cz)]
    for c in crit:
        h = np.sqrt(np.maximum(R * R - c * c, 0.0))
        ok = c < R
        cand += [np.where(ok, cz - h, za), np.where(ok, cz + h, za)]
    T = np.sort(np.clip(np.stack(cand, axis=-1), za[:, None], zb[:, None]), axis=-1)
    a, b = T[:, :-1], T[:, 1:]
    cell, piece = np.nonzero(b > a)
    a, b = a[cell, piece], b[cell, piece]
    z = a[:, None] + (b - a)[:, None] * _QT
    w = (b - a)[:, None] * _QW
    return cell, z, w


def _sphere_cut_cells(grid: Grid, s: Sphere):
    """Masks (inside, cut) of the cells of a 3D ball."""
    d2min, d2max = 0.0, 0.0
    for e in range(3):
        n = grid.nodes(e)
        lo, hi = n[:-1], n[1:]
        c = s.center[e]
        near = np.maximum(0.0, np.maximum(lo - c, c - hi))
        far = np.maximum(np.abs(lo - c), np.abs(hi - c))
        d2min = d2min + _bcast(near * near, e)
        d2max = d2max + _bcast(far * far, e)
    R2 = s.radius ** 2
    inside = np.broadcast_to(d2max <= R2, grid.shape)
    cut = np.broadcast_to((d2min < R2) & (d2max > R2), grid.shape)
    return inside, cut


def _cell_bounds(grid: Grid, idx):
    out = []
    for e in range(3):
        n = grid.nodes(e)
        out += [n[idx[e]], n[idx[e] + 1]]
    return out


def _sphere3d_cells(grid: Grid, s: Sphere) -> np.ndarray:
    inside, cut = _sphere_cut_cells(grid, s)
    f = inside.astype(float)
    idx = np.nonzero(cut)
    if idx[0].size == 0:
        return f
    x0, x1, y0, y1, z0, z1 = _cell_bounds(grid, idx)
    cx, cy, cz = s.center
    vals = np.zeros(x0.size)
    step = max(1, _CHUNK // (8 * _QT.size * 4))
    for a in range(0, x0.size, step):
        sl = slice(a, a + step)
        cell, z, w = _sphere_z_pieces(s, x0[sl], x1[sl], y0[sl], y1[sl], z0[sl], z1[sl])
        rz = np.sqrt(np.maximum(s.radius ** 2 - (z - cz) ** 2, 0.0))
        c = cell + a
        A = _disk_rect_area(cx, cy, rz, x0[c, None], x1[c, None], y0[c, None], y1[c, None])
        vals[a:a + step] = np.bincount(cell, weights=np.sum(A * w, axis=1), minlength=x0[sl].size)
    f[idx] = vals / float(np.prod(grid.dx))
    return f


def _sphere3d_faces(grid: Grid, s: Sphere, d: int) -> np.ndarray:
    e1, e2 = [e for e in range(3) if e != d]
    X = _bcast(grid.nodes(d), d)
    rs2 = s.radius ** 2 - (X - s.center[d]) ** 2
    rs = np.sqrt(np.maximum(rs2, 0.0))
    n1, n2 = grid.nodes(e1), grid.nodes(e2)
    A = _disk_rect_area(s.center[e1], s.center[e2], rs,
                        _bcast(n1[:-1], e1), _bcast(n1[1:], e1), _bcast(n2[:-1], e2), _bcast(n2[1:], e2))
    return np.broadcast_to(A, grid.face_shape(d)) / (grid.dx[e1] * grid.dx[e2])


def _arc_integrals(cx, cy, rho, x0, x1, y0, y1):
    """Angle integrals over the part of the circle (cx + rho cos t, cy + rho sin t) inside
    the closed rectangles [x0, x1] x [y0, y1] (broadcasting; rho >= 0).

    Returns (int dt, int cos t dt, int sin t dt, int cos^2 t dt, int sin t cos t dt).
    """
    cx, cy, rho, x0, x1, y0, y1 = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                                        for v in (cx, cy, rho, x0, x1, y0, y1)))
    shape = rho.shape
    cx, cy, rho, x0, x1, y0, y1 = (v.reshape(-1) for v in (cx, cy, rho, x0, x1, y0, y1))
    pos = rho > 0
    two_pi = 2.0 * math.pi
    cand = [np.zeros_like(rho), np.full_like(rho, two_pi)]
    # Crossings with the lines, from the same half-chords as the face apertures use.  The
    # circle point at angle t has x >= X iff |t| <= A(X) (t in (-pi, pi]) with
    # A = atan2(h, X - cx), and y >= Y iff B(Y) <= t <= pi - B(Y) (t in [-pi/2, 3pi/2)) with
    # B = atan2(Y - cy, h); the pieces between crossings are classified by comparing their
    # mid-angles with these same numbers, which stays consistent at tangencies.
    A, B = [], []
    for X in (x0, x1):
        e = X - cx
        h2 = rho * rho - e * e
        h = np.sqrt(np.maximum(h2, 0.0))
        ok = h2 >= 0.0
        a = np.arctan2(h, e)
        cand += [np.where(ok, a, 0.0), np.where(ok, two_pi - a, 0.0)]
        A.append(np.where(ok, a, np.where(e < 0, math.pi, -1.0)))
    for Y in (y0, y1):
        e = Y - cy
        h2 = rho * rho - e * e
        h = np.sqrt(np.maximum(h2, 0.0))
        ok = h2 >= 0.0
        b = np.arctan2(e, h)
        cand += [np.where(ok, np.mod(b, two_pi), 0.0), np.where(ok, math.pi - b, 0.0)]
        B.append(np.where(ok, b, np.where(e < 0, -0.5 * math.pi, math.pi)))
    T = np.sort(np.stack(cand, axis=-1), axis=-1)
    ta, tb = T[:, :-1], T[:, 1:]
    tm = 0.5 * (ta + tb)
    tw = np.abs(np.where(tm > math.pi, tm - two_pi, tm))
    ty = np.where(tm >= 1.5 * math.pi, tm - two_pi, tm)
    A0, A1, B0, B1 = (v[:, None] for v in (A[0], A[1], B[0], B[1]))
    ins = ((tb > ta) & pos[:, None] & (tw <= A0) & (tw >= A1)
           & (ty >= B0) & (ty <= math.pi - B0) & ((ty <= B1) | (ty >= math.pi - B1)))
    sa, sb, ca, cb = np.sin(ta), np.sin(tb), np.cos(ta), np.cos(tb)
    dt = tb - ta
    res = (np.sum(np.where(ins, dt, 0.0), axis=1),
           np.sum(np.where(ins, sb - sa, 0.0), axis=1),
           np.sum(np.where(ins, ca - cb, 0.0), axis=1),
           np.sum(np.where(ins, 0.5 * dt + 0.5 * (sb * cb - sa * ca), 0.0), axis=1),
           np.sum(np.where(ins, 0.5 * (sb * sb - sa * sa), 0.0), axis=1))
    return tuple(r.reshape(shape) for r in res)
