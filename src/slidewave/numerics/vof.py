"""Geometric (PLIC) volume-of-fluid transport: direction-split, bounded, volume-conserving.

Scheme (Weymouth & Yue 2010, J. Comput. Phys. 229, 2853), one 1-D sweep per axis, the sweep
order alternating with the step parity (x, y[, z] on even steps, reversed on odd ones):

    c* = c - (A F_hi - A F_lo) / V + c_c dt (A u_hi - A u_lo) / V,

with F the volume of the component crossing a face during dt per unit face area (geometric, from
the PLIC interface reconstructed at the start of each sweep, see ``plic``), A the face areas, V
the cell volumes, and c_c = 1 where c^n > 1/2 (else 0) frozen for the whole step. Each face
flux enters the two cells it separates with opposite signs, and the c_c terms add up to
c_c times the full discrete divergence over the step, so with a discretely divergence-free
velocity sum(c V) is conserved to round-off; 0 <= c <= 1 holds exactly when, in each sweep and
cell, dt * (inflow through its two faces) / V <= 1/2 and dt * (outflow) / V <= 1/2 (see
:func:`vof_cfl`; per-face |u| dt / dx <= 1/4 is always enough, <= 1/2 where the 1-D flow
through a cell does not converge from both sides).

Geometry
--------
- Normals: mixed Youngs-centred (MYC, default) or Youngs (``method="youngs"``), in cell-index
  coordinates, with zero-gradient (replicated) values outside the domain; see
  ``plic.interface_normal``.
- Planar 2D and 3D: the flux through a face is u dt times the filled fraction of the strip of
  width |u| dt next to the face in the upwind cell (``plic.box_volume`` of that strip), exact
  (u dt or 0) for full and empty donors. Each face is evaluated once, from its donor cell.
- Axisymmetric (r, z): c is the r-weighted fraction (per-radian volume r dr dz); the plane is
  placed so that its r-weighted volume is c (``plic.axi_alpha``), and the flux is the r-weighted
  fluid volume of the donor strip whose r-weighted volume is exactly A |u| dt (for the r-faces
  the strip width solves r_f w -/+ w^2/2 = r_f |u| dt), per unit face area. A full strip thus
  carries exactly u dt and strips are true parts of the cell, so the conservation and
  boundedness statements above hold unchanged with the r-weighted A and V (a planar strip
  fraction with r-weighted A and V, as in some codes, overshoots by O(dt dr / r) in
  radial flow). Radial flow u_r ~ 1/r moves vertical interfaces exactly.

Several components
------------------
``alpha`` has a leading component axis; each component is reconstructed and advected on its own
against "the rest" (all others and the background together), with the same velocity. Each
component's volume is conserved to round-off and each stays in [0, 1]. Where two advected
components share cells, their two independent interfaces are not made consistent: where they
share a straight contact and no background is present, the two reconstructions are
complementary and the sum stays 1; at triple points (component / component / background, e.g.
the corners of a slide block resting on water) and in cells where the two are mixed (a slide
breaking up in water) the strips of both can overlap or leave a gap. What a step leaves above a
sum of 1 is handed to the face neighbours with room, every component in proportion to its
share (``_redistribute_sum``; conservative, bounded, a no-op where nothing overlaps); what is
left, in cells whose neighbours are full, is then passed through those neighbours to room one
cell further, ``SPREAD_PASSES`` times (``_spread_sum``, each followed by ``_redistribute_sum``).
Measured (tests/test_vof.py, 64^2): block on a water layer, half a revolution, max(sum - 1) =
0.002, no cell with sum - 1 > 0.01, excess volume 3.9e-5 of the components' volume (0.039, 2
cells, 6.9e-5 with the neighbours' room only; 0.27, 6 cells, 7e-4 without either); a slide
disk stirred into a water layer by a single vortex, 500 steps, 0.0010, 0 cells, 8.3e-6 (0.026,
6 cells, 7.1e-5; 0.53, 16 cells, 1.0e-3); ``examples/inlet_slide.toml`` (320x80, t = 1.2 s),
max sum 1.001, 0 cells above 1.01, 2.2e-6 m^2 of overlap (1.058, 14 cells, 4.6e-5 m^2 with
the neighbours' room only). Nothing is clipped or renormalised (that would break each component's
conservation); callers that need the background fraction should use max(0, 1 - sum(alpha)) or
renormalise for the material properties only.

Round-off clipping
------------------
After the step, values within ``clip_tol`` (default 1e-14) outside [0, 1] are set to the bound;
this changes a component's volume by at most clip_tol * V per clipped cell (round-off level;
the raw excursions measured over a Zalesak revolution are -6e-17 and 1 + 2.2e-16). Larger
excursions (CFL violated, inconsistent cut-cell data) are left in place, visible.

Performance (XLA:CPU)
---------------------
All work is elementwise or a 3x3(x3) stencil; per sweep the normal and the plane offset are
stored once (``plic.materialize``: XLA would otherwise recompute them inside every consumer),
then each face evaluates its donor strip in one fused loop. Transcendental calls are avoided
(``plic._cbrt``). Measured on the shared 2-core development machine: see
``benchmarks/bench_vof.py``.

Cut cells
---------
``open_frac`` (open volume fraction per cell) scales V, ``face_frac`` (open aperture per face)
scales A. Cells with ``open_frac <= OPEN_MIN`` are closed: their faces carry nothing and their
alpha is returned as 0. The geometry inside a cut cell is that of a full cell holding the fluid
fraction c of its open part (the solid is not cut out of the PLIC polygon), with two
corrections that keep that picture consistent:

- the donor strip of a face is face_frac / open_frac times the full-cell width |u| dt / h, so
  that it holds the share of the donor's open volume that actually leaves (a fixed |u| dt / h
  let a cut cell whose face is more open than the cell lose more air than it held: sand at
  1.003-1.005 along a 35 deg ramp);
- for the interface normal only, closed cells take the mean of the open cells around them
  (``_extend_into_solids``): read as empty, the solid turned the normals of the cut cells beside
  it towards the wall, their strips then carried air in and not out, and air stayed in the cut
  cells under a slide (1e-5 m^2 in 7-13 cells of ``tests/cases/slide_into_water.toml``; now 0-1
  cells, below 2.4e-7 m^2).

Cut cells much smaller than their faces still break the CFL bound above at the convective time
step (one cell of open fraction 0.007 took sand to 1.09 and water to -0.19); what a step pushes
out of [0, 1] is handed to the face neighbours as extra face fluxes (``_redistribute``), so each
component stays in [0, 1] and keeps its volume, and the returned fluxes still reproduce the
update (the momentum advection uses them).
"""
from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from ..grid.mac import Grid
from . import plic

CLIP_TOL = 1e-14
OPEN_MIN = 1e-12


_materialize = plic.materialize


from .stencil import sl as _sl  # noqa: E402  (one index helper for all MAC code)


def _lo_hi(x, axis):
    """Values at the low and high end of a face array along ``axis`` (kept as length-1 axes)."""
    nd = x.ndim
    return x[_sl(nd, axis, slice(0, 1))], x[_sl(nd, axis, slice(-1, None))]


def _cells_lo_hi(x, axis):
    """(face array) -> the values on the low face and on the high face of every cell."""
    nd = x.ndim
    return x[_sl(nd, axis, slice(None, -1))], x[_sl(nd, axis, slice(1, None))]


# --------------------------------------------------------------------------------------------
# face fluxes from the upwind (donor) cell's reconstruction
# --------------------------------------------------------------------------------------------
def _donor(x, ax, up):
    """Face-shaped value of the cell field x (with axis ax) taken from the upwind cell; zero
    outside the domain."""
    w = [(0, 0)] * x.ndim
    w[ax] = (1, 1)
    p = jnp.pad(x, w)
    nd = x.ndim
    return jnp.where(up, p[_sl(nd, ax, slice(None, -1))], p[_sl(nd, ax, slice(1, None))])


def _strip(ud, dt, h, ax, up, cut):
    """Width of the donor strip in the donor's index units: |u| dt / h, times face_frac / open_frac
    of the donor on cut cells (``cut`` = (face_frac along d, open_frac) or None), so that the strip
    holds, in the donor's full-cell picture, the share of its open volume that actually leaves
    (A face_frac |u| dt / (V open_frac)), capped at the whole cell."""
    s = jnp.abs(ud) * (dt / h)
    if cut is None:
        return s, None
    ff, of = cut
    od = _donor(of[None], ax, up)
    ratio = jnp.where(od > 0.0, ff[None] / jnp.where(od > 0.0, od, 1.0), 1.0)
    return jnp.minimum(s * ratio, 1.0), ratio


def _flux_planar(n, A, cr, ud, dt, h, ax, d, cut=None):
    """Volume per unit area crossing each face along d: u dt times the filled fraction of the
    strip of width s next to the face in the donor cell ([1 - s, 1] if u > 0, [0, s] if not),
    s = |u| dt / h on full cells (see ``_strip`` for cut cells).
    A is the reflected plane offset (plic._alpha) of each cell."""
    up = ud > 0.0
    s, _ = _strip(ud, dt, h, ax, up, cut)
    nd_ = [_donor(x, ax, up) for x in n]
    Ad = _donor(A, ax, up)
    cd = _donor(cr, ax, up)
    M = [jnp.abs(x) * s if k == d else jnp.abs(x) for k, x in enumerate(nd_)]
    q = jnp.where(up, jnp.maximum(nd_[d], 0.0), jnp.maximum(-nd_[d], 0.0))
    f = plic._frac(M, Ad - q * (1.0 - s))
    f = jnp.where(cd >= 1.0, 1.0, jnp.where(cd <= 0.0, 0.0, f))
    return ud * dt * f


def _flux_axi(n, a, cr, ud, dt, grid: Grid, ax, d, rho0, cut=None):
    """Axisymmetric version: the r-weighted fluid volume of the donor strip whose r-weighted
    volume is A_face |u| dt (times face_frac / open_frac of the donor on cut cells), as a
    fraction of that strip, times u dt. a: unreflected plane offsets."""
    up = ud > 0.0
    h = grid.dx[d]
    s0 = jnp.abs(ud) * (dt / h)
    s, ratio = _strip(ud, dt, h, ax, up, cut)
    # the strip's fluid volume per unit face area is h * rvol / (face r-weight); scaled back by
    # s0 / s to the volume per unit area that crosses (the strip is s / s0 times the face's)
    back = 1.0 if ratio is None else s0 / jnp.where(s > 0.0, s, 1.0)
    n0, n1 = (_donor(x, ax, up) for x in n)
    ad = _donor(a, ax, up)
    cd = _donor(cr, ax, up)
    if d == 0:
        rho_f = (grid.lo[0] / grid.dx[0] + np.arange(grid.shape[0] + 1, dtype=float)).reshape(1, -1, 1)
        sgn = jnp.where(up, -1.0, 1.0)
        den = rho_f + jnp.sqrt(jnp.maximum(rho_f * rho_f + sgn * 2.0 * rho_f * s, 0.0))
        w = jnp.clip(2.0 * rho_f * s / jnp.where(den > 0.0, den, 1.0), 0.0, 1.0)
        lo = jnp.where(up, 1.0 - w, 0.0)
        area, mom = plic.area_moment((n0, n1), ad - n0 * lo, (w, 1.0))
        rvol = (rho_f - jnp.where(up, w, 0.0)) * area + mom
        pos = rho_f > 0.0
        mag = jnp.where(pos, h * rvol / np.where(rho_f > 0.0, rho_f, 1.0), 0.0) * back
    else:
        lo = jnp.where(up, 1.0 - s, 0.0)
        area, mom = plic.area_moment((n0, n1), ad - n1 * lo, (1.0, s))
        mag = h * (rho0 * area + mom) / (rho0 + 0.5) * back
    f = jnp.where(up, mag, -mag)
    return jnp.where(cd >= 1.0, ud * dt, jnp.where(cd <= 0.0, 0.0, f))


# --------------------------------------------------------------------------------------------
# geometry (face areas, inverse volumes, closed cells)
# --------------------------------------------------------------------------------------------
def _geometry(grid: Grid, open_frac, face_frac):
    """(A, inv_v, is_open, cut): face areas, inverse open volumes, open cells and the cut-cell
    fractions (face_frac per axis, open_frac) with the missing one filled with ones; is_open and
    cut are None without either."""
    ndim = grid.ndim
    V = grid.cell_volume
    areas = [grid.face_area(d) for d in range(ndim)]
    if open_frac is None and face_frac is None:
        return areas, 1.0 / V, None, None
    of = jnp.ones(grid.shape) if open_frac is None else jnp.asarray(open_frac, jnp.float64)
    ffs = tuple(jnp.ones(grid.face_shape(d)) if face_frac is None else jnp.asarray(face_frac[d], jnp.float64)
                for d in range(ndim))
    is_open = of > OPEN_MIN
    inv_v = jnp.where(is_open, 1.0 / (V * jnp.where(is_open, of, 1.0)), 0.0)
    op = is_open.astype(jnp.float64)
    A = []
    for d in range(ndim):
        first, last = _lo_hi(op, d)
        left = jnp.concatenate([first, op], axis=d)
        right = jnp.concatenate([op, last], axis=d)
        A.append(areas[d] * ffs[d] * left * right)
    return A, inv_v, is_open, (ffs, of)


def vof_cfl(u, dt, grid: Grid, open_frac=None, face_frac=None):
    """Largest per-sweep volume CFL number: max over axes and cells of
    dt * max(inflow, outflow through the cell's two faces along that axis) / V.
    :func:`advect_vof` keeps every component in [0, 1] when this is <= 1/2."""
    A, inv_v, _, _ = _geometry(grid, open_frac, face_frac)
    worst = 0.0
    for d in range(grid.ndim):
        q = A[d] * u[d]
        q_lo, q_hi = _cells_lo_hi(q, d)
        inflow = jnp.maximum(q_lo, 0.0) + jnp.maximum(-q_hi, 0.0)
        outflow = jnp.maximum(q_hi, 0.0) + jnp.maximum(-q_lo, 0.0)
        worst = jnp.maximum(worst, jnp.max(dt * jnp.maximum(inflow, outflow) * inv_v))
    return worst


# --------------------------------------------------------------------------------------------
# one sweep
# --------------------------------------------------------------------------------------------
def _extend_into_solids(c, closed, ndim):
    """c with each closed (solid) cell set to the mean of the open cells in its 3x3(x3)
    neighbourhood, for the interface normal only: a solid read as empty turns the normals of the
    cut cells next to it towards the wall, and the strips then hold the background there."""
    op = 1.0 - closed
    num, den = plic._pad_edge(c * op, ndim), plic._pad_edge(jnp.broadcast_to(op, c.shape), ndim)
    lead = c.ndim - ndim
    for k in range(ndim):
        num, den = plic._s3(num, lead + k), plic._s3(den, lead + k)
    ext = jnp.where(den > 0.0, num / jnp.where(den > 0.0, den, 1.0), 0.0)
    return jnp.where(closed > 0.0, ext, c)


def _sweep(c, cc, d, u, dt, grid: Grid, A, inv_v, inflow, method, live, cut=None, closed=None):
    ndim = grid.ndim
    ax = d + 1  # component axis first
    ud = u[d][None]
    cr = jnp.clip(c, 0.0, 1.0)
    cn = cr if closed is None else _extend_into_solids(cr, closed, ndim)
    # materialise the normal once (otherwise XLA recomputes the stencil in every consumer)
    n = _materialize(plic._normal_raw(cn, ndim, method, live), live)
    if grid.axisymmetric:
        rho0 = (grid.lo[0] / grid.dx[0] + np.arange(grid.shape[0], dtype=float)).reshape(1, -1, 1)
        a = _materialize(plic.axi_alpha(n, cr, rho0), live)
        flux = _flux_axi(n, a, cr, ud, dt, grid, ax, d, rho0, cut)
    else:
        M, _ = plic._reflect(n, (1.0,) * ndim)
        a = _materialize(plic._alpha(M, cr), live)
        flux = _flux_planar(n, a, cr, ud, dt, grid.dx[d], ax, d, cut)

    nd = c.ndim
    if inflow is not None and inflow[d] is not None:
        in_lo, in_hi = inflow[d]
        ub_lo, ub_hi = _lo_hi(ud, ax)
        if in_lo is not None:
            add = jnp.maximum(ub_lo, 0.0) * dt * jnp.expand_dims(jnp.asarray(in_lo, jnp.float64), ax)
            flux = flux.at[_sl(nd, ax, slice(0, 1))].add(add)
        if in_hi is not None:
            add = jnp.minimum(ub_hi, 0.0) * dt * jnp.expand_dims(jnp.asarray(in_hi, jnp.float64), ax)
            flux = flux.at[_sl(nd, ax, slice(-1, None))].add(add)

    Ad = A[d] if isinstance(A[d], np.ndarray) else A[d][None]
    vol = Ad * flux
    q = Ad * ud * dt
    vol_lo, vol_hi = _cells_lo_hi(vol, ax)
    q_lo, q_hi = _cells_lo_hi(q, ax)
    c_new = c - inv_v * ((vol_hi - vol_lo) - cc * (q_hi - q_lo))
    if not isinstance(A[d], np.ndarray):
        flux = jnp.where(Ad > 0.0, flux, 0.0)
    return c_new, flux


# --------------------------------------------------------------------------------------------
# small cut cells: conservative redistribution of what the step pushed out of [0, 1]
# --------------------------------------------------------------------------------------------
def _open_face_masks(A, grid: Grid, periodic=None, is_open=None):
    """Per axis: 1 on the inner faces with an open aperture: the interior faces (face_shape(d)
    less its two ends), or along a periodic axis the n faces k + 1/2 (the last one the seam,
    open where both cells beside it are)."""
    out = []
    for d in range(grid.ndim):
        Ad = jnp.broadcast_to(jnp.asarray(A[d], jnp.float64), grid.face_shape(d))
        if periodic is not None and periodic[d]:
            m = Ad[_sl(grid.ndim, d, slice(1, None))] > 0.0
            if is_open is not None:  # the seam's A was formed from one side's cell only
                m = m & is_open & jnp.roll(is_open, -1, axis=d)
            out.append(m.astype(jnp.float64))
        else:
            out.append((Ad[_sl(grid.ndim, d, slice(1, -1))] > 0.0).astype(jnp.float64))
    return out


def _pad_axis(x, ax, lo, hi):
    w = [(0, 0)] * x.ndim
    w[ax] = (lo, hi)
    return jnp.pad(x, w)


def _pairs(x, ax, per=False):
    """The two cells beside each inner face along ax (see ``_open_face_masks``)."""
    if per:
        return x, jnp.roll(x, -1, axis=ax)
    return _cells_lo_hi(x, ax)


def _to_faces(T, ax, per=False):
    """Inner-face values to a full face array: zero on the domain's ends, or along a periodic
    axis the seam's value on both of them."""
    if per:
        return jnp.concatenate([T[_sl(T.ndim, ax, slice(-1, None))], T], axis=ax)
    return _pad_axis(T, ax, 1, 1)


def _neighbour_sum(x, masks, lead: int = 0, periodic=None):
    """Sum over each cell's face neighbours across open faces of the cell field x (``lead``
    leading axes before the grid's)."""
    tot = 0.0
    for d, m in enumerate(masks):
        ax, per = d + lead, bool(periodic and periodic[d])
        L, R = _pairs(x, ax, per)  # the two cells beside each inner face
        # each cell gets R of the face above it and L of the face below it
        if per:
            tot = tot + m * R + jnp.roll(m * L, 1, axis=ax)
        else:
            tot = tot + _pad_axis(m * R, ax, 0, 1) + _pad_axis(m * L, ax, 1, 0)
    return tot


def _redistribute(c, A, inv_v, grid: Grid, periodic=None, is_open=None):
    """Move each cell's excess over 1 (and its deficit below 0) to (from) its face neighbours
    across open faces, as extra face fluxes, so that every component stays in [0, 1] and keeps
    its volume to round-off.

    Cut cells much smaller than their faces (open_frac << face_frac) can take in or let out
    more than their volume in one step at the convective CFL; limiting dt by them would cost
    factors of 10-100 (a 35 deg ramp at 1 cm cells has open fractions down to 0.007). The
    excess goes to the neighbours in proportion to their room (1 - c) V, the deficit is taken in
    proportion to their content c V; a neighbour shared by several such cells splits its room
    (content) evenly between them, so no neighbour is pushed out of [0, 1]. What the neighbours
    cannot take stays in place. Cells inside [0, 1] with no such neighbour are untouched
    (bitwise). ``periodic``: per axis, whether its two ends are one seam (neighbours across it).
    Returns (c_new, transfers): transfers[d] (face-shaped, m^3 or per-radian volume) signed
    along +d."""
    f64 = jnp.float64
    V = jnp.where(inv_v > 0.0, 1.0 / jnp.where(inv_v > 0.0, inv_v, 1.0), 0.0)
    over = jnp.maximum(c - 1.0, 0.0) * V
    under = jnp.maximum(-c, 0.0) * V
    room = jnp.clip(1.0 - c, 0.0, 1.0) * V
    cont = jnp.clip(c, 0.0, 1.0) * V
    ndim = grid.ndim
    masks = [m[None] for m in _open_face_masks(A, grid, periodic, is_open)]  # leading component axis
    nsum = partial(_neighbour_sum, masks=masks, lead=1, periodic=periodic)
    share_room = room / jnp.maximum(nsum((over > 0.0).astype(f64)), 1.0)
    share_cont = cont / jnp.maximum(nsum((under > 0.0).astype(f64)), 1.0)
    R, C = nsum(share_room), nsum(share_cont)
    fo = jnp.where(R > 0.0, jnp.minimum(1.0, over / jnp.where(R > 0.0, R, 1.0)), 0.0)
    fu = jnp.where(C > 0.0, jnp.minimum(1.0, under / jnp.where(C > 0.0, C, 1.0)), 0.0)
    transfers = []
    for d in range(ndim):
        ax, per = d + 1, bool(periodic and periodic[d])
        (foL, foR), (fuL, fuR), (srL, srR), (scL, scR) = (_pairs(x, ax, per) for x in (fo, fu, share_room, share_cont))
        transfers.append(_to_faces(masks[d] * (foL * srR - foR * srL + fuR * scL - fuL * scR), ax, per))
    return _apply(c, inv_v, transfers)


def _sum_parts(c, inv_v):
    """(V, tot, over, share): each cell's open volume, the components' sum, its excess over 1
    as a volume, and each component's part of the sum."""
    inv = jnp.broadcast_to(jnp.asarray(inv_v, jnp.float64), c.shape)[0]
    V = jnp.where(inv > 0.0, 1.0 / jnp.where(inv > 0.0, inv, 1.0), 0.0)
    tot = jnp.sum(c, axis=0)
    over = jnp.maximum(tot - 1.0, 0.0) * V
    share = jnp.where(tot > 0.0, c / jnp.where(tot > 0.0, tot, 1.0), 0.0)
    return V, tot, over, share


def _apply(c, inv_v, transfers):
    """(c after the face transfers (volumes, signed along +d, leading component axis), transfers)."""
    div = 0.0
    for d, T in enumerate(transfers):
        T_lo, T_hi = _cells_lo_hi(T, d + 1)
        div = div + (T_hi - T_lo)
    return c - inv_v * div, transfers


def _redistribute_sum(c, A, inv_v, grid: Grid, periodic=None, is_open=None):
    """Move each cell's excess of the components' sum over 1 to its face neighbours with room
    (1 - sum > 0), as extra face fluxes of every component in proportion to its share of the
    cell, so that the components no longer overlap there; each keeps its volume to round-off
    and stays in [0, 1] (a neighbour takes at most its room, split evenly between the cells that
    push into it; what the neighbours cannot take stays in place).

    Several components are advected independently against "the rest" (see the module notes):
    in mixed cells of two components their reconstructions can both put fluid on the same side,
    and their strips then carry up to twice the volume the strip holds. In a granular slide
    plunging into water that drifts far: sums up to 2.0 (water and slide both full in one cell)
    in ``validation``-style inlet runs. The receiving neighbours are mostly the gaps the same
    overlap left behind (the total volume is fixed, so overlap elsewhere is a gap).
    ``periodic`` as for ``_redistribute``. Cells with sum <= 1 and no such neighbour are
    untouched (bitwise).
    Returns (c_new, transfers): transfers[d] of shape (m, *face_shape(d)), volume, signed along +d."""
    f64 = jnp.float64
    V, tot, over, share = _sum_parts(c, inv_v)
    room = jnp.clip(1.0 - tot, 0.0, 1.0) * V
    masks = _open_face_masks(A, grid, periodic, is_open)
    nsum = partial(_neighbour_sum, masks=masks, periodic=periodic)
    share_room = room / jnp.maximum(nsum((over > 0.0).astype(f64)), 1.0)
    R = nsum(share_room)
    fo = jnp.where(R > 0.0, jnp.minimum(1.0, over / jnp.where(R > 0.0, R, 1.0)), 0.0)
    transfers = []
    for d in range(grid.ndim):
        per = bool(periodic and periodic[d])
        (foL, foR), (srL, srR) = _pairs(fo, d, per), _pairs(share_room, d, per)
        shL, shR = _pairs(share, d + 1, per)
        transfers.append(_to_faces(masks[d][None] * ((foL * srR)[None] * shL - (foR * srL)[None] * shR), d + 1, per))
    return _apply(c, inv_v, transfers)


def _spread_sum(c, A, inv_v, grid: Grid, periodic=None, is_open=None):
    """Hand every cell's excess of the components' sum over 1 to all its open face neighbours
    in proportion to their volume, room or not (each component by its share, but no more of it
    than the neighbour's room for that component, split between the cells that push into it):
    what a full neighbour gets it passes on in the next ``_redistribute_sum``, so the excess
    travels through full cells to room further away. Every component stays in [0, 1] and keeps
    its volume."""
    f64 = jnp.float64
    V, _, over, share = _sum_parts(c, inv_v)
    masks = _open_face_masks(A, grid, periodic, is_open)
    nsum = partial(_neighbour_sum, masks=masks, periodic=periodic)
    W = nsum(V)  # the open volume around each cell
    go = jnp.where(W > 0.0, over / jnp.where(W > 0.0, W, 1.0), 0.0)  # per unit receiving volume
    room_k = jnp.clip(1.0 - c, 0.0, 1.0) * V[None] / jnp.maximum(nsum((over > 0.0).astype(f64)), 1.0)[None]
    transfers = []
    for d in range(grid.ndim):
        per = bool(periodic and periodic[d])
        (gL, gR), (VL, VR) = _pairs(go, d, per), _pairs(V, d, per)
        (shL, shR), (rL, rR) = _pairs(share, d + 1, per), _pairs(room_k, d + 1, per)
        up = jnp.minimum((gL * VR)[None] * shL, rR)  # low cell to high cell
        down = jnp.minimum((gR * VL)[None] * shR, rL)
        transfers.append(_to_faces(masks[d][None] * (up - down), d + 1, per))
    return _apply(c, inv_v, transfers)


SPREAD_PASSES = 2


def _add_transfers(fluxes, transfers, A):
    """Face fluxes (per unit open face area) plus a redistribution's transfers (volumes)."""
    return tuple(f + jnp.where(A[d] > 0.0, T / jnp.where(A[d] > 0.0, A[d], 1.0), 0.0)
                 for d, (f, T) in enumerate(zip(fluxes, transfers)))


def _finish(c, fluxes, A, inv_v, is_open, grid: Grid, clip_tol, periodic=None):
    """After the sweeps: the redistributions (cut cells out of [0, 1], overlapping components)
    with their transfers added to the face fluxes, then round-off clipping."""
    passes = []
    if is_open is not None:
        passes.append(_redistribute)
    if c.shape[0] > 1:  # several components: undo their overlap where it formed
        passes += [_redistribute_sum] + [_spread_sum, _redistribute_sum] * SPREAD_PASSES
    for fn in passes:
        c, transfers = fn(c, A, inv_v, grid, periodic, is_open)
        fluxes = _add_transfers(fluxes, transfers, A)
    c = jnp.where((c < 0.0) & (c > -clip_tol), 0.0, c)
    c = jnp.where((c > 1.0) & (c < 1.0 + clip_tol), 1.0, c)
    return c, fluxes


@partial(jax.jit, static_argnames=("grid", "periodic", "clip_tol"))
def finish_periodic(c, fluxes, grid: Grid, periodic: tuple, open_frac=None, face_frac=None, *,
                    clip_tol=CLIP_TOL):
    """The end of :func:`advect_vof` (``finish=False``) on a grid with periodic axes: the
    redistributions see the neighbours across each seam, as ``vof_periodic`` needs (on its
    ghost-extended grid the outer ghost layers are wrong by then, and cutting them off would
    lose or gain what moved into them). Same returns as ``advect_vof``."""
    A, inv_v, is_open, _ = _geometry(grid, open_frac, face_frac)
    if is_open is not None:
        inv_v = inv_v[None]
    return _finish(c, tuple(fluxes), A, inv_v, is_open, grid, clip_tol, periodic)


@partial(jax.jit, static_argnames=("grid", "method", "clip_tol", "finish"))
def advect_vof(alpha, u, dt, grid: Grid, step, inflow=None, open_frac=None, face_frac=None, *,
               method="myc", clip_tol=CLIP_TOL, finish=True):
    """Advance the advected components' volume fractions by one time step.

    alpha: (m, *grid.shape) volume fractions of the m advected components (fraction of the
        cell's open volume; r-weighted in axisymmetric mode); the background is 1 - sum.
    u: tuple of ndim face-velocity arrays, ``u[d].shape == grid.face_shape(d)`` (m/s), zero on
        wall and solid faces; discretely divergence-free for exact conservation.
    dt: time step (s), may be traced. grid: static Grid.
    step: int or traced int; even: sweeps x, y[, z], odd: reversed.
    inflow: optional tuple over axes of (lo, hi) (either may be None) arrays of shape
        (m, *face-slice) (grid.shape without axis d): fraction of each component carried in
        through that boundary where the face velocity points into the domain (default 0).
    open_frac / face_frac: optional cut-cell fractions (shape grid.shape / tuple of
        face_shape(d)); default all ones.
    method: interface normal, "myc" (mixed Youngs-centred, default) or "youngs".
    clip_tol: excursions outside [0, 1] up to this size are set to the bound (round-off).
    finish: False leaves out the redistributions and the clipping, for ``vof_periodic``, which
        applies them (:func:`finish_periodic`) on the grid without its ghost layers.

    Returns (alpha_new, flux): flux[d] of shape (m, *grid.face_shape(d)) is the volume of each
    component that crossed each face during dt per unit (open) face area (m), signed along +d;
    the volume is flux * A * face_frac, the background's flux is u[d] * dt - flux[d].sum(0).
    With cut cells it includes the redistribution's transfers (``_redistribute``), which can
    cross faces where u = 0 and make |flux| exceed |u| dt there.
    """
    alpha = jnp.asarray(alpha, jnp.float64)
    if alpha.ndim != grid.ndim + 1 or tuple(alpha.shape[1:]) != tuple(grid.shape):
        raise ValueError(f"alpha must have shape (m, *{grid.shape}), got {alpha.shape}")
    if len(u) != grid.ndim or any(tuple(jnp.shape(u[d])) != grid.face_shape(d) for d in range(grid.ndim)):
        raise ValueError("u must hold ndim face arrays with u[d].shape == grid.face_shape(d)")
    dt = jnp.asarray(dt, jnp.float64)
    u = tuple(jnp.asarray(x, jnp.float64) for x in u)
    A, inv_v, is_open, cut = _geometry(grid, open_frac, face_frac)
    if is_open is not None:
        alpha = jnp.where(is_open[None], alpha, 0.0)
        inv_v = inv_v[None]
    cc = (alpha > 0.5).astype(jnp.float64)
    live = jnp.isfinite(dt)  # traced, always true (see _materialize)
    closed = None if is_open is None else (~is_open).astype(jnp.float64)[None]

    def run(order):
        c = alpha
        fluxes = [None] * grid.ndim
        for d in order:
            cut_d = None if cut is None else (cut[0][d], cut[1])
            c, fluxes[d] = _sweep(c, cc, d, u, dt, grid, A, inv_v, inflow, method, live, cut_d, closed)
        return c, tuple(fluxes)

    fwd = tuple(range(grid.ndim))
    c, fluxes = jax.lax.cond(jnp.asarray(step) % 2 == 0, lambda: run(fwd), lambda: run(fwd[::-1]))
    if not finish:
        return c, fluxes
    return _finish(c, fluxes, A, inv_v, is_open, grid, clip_tol)
