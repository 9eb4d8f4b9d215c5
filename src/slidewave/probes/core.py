"""Probes: measurements taken from the cell-centred output fields (NumPy, host side).

Probes are built from plain dicts by :func:`make_probe` (the case-file layer makes them). Every
probe has ``name``, ``type``, ``columns`` (CSV header after ``t``), ``units`` (one per column),
``sample(fields, t) -> list of rows`` (each row ``[t, *values]``, plain floats) and
``final_value`` (the values of the last sample: a number for one-column probes, a list
otherwise; None before the first sample), which goes to ``summary.json``.

Axis names: 3D ``x, y, z``; 2D planar ``x, z``; axisymmetric ``r, z`` (the last axis is always
vertical). Vector fields get one column per component, ``u_x, u_z`` in 2D planar,
``u_r, u_z`` axisymmetric, ``u_x, u_y, u_z`` in 3D. A field is a vector if its name is ``u`` or
starts with ``u.`` (phase velocities), or if the spec lists it under ``"vectors"``.

Interpolation is multilinear between cell centres; within half a cell of a wall the value of
the nearest centre layer is used (constant extrapolation). Points must lie inside the domain.

Types (keys; ``name`` and ``type`` always required):

``point``     ``at`` [ndim coords], ``fields`` (default: every ``alpha.<c>``, ``p``, ``u``),
              ``vectors`` (optional extra vector field names).
``gauge``     ``x`` (2D: number; 3D: [x, y]), ``component`` (default ``water``), ``level`` h0
              (default 0), ``threshold`` (0.5), ``max_droplet_cells`` (2). Column ``eta``.
``line``      ``start``, ``end`` [ndim coords], ``n`` (50, >= 2), ``fields``, ``vectors``.
              Rows ``[t, s, *values]`` for each of the n points, s = distance from start.
``extent``    ``component``, ``axis`` (name or index), ``mode`` ``max``/``min`` (default max),
              ``at`` (optional: 2D a number, 3D [two coords] of the other axes in order),
              ``threshold`` (0.5). Column ``<axis>_<mode>``.
``integral``  ``component``, ``quantity`` ``volume`` (default), ``kinetic_energy`` or
              ``potential_energy``. ``volume``: sum(alpha * cell volume) * full_volume_factor,
              m^3 (m^2 per unit width in 2D planar). ``kinetic_energy``: sum(rho_c alpha |u|^2
              / 2 * cell volume) * full_volume_factor with the component's own density rho_c and
              the cell-centre velocity (the mean of the two face velocities per axis);
              ``potential_energy``: -sum(rho_c alpha (g . x_c) * cell volume) *
              full_volume_factor, zero at the origin, x_c the cell centre (a partly filled
              cell's fluid counts at its centre); both J (J/m in 2D planar).

Surface rule of the gauge (Eq. III.31 with droplets removed)
------------------------------------------------------------
The alpha profile along the vertical line through x (interpolated horizontally between the
neighbouring columns) is split into *wet runs*: maximal sets of consecutive cells with
alpha > threshold. The lowest wet run is the water body. A wet run above the body that is at
most ``max_droplet_cells`` cells thick is an isolated droplet (it is separated from the column
below by cells with alpha <= threshold) and is ignored; a thicker run above the body (water
above an air pocket, a thick splash sheet) counts, as in the thesis' "max z where alpha > 0.5".
The surface lies in the top cell k of the highest counted run: z = z_k + dz (a_k - thr) /
(a_k - a_{k+1}), the linear interpolation of alpha between the last cell above the threshold
and the first below (outside the domain counts as alpha = 0, so a full column ends at the top
wall). eta = z - level; NaN if no cell is wet. The extent probe uses the same sub-cell crossing
along its axis (no droplet filter: the max/min over all wet cells).
"""
from __future__ import annotations

import math
import re
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["Probe", "PointProbe", "GaugeProbe", "LineProbe", "ExtentProbe", "IntegralProbe",
           "make_probe", "axis_names", "PROBE_TYPES"]


def axis_names(grid) -> tuple[str, ...]:
    if grid.ndim == 3:
        return ("x", "y", "z")
    return ("r", "z") if grid.axisymmetric else ("x", "z")


def axis_index(grid, ax) -> int | None:
    """The axis an extent probe's ``axis`` names (a name of ``axis_names``, in 2D also "y" for
    the vertical and the other of "x" / "r" for the first, or an index); None if it names none."""
    nd = grid.ndim
    aliases = {n: i for i, n in enumerate(axis_names(grid))}
    if nd == 2:
        aliases.setdefault("y", 1)
        aliases.setdefault("r" if not grid.axisymmetric else "x", 0)
    if isinstance(ax, str):
        return aliases.get(ax)
    if isinstance(ax, (int, np.integer)) and not isinstance(ax, bool) and 0 <= ax < nd:
        return int(ax)
    return None


def _field_unit(name: str) -> str:
    base = name.split(".")[0]
    return {"p": "Pa", "p_rgh": "Pa", "p_s": "Pa", "u": "m/s", "speed": "m/s", "alpha": "1", "rho": "kg/m^3",
            "nu": "m^2/s", "k": "m^2/s^2", "epsilon": "m^2/s^3"}.get(base, "")


# --------------------------------------------------------------------------------------------
# interpolation
# --------------------------------------------------------------------------------------------
def _axis_weights(grid, d: int, x: np.ndarray):
    """Lower index and upper weight of linear interpolation between centres along axis d."""
    n = grid.shape[d]
    x = np.asarray(x, dtype=float)
    if n == 1:
        z = np.zeros(x.shape, dtype=np.intp)
        return z, z, np.zeros(x.shape)
    s = (x - grid.centers(d)[0]) / grid.dx[d]
    s = np.clip(s, 0.0, n - 1.0)
    i0 = np.minimum(np.floor(s).astype(np.intp), n - 2)
    return i0, i0 + 1, s - i0


class _Interpolator:
    """Multilinear interpolation of cell-centre fields on a fixed set of points along the given
    axes (all axes by default); the remaining axes are kept whole (trailing)."""

    def __init__(self, grid, coords: Sequence[np.ndarray], axes: Sequence[int] | None = None):
        axes = list(range(grid.ndim)) if axes is None else list(axes)
        self.axes = axes
        self.ndim = grid.ndim
        per_axis = [_axis_weights(grid, d, c) for d, c in zip(axes, coords)]
        self.corners: list[tuple[tuple, np.ndarray]] = []
        for bits in np.ndindex(*(2,) * len(axes)):
            idx, w = [], 1.0
            for b, (i0, i1, wu) in zip(bits, per_axis):
                idx.append(i1 if b else i0)
                w = w * (wu if b else 1.0 - wu)
            w = np.asarray(w)
            if np.all(w == 0.0):
                continue
            self.corners.append((tuple(idx), w))

    def __call__(self, arr: np.ndarray) -> np.ndarray:
        """arr: (*lead, *grid.shape) -> (*lead, *points, *kept axes)."""
        lead = arr.ndim - self.ndim
        # move interpolated axes first (after lead), kept axes last, preserving order
        kept = [d for d in range(self.ndim) if d not in self.axes]
        perm = list(range(lead)) + [lead + d for d in self.axes] + [lead + d for d in kept]
        a = np.transpose(arr, perm)
        out = None
        for idx, w in self.corners:
            v = a[(Ellipsis,) + idx + (slice(None),) * len(kept)] if kept else a[(Ellipsis,) + idx]
            wb = w.reshape(w.shape + (1,) * len(kept))
            out = v * wb if out is None else out + v * wb
        return out


def _crossing(a: np.ndarray, centers: np.ndarray, dx: float, thr: float, mode: str) -> np.ndarray:
    """Sub-cell position along the last axis of the last (mode max) or first (mode min) cell
    with a > thr, linearly interpolated towards the neighbour (outside = 0). NaN if none."""
    n = a.shape[-1]
    wet = a > thr
    anyw = wet.any(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        if mode == "max":
            k = n - 1 - np.argmax(wet[..., ::-1], axis=-1)
            ak = np.take_along_axis(a, k[..., None], -1)[..., 0]
            an = np.take_along_axis(a, np.minimum(k + 1, n - 1)[..., None], -1)[..., 0]
            an = np.where(k + 1 < n, an, 0.0)
            pos = centers[k] + (ak - thr) / (ak - an) * dx
        else:
            k = np.argmax(wet, axis=-1)
            ak = np.take_along_axis(a, k[..., None], -1)[..., 0]
            ap = np.take_along_axis(a, np.maximum(k - 1, 0)[..., None], -1)[..., 0]
            ap = np.where(k > 0, ap, 0.0)
            pos = centers[k] - (ak - thr) / (ak - ap) * dx
    return np.where(anyw, pos, np.nan)


# --------------------------------------------------------------------------------------------
# probes
# --------------------------------------------------------------------------------------------
class Probe:
    type: str = ""

    def __init__(self, name: str):
        self.name = name
        self.columns: list[str] = []
        self.units: list[str] = []
        self.final_value: float | list | None = None

    def sample(self, fields: Mapping[str, Any], t: float) -> list[list[float]]:
        raise NotImplementedError

    def _set_final(self, values: list[float]) -> None:
        self.final_value = values[0] if len(values) == 1 else list(values)

    def restore(self, rows: list[list[float]]) -> None:
        """Set ``final_value`` from rows read back from the CSV (restart)."""
        if rows:
            self._set_final(list(rows[-1][1:]))

    def _get(self, fields: Mapping[str, Any], key: str) -> np.ndarray:
        if key not in fields:
            raise ValueError(f"probe {self.name!r}: field {key!r} is not in the output fields "
                             f"(have {sorted(fields)})")
        return np.asarray(fields[key], dtype=float)

    def _alpha(self, fields: Mapping[str, Any], keys: Sequence[str]) -> np.ndarray:
        """The summed fraction of the components named by keys (the set they occupy together)."""
        a = self._get(fields, keys[0])
        for k in keys[1:]:
            a = a + self._get(fields, k)
        return a

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, columns={self.columns})"


def _alpha_keys(component: str | Sequence[str]) -> tuple[str, ...]:
    names = (component,) if isinstance(component, str) else tuple(component)
    return tuple(f"alpha.{c}" for c in names)


class _FieldSampler(Probe):
    """Common part of point and line probes: fields interpolated at fixed points."""

    def _setup_fields(self, grid, fields: list[str], vectors: set[str]):
        self.grid = grid
        self.fields = fields
        self.vector = {f: (f == "u" or f.startswith("u.") or f in vectors) for f in fields}
        names = axis_names(grid)
        cols, units = [], []
        for f in fields:
            if self.vector[f]:
                cols += [f"{f}_{a}" for a in names]
                units += [_field_unit(f)] * grid.ndim
            else:
                cols.append(f)
                units.append(_field_unit(f))
        return cols, units

    def _values(self, fields: Mapping[str, Any]) -> np.ndarray:
        """(ncolumns, npoints) array of interpolated values."""
        out = []
        for f in self.fields:
            a = self._get(fields, f)
            want = (self.grid.ndim,) + tuple(self.grid.shape) if self.vector[f] else tuple(self.grid.shape)
            if a.shape != want:
                hint = " (list it under 'vectors' if it is a vector)" if a.ndim == self.grid.ndim + 1 else ""
                raise ValueError(f"probe {self.name!r}: field {f!r} has shape {a.shape}, expected {want}{hint}")
            v = self._interp(a)
            out.append(v if self.vector[f] else v[None])
        return np.concatenate(out, axis=0)


class PointProbe(_FieldSampler):
    type = "point"

    def __init__(self, name, grid, at, fields, vectors=()):
        super().__init__(name)
        self.at = tuple(float(c) for c in at)
        self.columns, self.units = self._setup_fields(grid, list(fields), set(vectors))
        self._interp = _Interpolator(grid, [np.array([c]) for c in self.at])

    def sample(self, fields, t):
        vals = self._values(fields)[:, 0].tolist()
        self._set_final(vals)
        return [[float(t)] + vals]


class LineProbe(_FieldSampler):
    type = "line"

    def __init__(self, name, grid, start, end, n, fields, vectors=()):
        super().__init__(name)
        self.start = np.asarray(start, dtype=float)
        self.end = np.asarray(end, dtype=float)
        self.n = int(n)
        lam = np.linspace(0.0, 1.0, self.n)
        pts = self.start[None, :] + lam[:, None] * (self.end - self.start)[None, :]
        self.s = lam * float(np.linalg.norm(self.end - self.start))
        self.points = pts
        cols, units = self._setup_fields(grid, list(fields), set(vectors))
        self.columns, self.units = ["s"] + cols, ["m"] + units
        self._interp = _Interpolator(grid, [pts[:, d] for d in range(grid.ndim)])

    def sample(self, fields, t):
        vals = self._values(fields)  # (ncol, n)
        block = np.concatenate([self.s[None, :], vals], axis=0).T.tolist()
        self.final_value = block
        t = float(t)
        return [[t] + row for row in block]

    def restore(self, rows):
        if rows:
            tl = rows[-1][0]
            self.final_value = [list(r[1:]) for r in rows if r[0] == tl]


class GaugeProbe(Probe):
    type = "gauge"

    def __init__(self, name, grid, x, component="water", level=0.0, threshold=0.5,
                 max_droplet_cells=2):
        super().__init__(name)
        self.grid = grid
        self.x = tuple(float(c) for c in x)
        self.component = component
        self.keys = _alpha_keys(component)
        self.level = float(level)
        self.threshold = float(threshold)
        self.max_droplet_cells = int(max_droplet_cells)
        self.columns, self.units = ["eta"], ["m"]
        self._interp = _Interpolator(grid, [np.array([c]) for c in self.x],
                                     axes=list(range(grid.ndim - 1)))
        self._zc = grid.centers(grid.ndim - 1)
        self._dz = grid.dx[-1]

    def surface(self, alpha: np.ndarray) -> float:
        """Surface elevation z (not minus level) from the alpha field; NaN if dry."""
        a = self._interp(np.asarray(alpha, dtype=float))[0]
        return self.surface_of_profile(a)

    def surface_of_profile(self, a: np.ndarray) -> float:
        thr = self.threshold
        wet = a > thr
        if not wet.any():
            return math.nan
        d = np.diff(np.concatenate([[0], wet.astype(np.int8), [0]]))
        starts = np.flatnonzero(d == 1)
        ends = np.flatnonzero(d == -1) - 1
        top = ends[0]
        for s, e in zip(starts[1:], ends[1:]):
            if e - s + 1 > self.max_droplet_cells:
                top = e
        ak = a[top]
        an = a[top + 1] if top + 1 < a.size else 0.0
        return float(self._zc[top] + (ak - thr) / (ak - an) * self._dz)

    def sample(self, fields, t):
        eta = self.surface(self._alpha(fields, self.keys)) - self.level
        self.final_value = eta
        return [[float(t), eta]]


class ExtentProbe(Probe):
    type = "extent"

    def __init__(self, name, grid, component, axis, mode="max", at=None, threshold=0.5, contiguous=False):
        super().__init__(name)
        self.contiguous = bool(contiguous)
        self.grid = grid
        self.component = component
        self.keys = _alpha_keys(component)
        self.axis = int(axis)
        self.mode = mode
        self.threshold = float(threshold)
        self.at = None if at is None else tuple(float(c) for c in at)
        self.columns = [f"{axis_names(grid)[self.axis]}_{mode}"]
        self.units = ["m"]
        others = [d for d in range(grid.ndim) if d != self.axis]
        self._interp = (None if self.at is None else
                        _Interpolator(grid, [np.array([c]) for c in self.at], axes=others))

    def value(self, alpha: np.ndarray) -> float:
        a = np.asarray(alpha, dtype=float)
        if self._interp is not None:
            prof = self._interp(a)  # (1, n_axis)
        else:
            prof = np.moveaxis(a, self.axis, -1)
        if self.contiguous:
            prof = longest_run_only(prof, self.threshold)
        pos = _crossing(prof, self.grid.centers(self.axis), self.grid.dx[self.axis],
                        self.threshold, self.mode)
        if np.all(np.isnan(pos)):
            return math.nan
        return float(np.nanmax(pos) if self.mode == "max" else np.nanmin(pos))

    def sample(self, fields, t):
        v = self.value(self._alpha(fields, self.keys))
        self.final_value = v
        return [[float(t), v]]


def longest_run_only(prof: np.ndarray, threshold: float) -> np.ndarray:
    """Zero every cell of each line (last axis) outside its longest run of cells >= threshold.

    A runout measured this way ignores detached blobs (droplets, a film that broke off ahead of
    the pile): the extent is the end of the main body along the line.
    """
    flat = prof.reshape(-1, prof.shape[-1])
    out = np.zeros_like(flat)
    for k, line in enumerate(flat):  # host side, one line per probe sample: cheap
        on = np.concatenate([[0], (line >= threshold).astype(int), [0]])
        edges = np.flatnonzero(np.diff(on))
        if edges.size == 0:
            continue
        starts, ends = edges[::2], edges[1::2]
        j = int(np.argmax(ends - starts))
        lo, hi = starts[j], ends[j]
        # keep the partial cells on either side of the run: the crossing interpolates into them
        lo, hi = max(lo - 1, 0), min(hi + 1, line.size)
        out[k, lo:hi] = line[lo:hi]
    return out.reshape(prof.shape)


class IntegralProbe(Probe):
    type = "integral"
    QUANTITIES = ("volume", "kinetic_energy", "potential_energy")

    def __init__(self, name, grid, component, quantity="volume", density=None, gravity=None, open_frac=None):
        """``component``: a component or a sequence of them (their integrals summed);
        ``density``: its density, or one per component (kg/m^3), needed by the energies;
        ``open_frac``: the cells' open (fluid) fraction around embedded solids, whose alpha
        is a fraction of the open volume; None without solids."""
        super().__init__(name)
        if quantity not in self.QUANTITIES:
            raise ValueError(f"probe {name!r} (integral): 'quantity' must be one of "
                             f"{list(self.QUANTITIES)}, got {quantity!r}")
        self.keys = _alpha_keys(component)
        dens = None if density is None else tuple(float(d) for d in np.broadcast_to(density, (len(self.keys),)))
        if quantity != "volume" and (dens is None or (quantity == "potential_energy" and gravity is None)):
            raise ValueError(f"probe {name!r} (integral): 'quantity' {quantity} needs the density of "
                             f"component {component!r}" + (" and the gravity vector" if quantity == "potential_energy" else ""))
        self.grid = grid
        self.component = component
        self.quantity = quantity
        self.density = dens
        self.columns = [quantity]
        planar = grid.ndim == 2 and not grid.axisymmetric
        self.units = (["m^2" if planar else "m^3"] if quantity == "volume"
                      else ["J/m" if planar else "J"])
        self._w = np.broadcast_to(grid.cell_volume * grid.full_volume_factor, grid.shape)
        if open_frac is not None:
            self._w = self._w * np.asarray(open_frac, dtype=float)
        if quantity == "potential_energy":
            # -g . x per cell (J/kg), fixed for the run
            self._potential = -sum(float(g) * x for g, x in zip(gravity, grid.mesh()))

    def value(self, alpha: np.ndarray, u: np.ndarray | None = None) -> float:
        """alpha: the component's fraction, or one per component stacked on a leading axis."""
        a = np.asarray(alpha, dtype=float)
        a = (a[None] if a.ndim == self.grid.ndim else a) * self._w
        if self.quantity == "volume":
            return float(sum(np.sum(ak) for ak in a))
        if self.quantity == "potential_energy":
            return float(sum(d * np.sum(ak * self._potential) for d, ak in zip(self.density, a)))
        usq = np.sum(np.asarray(u, dtype=float) ** 2, axis=0)
        return float(sum(0.5 * d * np.sum(ak * usq) for d, ak in zip(self.density, a)))

    def sample(self, fields, t):
        u = self._get(fields, "u") if self.quantity == "kinetic_energy" else None
        v = self.value(np.stack([self._get(fields, k) for k in self.keys]), u)
        self.final_value = v
        return [[float(t), v]]


# --------------------------------------------------------------------------------------------
# construction from dicts
# --------------------------------------------------------------------------------------------
_ALLOWED = {
    "point": {"at", "fields", "vectors"},
    "gauge": {"x", "component", "level", "threshold", "max_droplet_cells"},
    "line": {"start", "end", "n", "fields", "vectors"},
    "extent": {"component", "axis", "mode", "at", "threshold", "contiguous"},
    "integral": {"component", "quantity"},
}
PROBE_TYPES = tuple(_ALLOWED)


class _Spec:
    def __init__(self, spec: Mapping, grid, components: list[str]):
        self.spec, self.grid, self.components = spec, grid, list(components)
        self.name = spec.get("name")
        self.type = spec.get("type")

    def err(self, key: str, msg: str) -> ValueError:
        return ValueError(f"probe {self.name!r} ({self.type}): '{key}' {msg}")

    def number(self, key, default=None, required=False):
        if key not in self.spec:
            if required:
                raise self.err(key, "is required")
            return default
        v = self.spec[key]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not math.isfinite(float(v)):
            raise self.err(key, f"must be a finite number, got {v!r}")
        return float(v)

    def coords(self, key, n, axes, required=True, scalar_ok=False):
        """A list of n numbers along the given axes, each inside the domain."""
        if key not in self.spec:
            if required:
                raise self.err(key, "is required")
            return None
        v = self.spec[key]
        if scalar_ok and n == 1 and isinstance(v, (int, float, np.integer, np.floating)) \
                and not isinstance(v, bool):
            v = [v]
        if not isinstance(v, (list, tuple, np.ndarray)) or len(v) != n or any(
                isinstance(c, bool) or not isinstance(c, (int, float, np.integer, np.floating))
                or not math.isfinite(float(c)) for c in v):
            names = axis_names(self.grid)
            raise self.err(key, f"must be {n} number(s) ({', '.join(names[d] for d in axes)}) "
                                f"for this {self.grid.ndim}D grid, got {v!r}")
        out = [float(c) for c in v]
        for c, d in zip(out, axes):
            lo, hi = self.grid.lo[d], self.grid.hi[d]
            tol = 1e-9 * (hi - lo)
            if not (lo - tol <= c <= hi + tol):
                raise self.err(key, f"has {axis_names(self.grid)[d]} = {c}, outside the domain [{lo}, {hi}]")
        return out

    def component_set(self, key="component", default=None):
        """One component, or a list of them (their fractions summed: e.g. the surface of water
        and slide together)."""
        v = self.spec.get(key, default)
        if v is None:
            raise self.err(key, "is required")
        if isinstance(v, (list, tuple)):
            if not v or len(set(v)) != len(v):
                raise self.err(key, f"must be a component or a non-empty list of distinct components, got {list(v)!r}")
            return tuple(self._one_component(key, c) for c in v)
        return self._one_component(key, v)

    def _one_component(self, key, v):
        if v not in self.components:
            raise self.err(key, f"must be one of the components {self.components}, got {v!r}")
        return v

    def field_list(self, key="fields"):
        default = [f"alpha.{c}" for c in self.components] + ["p", "u"]
        v = self.spec.get(key, default)
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, (list, tuple)) or not v or not all(isinstance(f, str) and f for f in v):
            raise self.err(key, f"must be a non-empty list of field names, got {v!r}")
        for f in v:
            if f.startswith("alpha.") and f[6:] not in self.components:
                raise self.err(key, f"names {f!r} but the components are {self.components}")
        if len(set(v)) != len(v):
            raise self.err(key, f"lists a field twice: {v!r}")
        return list(v)

    def vectors(self):
        v = self.spec.get("vectors", [])
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, (list, tuple)) or not all(isinstance(f, str) for f in v):
            raise self.err("vectors", f"must be a list of field names, got {v!r}")
        return list(v)


def make_probe(spec: Mapping[str, Any], grid, components: list[str],
               densities: Mapping[str, float] | None = None, gravity: Sequence[float] | None = None,
               open_frac=None) -> Probe:
    """Build a probe from its dict spec; ValueError (one line, naming the key) if it is bad.

    ``densities`` (kg/m^3 per component) and ``gravity`` (m/s^2, one number per axis) are what
    ``integral`` probes of energy need; ``open_frac`` (the cells' open fraction around embedded
    solids) is what they need to weigh cut cells by their open volume."""
    if not isinstance(spec, Mapping):
        raise ValueError(f"probe spec must be a table/dict, got {type(spec).__name__}")
    name = spec.get("name")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise ValueError(f"probe {name!r}: 'name' must be a non-empty string of letters, digits, "
                         f"'_', '.', '-' (it names the CSV file)")
    ptype = spec.get("type")
    if ptype not in _ALLOWED:
        raise ValueError(f"probe {name!r}: 'type' must be one of {list(PROBE_TYPES)}, got {ptype!r}")
    unknown = sorted(set(spec) - _ALLOWED[ptype] - {"name", "type"})
    if unknown:
        raise ValueError(f"probe {name!r} ({ptype}): unknown key '{unknown[0]}' "
                         f"(allowed: {sorted(_ALLOWED[ptype])})")
    s = _Spec(spec, grid, components)
    nd = grid.ndim
    if ptype == "point":
        return PointProbe(name, grid, s.coords("at", nd, range(nd)), s.field_list(), s.vectors())
    if ptype == "line":
        start = s.coords("start", nd, range(nd))
        end = s.coords("end", nd, range(nd))
        n = spec.get("n", 50)
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise s.err("n", f"must be an integer >= 2, got {n!r}")
        if start == end:
            raise s.err("end", "must differ from 'start'")
        return LineProbe(name, grid, start, end, int(n), s.field_list(), s.vectors())
    if ptype == "gauge":
        x = s.coords("x", nd - 1, range(nd - 1), scalar_ok=True)
        thr = s.number("threshold", 0.5)
        if not 0.0 < thr < 1.0:
            raise s.err("threshold", f"must be in (0, 1), got {thr}")
        mdc = spec.get("max_droplet_cells", 2)
        if isinstance(mdc, bool) or not isinstance(mdc, (int, np.integer)) or mdc < 0:
            raise s.err("max_droplet_cells", f"must be an integer >= 0, got {mdc!r}")
        return GaugeProbe(name, grid, x, s.component_set(default="water"), s.number("level", 0.0),
                          thr, int(mdc))
    if ptype == "extent":
        comp = s.component_set()
        ax = spec.get("axis")
        axis = axis_index(grid, ax)
        if axis is None:
            raise s.err("axis", f"must be one of {list(axis_names(grid))} (or 0..{nd - 1}), got {ax!r}")
        mode = spec.get("mode", "max")
        if mode not in ("max", "min"):
            raise s.err("mode", f"must be 'max' or 'min', got {mode!r}")
        others = [d for d in range(nd) if d != axis]
        at = s.coords("at", nd - 1, others, required=False, scalar_ok=True)
        thr = s.number("threshold", 0.5)
        if not 0.0 < thr < 1.0:
            raise s.err("threshold", f"must be in (0, 1), got {thr}")
        contiguous = spec.get("contiguous", False)
        if not isinstance(contiguous, bool):
            raise s.err("contiguous", f"must be true or false, got {contiguous!r}")
        return ExtentProbe(name, grid, comp, axis, mode, at, thr, contiguous)
    # integral
    comp = s.component_set()
    dens = [(densities or {}).get(c) for c in ((comp,) if isinstance(comp, str) else comp)]
    return IntegralProbe(name, grid, comp, spec.get("quantity", "volume"), None if None in dens else dens, gravity,
                         open_frac)
