"""Embedded solid boundaries with cut cells (set-up time, NumPy).

Solids are shapes (see :mod:`slidewave.grid.shapes`) that the fluid cannot enter.  On a MAC
grid they enter the flow solver through

* ``open_frac`` (grid.shape): the fluid (non-solid) fraction of each cell volume;
* ``face_frac[d]`` (grid.face_shape(d)): the open fraction of each face area ("aperture");
* the embedded wall inside each cut cell: its area (m^2; m^2 per radian in axisymmetric
  mode, i.e. the integral of r dl) and its vector W = integral of n dA with n the unit normal
  pointing into the fluid; W / |W| is the mean wall normal, |W| <= area with equality for a
  flat wall piece.

All are exact (up to round-off) for straight-edged 2D solids, 2D disks, axisymmetric
spheres, 3D boxes, planes, cylinders and rings; 3D spheres are as exact as their cell
fractions (quadrature, ~1e-13 per cell, see :mod:`slidewave.grid.regions`).  They satisfy
the discrete divergence theorem cell by cell: for each axis d,

    W_d = a_hi A_hi - a_lo A_lo        (A: face areas, a: apertures of the cell's two d-faces)

except on the radial axis of axisymmetric grids, where W_r = a_hi A_hi - a_lo A_lo - P with P
the planar (unweighted) fluid area of the cell, because div(e_r) = 1/r.

A face lying on a solid's boundary is closed (aperture 0); the wall there belongs to the
fluid-side cell.

Several solids: the solid fractions of cells and faces are summed and capped at 1.  This is
exact where no cell or face is cut by two solids; where solids overlap inside one cut cell
the solid fraction is over-estimated (up to the volume of the overlap) and the walls are
summed (a wall piece buried in another solid within such a cell is still counted).  Walls
of cells enclosed by solid (no open volume, no open face) are dropped.  To be exact, draw
touching solids as a single polygon.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np

from .mac import Grid
from .regions import (_CHUNK, _arc_integrals, _coerce, _cyl_disk, _finish, _snap3d, _sphere_cut_cells,
                      face_fraction, fill_fraction, polygon_of)
from .shapes import Below, Box, Cylinder, Plane, Ring, Shape, Sphere

__all__ = ["solid_fractions", "open_fill_fraction", "wall_area", "wall_normals", "embed", "EmbeddedGeometry",
           "wall_shear_cells", "wall_strain_cells", "shear_inverse_lengths"]


def _shapes(grid: Grid, shapes) -> tuple[Shape, ...]:
    if shapes is None:
        return ()
    if isinstance(shapes, Mapping) or not isinstance(shapes, Iterable):
        shapes = [shapes]
    return tuple(_coerce(grid, s) for s in shapes)


def _solid_parts(grid: Grid, shapes) -> list:
    """Per solid: (cell solid fraction, tuple of face solid fractions)."""
    return [(fill_fraction(grid, s), tuple(face_fraction(grid, s, d) for d in range(grid.ndim)))
            for s in shapes]


def _combine(grid: Grid, parts) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    solid = np.zeros(grid.shape)
    fsolid = [np.zeros(grid.face_shape(d)) for d in range(grid.ndim)]
    for c, f in parts:
        solid += c
        for d in range(grid.ndim):
            fsolid[d] += f[d]
    open_frac = _finish(1.0 - np.minimum(solid, 1.0))
    face_frac = tuple(_finish(1.0 - np.minimum(f, 1.0)) for f in fsolid)
    return open_frac, face_frac


def solid_fractions(grid: Grid, shapes) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """Open (fluid) fractions of the cells and faces around the solids ``shapes``.

    ``shapes``: a shape, a spec dict or a list of them.  Returns ``(open_frac, face_frac)``:
    open_frac has grid.shape, face_frac[d] has grid.face_shape(d); all in [0, 1]
    (r-weighted in axisymmetric mode).  Several solids: solid fractions summed and capped
    at 1 (exact when no cell or face is cut by two solids).
    """
    shapes = _shapes(grid, shapes)
    return _combine(grid, _solid_parts(grid, shapes))


def wall_area(grid: Grid, shapes, fractions=None) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """Area (m^2; per radian in axisymmetric mode) and vector of the embedded wall in each cell.

    Returns ``(area, vector)``: area has grid.shape; vector is a tuple over axes of arrays
    grid.shape holding W_d = integral over the wall in the cell of n_d dA, n the unit normal
    into the fluid.  Exact for straight-edged 2D solids, 3D boxes and planes, 2D disks,
    axisymmetric spheres and 3D cylinders/rings; 3D spheres as exact as their cell
    fractions (~1e-13 per cell, quadrature).  ``fractions`` = (open_frac, face_frac) from
    :func:`solid_fractions` saves recomputing them (they are only used to drop walls of
    cells enclosed by solid).
    """
    shapes = _shapes(grid, shapes)
    return _walls(grid, shapes, None, fractions)


def _walls(grid: Grid, shapes, parts, fractions):
    area = np.zeros(grid.shape)
    vec = [np.zeros(grid.shape) for _ in range(grid.ndim)]
    for k, s in enumerate(shapes):
        a, w = _shape_wall(grid, s, None if parts is None else parts[k])
        area += a
        for d in range(grid.ndim):
            vec[d] += w[d]
    if len(shapes) > 1:
        if fractions is None:
            fractions = _combine(grid, parts) if parts is not None else solid_fractions(grid, shapes)
        enclosed = _enclosed(grid, *fractions)
        area[enclosed] = 0.0
        for v in vec:
            v[enclosed] = 0.0
    return area, tuple(vec)


def _enclosed(grid: Grid, open_frac, face_frac) -> np.ndarray:
    m = open_frac == 0.0
    for d, f in enumerate(face_frac):
        lo = [slice(None)] * grid.ndim
        hi = [slice(None)] * grid.ndim
        lo[d] = slice(0, -1)
        hi[d] = slice(1, None)
        m &= (f[tuple(lo)] == 0.0) & (f[tuple(hi)] == 0.0)
    return m


def wall_normals(grid: Grid, open_frac: np.ndarray) -> tuple[np.ndarray, ...]:
    """Unit normals into the fluid in cut cells (0 < open_frac < 1), from grad(open_frac).

    Youngs-type estimate: centred differences smoothed with (1, 2, 1)/4 across the other
    axes (one-sided at the grid edges); zero outside cut cells.  Prefer the exact
    ``EmbeddedGeometry.wall_normal`` where the shapes are known.
    """
    a = np.asarray(open_frac, dtype=float)
    nd = a.ndim
    g = []
    for d in range(nd):
        gd = np.gradient(a, grid.dx[d], axis=d, edge_order=1) if a.shape[d] > 1 else np.zeros_like(a)
        for e in range(nd):
            if e != d and a.shape[e] > 2:
                p = np.pad(gd, [(1, 1) if k == e else (0, 0) for k in range(nd)], mode="edge")
                sl = [slice(None)] * nd
                s0, s1, s2 = list(sl), list(sl), list(sl)
                s0[e], s1[e], s2[e] = slice(0, -2), slice(1, -1), slice(2, None)
                gd = 0.25 * (p[tuple(s0)] + 2.0 * p[tuple(s1)] + p[tuple(s2)])
        g.append(gd)
    mag = np.sqrt(sum(x * x for x in g))
    cut = (a > 0.0) & (a < 1.0) & (mag > 0)
    safe = np.where(cut, mag, 1.0)
    return tuple(np.where(cut, x / safe, 0.0) for x in g)


@dataclass(frozen=True)
class EmbeddedGeometry:
    """Everything the solvers need about embedded solids on one grid (see module docstring).

    open_frac: grid.shape; face_frac[d]: grid.face_shape(d); wall_area: grid.shape (m^2,
    per radian if axisymmetric); wall_vector[d] = integral of n_d dA (same units);
    wall_normal[d]: unit mean normal into the fluid (0 where there is no wall).
    """
    open_frac: np.ndarray
    face_frac: tuple[np.ndarray, ...]
    wall_area: np.ndarray
    wall_vector: tuple[np.ndarray, ...]
    wall_normal: tuple[np.ndarray, ...]

    @property
    def cut(self) -> np.ndarray:
        """Cells containing a piece of wall (open_frac may still be 1 if the wall lies on a face)."""
        return self.wall_area > 0.0


def embed(grid: Grid, shapes) -> EmbeddedGeometry:
    """Open fractions, apertures and walls of the solids ``shapes`` (shape, dict or list)."""
    shapes = _shapes(grid, shapes)
    parts = _solid_parts(grid, shapes)
    fr = _combine(grid, parts)
    area, vec = _walls(grid, shapes, parts, fr)
    mag = np.sqrt(sum(v * v for v in vec))
    pos = mag > 1e-14 * max(float(np.max(area)) if area.size else 0.0, 1e-300)
    safe = np.where(pos, mag, 1.0)
    normal = tuple(np.where(pos, v / safe, 0.0) for v in vec)
    return EmbeddedGeometry(fr[0], fr[1], area, vec, normal)


# --------------------------------------------------------------------------------------
# walls of single shapes
# --------------------------------------------------------------------------------------
def _shape_wall(grid: Grid, s: Shape, part=None):
    """(area, vector) of one solid; ``part`` = its (cell, faces) solid fractions if known."""
    if grid.ndim == 2:
        if isinstance(s, Sphere):
            return _circle_wall(grid, s)
        return _poly_wall(grid, polygon_of(grid, s))
    s = _snap3d(grid, s)
    if isinstance(s, (Plane, Below)):
        return _flat_wall_from_faces(grid, s, part)
    if isinstance(s, Box):
        return _box_wall3d(grid, s)
    if isinstance(s, (Cylinder, Ring)):
        return _cyl_wall3d(grid, s)
    if isinstance(s, Sphere):
        return _sphere_wall3d(grid, s, part)
    raise ValueError(f"{type(s).__name__.lower()} is not supported on 3D grids")


def _poly_wall(grid: Grid, P: np.ndarray):
    """Exact wall of a polygon: each edge is cut at the grid lines, pieces go to their cells.

    A piece lying on a grid line goes to the cell on its fluid side.
    """
    nx, ny = grid.shape
    xn, yn = grid.nodes(0), grid.nodes(1)
    area = np.zeros(grid.shape)
    W = [np.zeros(grid.shape), np.zeros(grid.shape)]
    if P.shape[0] == 0:
        return area, tuple(W)
    Q = np.roll(P, -1, axis=0)
    I, J, WL, N0, N1 = [], [], [], [], []
    for a, b in zip(P, Q):
        d = b - a
        L = math.hypot(d[0], d[1])
        if L == 0.0:
            continue
        if (max(a[0], b[0]) < xn[0] or min(a[0], b[0]) > xn[-1]
                or max(a[1], b[1]) < yn[0] or min(a[1], b[1]) > yn[-1]):
            continue
        nf = (d[1] / L, -d[0] / L)  # right normal: out of a counter-clockwise solid
        ts = [np.array([0.0, 1.0])]
        if d[0] != 0:
            t = (xn - a[0]) / d[0]
            ts.append(t[(t > 0) & (t < 1)])
        if d[1] != 0:
            t = (yn - a[1]) / d[1]
            ts.append(t[(t > 0) & (t < 1)])
        t = np.unique(np.concatenate(ts))
        tm = 0.5 * (t[:-1] + t[1:])
        dl = np.diff(t) * L
        xm = a[0] + tm * d[0]
        ym = a[1] + tm * d[1]
        i = np.searchsorted(xn, xm, side="right") - 1
        j = np.searchsorted(yn, ym, side="right") - 1
        if d[0] == 0 and nf[0] < 0:  # vertical piece on a grid line: fluid on the left
            on = (i >= 0) & (i <= nx) & (xn[np.clip(i, 0, nx)] == xm)
            i = np.where(on, i - 1, i)
        if d[1] == 0 and nf[1] < 0:
            on = (j >= 0) & (j <= ny) & (yn[np.clip(j, 0, ny)] == ym)
            j = np.where(on, j - 1, j)
        ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        w = dl * (xm if grid.axisymmetric else 1.0)
        I.append(i[ok]); J.append(j[ok]); WL.append(w[ok])
        N0.append(np.full(int(ok.sum()), nf[0])); N1.append(np.full(int(ok.sum()), nf[1]))
    if I:
        I, J, WL = np.concatenate(I), np.concatenate(J), np.concatenate(WL)
        N0, N1 = np.concatenate(N0), np.concatenate(N1)
        np.add.at(area, (I, J), WL)
        np.add.at(W[0], (I, J), WL * N0)
        np.add.at(W[1], (I, J), WL * N1)
    return area, tuple(W)


def _index_range(c, r, nodes):
    n = nodes.size - 1
    i0 = max(0, int(np.searchsorted(nodes, c - r, side="right")) - 1)
    i1 = min(n, int(np.searchsorted(nodes, c + r, side="left")))
    return i0, max(i0, i1)


def _circle_wall(grid: Grid, s: Sphere):
    """Wall of a 2D disk (planar) or of a ball centred on the axis (axisymmetric)."""
    xn, yn = grid.nodes(0), grid.nodes(1)
    area = np.zeros(grid.shape)
    W = [np.zeros(grid.shape), np.zeros(grid.shape)]
    (cx, cy), R = s.center, s.radius
    i0, i1 = _index_range(cx, R, xn)
    j0, j1 = _index_range(cy, R, yn)
    if i1 <= i0 or j1 <= j0:
        return area, tuple(W)
    I0, Ic, Is, Icc, Isc = _arc_integrals(cx, cy, R, xn[i0:i1, None], xn[i0 + 1:i1 + 1, None],
                                          yn[None, j0:j1], yn[None, j0 + 1:j1 + 1])
    blk = (slice(i0, i1), slice(j0, j1))
    if grid.axisymmetric:  # r = R cos(theta): integral of r dl = R^2 cos, n_r = cos, n_z = sin
        area[blk] = R * R * Ic
        W[0][blk] = R * R * Icc
        W[1][blk] = R * R * Isc
    else:
        area[blk] = R * I0
        W[0][blk] = R * Ic
        W[1][blk] = R * Is
    return area, tuple(W)


def _flat_wall_from_faces(grid: Grid, s: Shape, part=None):
    """Wall of a 3D half-space from its own apertures: W_d = -(s_hi - s_lo) A_d; area = |W|."""
    W = []
    for d in range(grid.ndim):
        f = face_fraction(grid, s, d) if part is None else part[1][d]
        lo = [slice(None)] * grid.ndim
        hi = [slice(None)] * grid.ndim
        lo[d], hi[d] = slice(0, -1), slice(1, None)
        A = float(np.prod([h for e, h in enumerate(grid.dx) if e != d]))
        W.append(-(f[tuple(hi)] - f[tuple(lo)]) * A)
    area = np.sqrt(sum(w * w for w in W))
    return area, tuple(W)


def _fluid_side_index(nodes, c, sign):
    """Cell index along an axis of a wall at coordinate c with normal sign*e_d (fluid side)."""
    k = np.searchsorted(nodes, c, side="right" if sign > 0 else "left") - 1
    return int(k)


def _box_wall3d(grid: Grid, s: Box):
    area = np.zeros(grid.shape)
    W = [np.zeros(grid.shape) for _ in range(3)]
    for d in range(3):
        others = [e for e in range(3) if e != d]
        ov = []
        for e in others:
            n = grid.nodes(e)
            ov.append(np.maximum(0.0, np.minimum(s.hi[e], n[1:]) - np.maximum(s.lo[e], n[:-1])))
        A2 = ov[0][:, None] * ov[1][None, :]
        for c, sign in ((s.lo[d], -1.0), (s.hi[d], 1.0)):
            if not math.isfinite(c):
                continue
            k = _fluid_side_index(grid.nodes(d), c, sign)
            if not 0 <= k < grid.shape[d]:
                continue
            idx = [slice(None)] * 3
            idx[d] = k
            area[tuple(idx)] += A2
            W[d][tuple(idx)] += sign * A2
    return area, tuple(W)


def _cyl_wall3d(grid: Grid, s):
    xn, yn, zn = (grid.nodes(e) for e in range(3))
    area = np.zeros(grid.shape)
    W = [np.zeros(grid.shape) for _ in range(3)]
    cx, cy = s.center
    zlen = np.maximum(0.0, np.minimum(s.z[1], zn[1:]) - np.maximum(s.z[0], zn[:-1]))
    sides = [(s.r_outer, 1.0), (s.r_inner, -1.0)] if isinstance(s, Ring) else [(s.radius, 1.0)]
    for R, sign in sides:
        if R <= 0:
            continue
        i0, i1 = _index_range(cx, R, xn)
        j0, j1 = _index_range(cy, R, yn)
        if i1 <= i0 or j1 <= j0:
            continue
        I0, Ic, Is, _, _ = _arc_integrals(cx, cy, R, xn[i0:i1, None], xn[i0 + 1:i1 + 1, None],
                                          yn[None, j0:j1], yn[None, j0 + 1:j1 + 1])
        blk = (slice(i0, i1), slice(j0, j1))
        area[blk] += R * I0[:, :, None] * zlen
        W[0][blk] += sign * R * Ic[:, :, None] * zlen
        W[1][blk] += sign * R * Is[:, :, None] * zlen
    D = _cyl_disk(s, xn[:-1, None], xn[1:, None], yn[None, :-1], yn[None, 1:])
    for c, sign in ((s.z[0], -1.0), (s.z[1], 1.0)):
        if not math.isfinite(c):
            continue
        k = _fluid_side_index(zn, c, sign)
        if 0 <= k < grid.shape[2]:
            area[:, :, k] += D
            W[2][:, :, k] += sign * D
    return area, tuple(W)


def _sphere_wall3d(grid: Grid, s: Sphere, part=None):
    """Sphere surface in each cut cell, from the exact apertures and volume fractions.

    W_d = a_hi A_hi - a_lo A_lo (divergence theorem for e_d), and with F = x - c, whose
    divergence is 3 and whose flux through the sphere is R per unit area,
    R * area = sum_d [(X_hi - c_d) a_hi - (X_lo - c_d) a_lo] A_d - 3 * open volume.
    """
    if part is None:
        part = (fill_fraction(grid, s), tuple(face_fraction(grid, s, d) for d in range(3)))
    open_v = (1.0 - part[0]) * float(np.prod(grid.dx))
    M = -3.0 * open_v
    W = []
    for d in range(3):
        a = 1.0 - part[1][d]
        A = float(np.prod([h for e, h in enumerate(grid.dx) if e != d]))
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[d], hi[d] = slice(0, -1), slice(1, None)
        X = grid.nodes(d) - s.center[d]
        sh = [1, 1, 1]
        sh[d] = X.size - 1
        W.append((a[tuple(hi)] - a[tuple(lo)]) * A)
        M = M + (X[1:].reshape(sh) * a[tuple(hi)] - X[:-1].reshape(sh) * a[tuple(lo)]) * A
    _, cut = _sphere_cut_cells(grid, s)
    area = np.where(cut, np.maximum(M, 0.0) / s.radius, 0.0)
    W = [np.where(cut, w, 0.0) for w in W]
    return area, tuple(W)


def wall_shear_cells(grid: Grid, geom: EmbeddedGeometry, delta_min: float = 0.1) -> tuple:
    """Per cut cell, the geometry of the no-slip shear of its embedded wall.

    No-slip is u = 0 at the wall for every velocity component. The wall in a cut cell (area A,
    unit normal n into the fluid) is the plane that cuts the cell's open fraction off the
    cell; each open d-face, its centroid a distance delta from that plane, takes the share
    s = face fraction / the sum of the cell's two d-face fractions (1/2 each where both are
    whole) of the viscous flux eta A (u_d - 0) / delta: an implicit drag eta c per face with
    c = A s / delta, so that a uniform flow u in a cell whose faces lie at one distance from
    the wall feels eta A u / delta, the wall shear of a flow along it (whatever its direction
    to the grid) and a resistance of the same size to flow across it (u_n grows only as the
    square of the distance from a wall, so that part vanishes with h).

    A wall lying on a closed face (open fraction 1) is the ghost-cell wall of a domain side:
    the drag takes only the tangential part, c (1 - n_d^2) (exact for a wall on a grid line),
    and the cell's normal strain across that face (u = 0 on the wall) stays in the viscous
    operator. In a cell the wall crosses (0 < open fraction < 1) a closed face lies in the
    solid, away from the wall: the normal strain across it would count the wall's shear a
    second time (a staircase wall beside the cut one), so it is left out (``keep`` = 0).

    delta: the distance from the wall of the centroid of the face's open part, at least
    ``delta_min`` x the smallest cell size. Returns (c_lo, c_hi, keep), tuples over the axes of
    grid.shape arrays: c (m; per radian if axisymmetric) for the cell's lower / upper d-face (0
    on closed faces and uncut cells; the drag on a face is the sum over the two cells beside it
    of eta c, eta each cell's own viscosity), keep the weight (0 or 1) of the cell's normal
    strain along d.

    Poiseuille flow between two cut-cell walls (tests/test_core_physics.py), flow rate against
    G W^3 / (12 nu) at h = 1/16, 1/32 (t = 1 s): a channel at 26.6 deg +2.51 / +0.44 %
    (order 2.5), at 45 deg -1.33 / -1.24 % (along 45 deg every cut cell has the same shape and
    the error falls slowly; before ``shear_inverse_lengths`` wrapped at periodic seams, with
    h = 1/64: +2.8 / +0.51 / +0.08 % and -1.36 / -1.24 / -0.95 %); with the normal strains across closed faces
    kept, -1.8 / -1.3 % and -5.4 / -4.0 % on the two coarser (t = 3 s). Until 2026-12-22 every
    face took the tangential part A (1 - n_d^2) / (2 delta) only, and nothing on a closed face's
    share: for a flow along a wall at angle theta to x that is cos^2 theta of the shear on u_x,
    and the same channels gave +12.3 / +5.6 / +2.7 % and +19.4 / +9.4 % (t = 3 s; first order)."""
    from ..numerics.plic import plane_alpha

    nd = grid.ndim
    h = np.asarray(grid.dx, dtype=float)
    cut = (geom.wall_area > 0.0) & (geom.open_frac > 0.0)
    crossed = cut & (geom.open_frac < 1.0)
    n = np.stack([np.asarray(x) for x in geom.wall_normal])  # into the fluid
    # plic convention: the fluid is m . x <= alpha with m pointing out of it, m = -n
    m = -n
    alpha = np.asarray(plane_alpha(m, np.clip(geom.open_frac, 0.0, 1.0), tuple(h)))
    floor = delta_min * float(h.min())
    c_lo, c_hi, keep = [], [], []
    for d in range(nd):
        tang = [a for a in range(nd) if a != d]
        ffs, dists = [], []
        for side in (0, 1):
            idx = [slice(None)] * nd
            idx[d] = slice(side, grid.shape[d] + side)
            ff = np.asarray(geom.face_frac[d], dtype=float)[tuple(idx)]
            # distance of the wall from the centroid of the face's open part: the wall-normal
            # distance is linear over the face, so that is the face-centre value on an uncut
            # face and half the largest corner value on a face the wall crosses
            x = [0.5 * h[a] for a in range(nd)]
            x[d] = side * h[d]
            centre = alpha - sum(m[a] * x[a] for a in range(nd))
            corner = alpha - m[d] * x[d] - sum(np.minimum(m[a], 0.0) * h[a] for a in tang)  # largest corner value
            ffs.append(ff)
            dists.append(np.maximum(np.where(ff < 1.0, 0.5 * corner, centre), floor))
        total = ffs[0] + ffs[1]
        part = np.where(crossed, 1.0, 1.0 - n[d] ** 2)
        out = []
        for ff, dist in zip(ffs, dists):
            share = np.where(cut & (total > 0.0), ff / np.where(total > 0.0, total, 1.0), 0.0)
            out.append(np.where(share > 0.0, geom.wall_area * share * part / dist, 0.0))
        c_lo.append(out[0])
        c_hi.append(out[1])
        closed = (ffs[0] <= 0.0) | (ffs[1] <= 0.0)
        keep.append(np.where(crossed & closed, 0.0, 1.0))
    return tuple(c_lo), tuple(c_hi), tuple(keep)


def wall_strain_cells(grid: Grid, geom: EmbeddedGeometry) -> tuple:
    """Per cut cell, what its strain rate and its wall pressure need of its embedded wall:
    (normal, inv_area, centre_dist, skew).

    normal: tuple over the axes of the unit wall normal into the fluid; inv_area: 1 / the
    wall's area (1/m^2, per radian if axisymmetric); centre_dist: the distance (m) of the cell
    centre, where its pressure lives, from the wall's plane (``wall_shear_cells``), negative
    where the centre lies in the solid; skew[d][e] (d != e; 0 for d == e): the difference
    along e of the open-part centroids of the cell's upper and lower d-faces over h_d, so that
    the difference of two face velocities spans du_d/dx_d + skew du_d/dx_e. All 0 off the cut
    cells of ``wall_shear_cells``.

    With its (c_lo, c_hi) the wall-normal derivative of u_d at the wall is
    (c_lo u_lo + c_hi u_hi) / A, the rate the wall drag imposes (u_d / delta on each open
    d-face, by the faces' shares), and du_d/dx_e there is that times n_e
    (``numerics.kinematics.embedded_wall_gradient``). A wall on a grid line has
    centre_dist = h / 2, the half cell of a domain wall (``Model.basal``)."""
    from ..numerics.plic import plane_alpha
    from ..numerics.stencil import sl

    cut = (geom.wall_area > 0.0) & (geom.open_frac > 0.0)
    inv_area = np.where(cut, 1.0 / np.where(cut, geom.wall_area, 1.0), 0.0)
    n = np.stack([np.asarray(x, dtype=float) for x in geom.wall_normal])
    h = np.asarray(grid.dx, dtype=float)
    # the fluid is m . x <= alpha in cell coordinates (plic convention, m = -n, |m| = 1)
    alpha = np.asarray(plane_alpha(-n, np.clip(geom.open_frac, 0.0, 1.0), tuple(h)))
    centre = alpha + sum(n[a] * 0.5 * h[a] for a in range(grid.ndim))
    nd = grid.ndim
    skew = []
    for d in range(nd):
        row = []
        for e in range(nd):
            if e == d:
                row.append(np.zeros(grid.shape))
                continue
            off = _face_centroid_offset(grid, geom, d, e)
            k = grid.shape[d]
            diff = (off[sl(nd, d, slice(1, k + 1))] - off[sl(nd, d, slice(0, k))]) / h[d]
            row.append(np.where(cut, diff, 0.0))
        skew.append(tuple(row))
    return (tuple(np.where(cut, x, 0.0) for x in n), inv_area, np.where(cut, centre, 0.0), tuple(skew))


def _face_centroid_offset(grid: Grid, geom: EmbeddedGeometry, d: int, e: int) -> np.ndarray:
    """Offset along axis e (m) of the centroid of each d-face's open part from the face centre.

    A face the wall crosses (0 < face fraction < 1) is open at the end its wall normal n (into
    the fluid, the mean over the cut cells beside the face) points to: along e by
    sign(n_e) (1 - f) h_e / 2, weighted by n_e^2 / sum over the face's tangential axes of n^2
    (exact for a wall normal to e, zero for a wall parallel to e). 0 on uncut faces."""
    nd = grid.ndim
    ff = np.asarray(geom.face_frac[d], dtype=float)
    cutc = ((geom.wall_area > 0.0) & (geom.open_frac > 0.0)).astype(float)
    nf = []
    for a in range(nd):
        x = np.asarray(geom.wall_normal[a], dtype=float) * cutc
        pad = [(0, 0)] * nd
        pad[d] = (1, 1)
        x = np.pad(x, pad, mode="edge")
        lo = [slice(None)] * nd
        hi = [slice(None)] * nd
        lo[d], hi[d] = slice(None, -1), slice(1, None)
        nf.append(x[tuple(lo)] + x[tuple(hi)])
    tang = sum(nf[a] ** 2 for a in range(nd) if a != d)
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(tang > 0, nf[e] ** 2 / tang, 0.0)
    crossed = (ff > 0.0) & (ff < 1.0)
    return np.where(crossed, np.sign(nf[e]) * w * (1.0 - ff) * 0.5 * grid.dx[e], 0.0)


def shear_inverse_lengths(grid: Grid, geom: EmbeddedGeometry, min_frac: float = 0.25,
                          periodic: tuple = ()) -> tuple:
    """Per edge pair (d, e), d < e: (1 / L for du_d/dx_e, 1 / L for du_e/dx_d) on the (d, e) edges (1/m).

    L is the distance along the derivative's axis between the centroids of the open parts of
    the two faces the difference spans: h on uncut faces, shorter or longer next to a wall that
    crosses a cell (at least ``min_frac`` h). With L = h there the shear between a cut face
    and its neighbour is first order; with the centroid distance (and the wall shear measured
    from the same centroid, ``wall_shear_cells``) the channel flow rate past a wall
    inside a cell converges at second order. Edges on the domain sides keep 1/h; on a
    ``periodic`` axis (one flag per axis) the seam's edges span the last face and the first.
    (Until 2026-12-22 they kept 1/h too: a cut cell at a seam saw another shear length than
    its copies elsewhere.)"""
    nd = grid.ndim
    out = []
    for d in range(nd):
        for e in range(d + 1, nd):
            pair = []
            for a, b in ((d, e), (e, d)):  # derivative of u_a along b
                off = _face_centroid_offset(grid, geom, a, b)
                n = off.shape[b]
                lo = [slice(None)] * nd
                hi = [slice(None)] * nd
                lo[b], hi[b] = slice(0, n - 1), slice(1, n)
                L = grid.dx[b] + off[tuple(hi)] - off[tuple(lo)]
                inv = 1.0 / np.maximum(L, min_frac * grid.dx[b])
                pad = [(0, 0)] * nd
                pad[b] = (1, 1)
                inv = np.pad(inv, pad, constant_values=1.0 / grid.dx[b])
                if periodic and periodic[b]:
                    first, last = [slice(None)] * nd, [slice(None)] * nd
                    first[b], last[b] = slice(0, 1), slice(n - 1, n)
                    seam = 1.0 / np.maximum(grid.dx[b] + off[tuple(first)] - off[tuple(last)], min_frac * grid.dx[b])
                    ends = [slice(None)] * nd
                    for k in (0, n):
                        ends[b] = slice(k, k + 1)
                        inv[tuple(ends)] = seam
                pair.append(inv)
            out.append(tuple(pair))
    return tuple(out)


# --------------------------------------------------------------------------------------
# initial regions around solids
# --------------------------------------------------------------------------------------
SAMPLES = {2: 1024, 3: 2048}  #: sample points per doubly cut cell (open_fill_fraction)
FIT_TOL = 1e-10  #: fill - open below this: the region may lie in the open part (round-off)


def _cell_samples(ndim: int, n: int) -> np.ndarray:
    """n points (n, ndim) in the unit cube, a Kronecker (R_d) low-discrepancy set: its
    coordinates are irrational, so none falls on a 'nice' line such as a 45 deg slope
    through the grid's corners, where two shapes touching along the line would both
    claim it (shapes are closed sets)."""
    phi = 2.0
    for _ in range(64):  # the root of x^(d+1) = x + 1
        phi = (1.0 + phi) ** (1.0 / (ndim + 1))
    a = phi ** -np.arange(1, ndim + 1)
    return np.mod(0.5 + np.arange(1, n + 1)[:, None] * a[None, :], 1.0)


def open_fill_fraction(grid: Grid, shape, solids, fill: np.ndarray | None = None,
                       open_frac: np.ndarray | None = None) -> np.ndarray:
    """The component fraction (of the open volume, in [0, 1]) an initial region ``shape``
    gives each cell around the solids ``solids``; 0 in closed cells.

    The VOF's convention in a cut cell is a full cell holding the fraction alpha of its open
    part (:mod:`slidewave.numerics.vof`), and its volume is alpha x open x V. Two kinds of
    cut cell (cut by the solid and by the region's boundary) then need different values:

    - the region lies wholly in the open part (a sand layer drawn on a ramp, touching it):
      alpha = fill / open, so the region keeps its whole volume and the cell is not left part
      air under the sand (with alpha = fill, a 4 cm block on a 35 deg ramp at 1 cm cells lost
      2.7 % of its volume, and its cut cells were air pockets along the base);
    - the region also covers part of the solid there (water "below" a level crossing a ramp):
      alpha = fill, the region's fraction of the whole cell, as if the solid were not cut out.
      That is the value a flat free surface has in the full-cell picture, which keeps water at
      rest over a ramp at rest: the geometric (fill - |region ∩ solid|) / open is not a
      function of height alone and drove a 1.4 m/s current in 0.2 s (32x16 cells).

    Elsewhere both are the fill fraction (open 1, or fill 0 or 1). Which kind a cell is comes
    from ``SAMPLES`` points per cell (``_cell_samples``): none inside both the region and a
    solid, and fill <= open (to ``FIT_TOL``), is the first. Exact (as the fill fractions) in
    every cell of the first kind. ``fill`` and ``open_frac`` save recomputing them."""
    shape = _coerce(grid, shape)
    shapes = _shapes(grid, solids)
    f = fill_fraction(grid, shape) if fill is None else np.asarray(fill, float)
    if not shapes:
        return f
    o = solid_fractions(grid, shapes)[0] if open_frac is None else np.asarray(open_frac, float)
    out = np.where(o > 0.0, f, 0.0)
    idx = np.nonzero((o > 0.0) & (o < 1.0) & (f > 0.0) & (f <= o + FIT_TOL))  # round-off: fill = open + 1e-15
    if idx[0].size:
        nd = grid.ndim
        u = _cell_samples(nd, SAMPLES[nd])
        lo = np.stack([grid.nodes(d)[idx[d]] for d in range(nd)], axis=-1)  # (m, nd)
        h = np.asarray(grid.dx)
        overlap = np.empty(idx[0].size, bool)
        step = max(1, _CHUNK // u.shape[0])
        for a in range(0, idx[0].size, step):
            pts = lo[a:a + step, None, :] + u[None, :, :] * h  # (k, n, nd)
            in_solid = np.zeros(pts.shape[:2], bool)
            for s in shapes:
                in_solid |= s.contains(pts)
            overlap[a:a + step] = np.any(in_solid & shape.contains(pts), axis=1)
        sel = tuple(i[~overlap] for i in idx)
        out[sel] = f[sel] / o[sel]
    return _finish(out)
