"""Periodic axes for the VOF transport, by ghost extension around ``vof.advect_vof``.

Along each periodic axis the fields are extended by ``GHOST`` wrapped cells on both sides and
the ordinary (walled) transport runs on the extended grid; the interior is cut out again. A
direction-split step needs the donor strip and the 3-point normal stencil to be right for every
interior cell in each of its ndim sweeps, and errors from the extended grid's closed ends
reach two cells per sweep (donor cell plus its normal stencil), so 4 layers cover 3D; the two
seam faces see identical data and get identical fluxes, so volume is conserved to round-off as
without periodicity. The redistributions that end a step (cut cells pushed out of [0, 1],
overlapping components) reach further, so they run afterwards on the grid itself with the
neighbours across each seam (``vof.finish_periodic``).
"""
from __future__ import annotations

import jax.numpy as jnp

from ..grid.mac import Grid
from . import stencil as st
from .vof import advect_vof, finish_periodic

GHOST = 4  # one sweep reaches two cells (donor + 3-point normal stencil); ndim + 1 layers for 3D


def _wrap_cells(x, axis: int, g: int):
    n = x.ndim
    return jnp.concatenate([x[st.sl(n, axis, slice(-g, None))], x, x[st.sl(n, axis, slice(0, g))]], axis=axis)


def _wrap_faces(x, axis: int, g: int):
    """Face arrays (last face == first face): extend by g faces each side."""
    n = x.ndim
    core = x[st.sl(n, axis, slice(0, -1))]  # the n unique faces
    ext = jnp.concatenate([core[st.sl(n, axis, slice(-g, None))], core, core[st.sl(n, axis, slice(0, g + 1))]],
                          axis=axis)
    return ext


def advect(alpha, u, dt, grid: Grid, step, periodic: tuple, inflow=None, open_frac=None, face_frac=None):
    """``vof.advect_vof`` with periodic axes (same arguments and returns)."""
    if not any(periodic):
        return advect_vof(alpha, u, dt, grid, step, inflow=inflow, open_frac=open_frac, face_frac=face_frac)
    g = GHOST
    nd = grid.ndim
    shape, lo, hi = list(grid.shape), list(grid.lo), list(grid.hi)
    a, uu = alpha, list(u)
    of = open_frac
    ff = list(face_frac) if face_frac is not None else None
    inflow = list(inflow) if inflow is not None else None
    for d in range(nd):
        if not periodic[d]:
            continue
        shape[d] += 2 * g
        lo[d] -= g * grid.dx[d]
        hi[d] += g * grid.dx[d]
        a = _wrap_cells(a, d + 1, g)
        if of is not None:
            of = _wrap_cells(of, d, g)
        for k in range(nd):
            if k == d:
                uu[k] = _wrap_faces(uu[k], d, g)
                if ff is not None:
                    ff[k] = _wrap_faces(ff[k], d, g)
            else:
                uu[k] = _wrap_cells(uu[k], d, g)
                if ff is not None:
                    ff[k] = _wrap_cells(ff[k], d, g)
        if inflow is not None:
            inflow[d] = None
            for k in range(nd):
                if k != d and inflow[k] is not None:
                    # face slices of axis k lack axis k; axis d sits at d (or d - 1) after the component axis
                    ax = (d if d < k else d - 1) + 1
                    inflow[k] = tuple(None if x is None else _wrap_cells(jnp.asarray(x), ax, g) for x in inflow[k])
    ext = Grid(tuple(shape), tuple(lo), tuple(hi), grid.axisymmetric)
    a_new, flux = advect_vof(a, tuple(uu), dt, ext, step, inflow=tuple(inflow) if inflow is not None else None,
                             open_frac=of, face_frac=tuple(ff) if ff is not None else None, finish=False)
    flux = list(flux)
    for d in range(nd):
        if not periodic[d]:
            continue
        n = grid.shape[d]
        a_new = a_new[st.sl(a_new.ndim, d + 1, slice(g, g + n))]
        for k in range(nd):
            f = flux[k]
            if k == d:
                flux[k] = f[st.sl(f.ndim, d + 1, slice(g, g + n + 1))]
            else:
                flux[k] = f[st.sl(f.ndim, d + 1, slice(g, g + n))]
    # the redistributions on the real grid, across the seams: the outer ghost layers are wrong
    # by now, and what moved into them would be cut off
    return finish_periodic(a_new, tuple(flux), grid, tuple(bool(p) for p in periodic), open_frac, face_frac)
