"""Cell-centred velocity and velocity gradient from MAC face velocities.

The gradient is what the rheology closures take (``L[..., i, j] = du_i/dx_j``, 3x3, planar 2D
with a zero third row/column, axisymmetric with the hoop rate u_r / r at [2, 2]).
"""
from __future__ import annotations

import jax.numpy as jnp

from ..grid.mac import Grid
from . import stencil as st
from .boundary import Sides, tangential_sign, wall_pair


def cell_velocity(grid: Grid, u: tuple):
    """(ndim, *shape) average of the two faces of each cell (m/s)."""
    return jnp.stack([st.avg(u[d], d) for d in range(grid.ndim)])


def velocity_gradient(grid: Grid, sides: Sides, u: tuple, wall=None):
    """(*shape, 3, 3) velocity gradient at cell centres (1/s); ``wall``: the tangential
    velocities of moving walls and oblique inlets (``boundary.wall_pair``; None: at rest)."""
    nd = grid.ndim
    L = [[jnp.zeros(grid.shape) for _ in range(3)] for _ in range(3)]
    for d in range(nd):
        L[d][d] = st.diff(u[d], d) / grid.dx[d]
        for e in range(nd):
            if e == d:
                continue
            s = (tangential_sign(sides[e][0]), tangential_sign(sides[e][1]))
            g = st.diff(st.ghost_pad(u[d], e, *s, wall_pair(wall, d, e)), e) / grid.dx[e]  # on (d, e) edges
            L[d][e] = st.avg(st.avg(g, d), e)
    if grid.axisymmetric:
        r = jnp.asarray(grid.centers(0)).reshape(-1, 1)
        L[2][2] = st.avg(u[0], 0) / r
    return jnp.stack([jnp.stack(row, axis=-1) for row in L], axis=-2)


def slide_velocity_gradient(grid: Grid, sides: Sides, u: tuple, alpha, threshold: float = 0.5, wall=None):
    """(*shape, 3, 3) velocity gradient of one component (the slide) at cell centres (1/s).

    As ``velocity_gradient``, except that a cell's cross derivatives du_d/dx_e average only
    the edge gradients whose four neighbouring cells hold mostly the component (their mean
    fraction of ``alpha`` > ``threshold``); a cell with none of them keeps the plain average.
    Inside the component both are the same. In a surface cell the plain average also takes the
    edges on the far side of the interface, whose gradients are the air's or span the interface,
    not the slide's: this is the slide's strain rate seen from its own side, a one-sided
    difference at the interface (in C2 a = 2 the air-side edges had diluted the surface cells'
    shear, and their Lode angles turned positive). Normal rates (own faces) and the hoop rate
    are those of ``velocity_gradient``. Used by the granular analysis (``lode_angle_slide``),
    not by the rheology: the switch at ``threshold`` is not smooth, and a granular viscosity
    taken from it cost more steps and left sand cells floating (tried and taken out, 2026-12-18).
    """
    nd = grid.ndim
    L = velocity_gradient(grid, sides, u, wall)
    alpha = jnp.asarray(alpha)
    for d in range(nd):
        for e in range(nd):
            if e == d:
                continue
            s = (tangential_sign(sides[e][0]), tangential_sign(sides[e][1]))
            g = st.diff(st.ghost_pad(u[d], e, *s, wall_pair(wall, d, e)), e) / grid.dx[e]  # on (d, e) edges
            a_edge = st.avg(st.avg(_pad_cells(_pad_cells(alpha, d, sides), e, sides), d), e)
            w = (a_edge > threshold).astype(g.dtype)
            num = st.avg(st.avg(w * g, d), e)
            den = st.avg(st.avg(w, d), e)
            L = L.at[..., d, e].set(jnp.where(den > 0, num / jnp.where(den > 0, den, 1.0), L[..., d, e]))
    return L


def _pad_cells(x, axis: int, sides: Sides):
    """One ghost layer of a cell field: wrapped on periodic axes, the edge value elsewhere."""
    return st.wrap_pad(x, axis) if sides[axis][0] == "periodic" else st.edge_pad(x, axis)


def filtered_121(f, ndim: int):
    """f (*shape, ...) smoothed by the weights (1/4, 1/2, 1/4) along each of the first ``ndim``
    (grid) axes, the edge cells repeated beyond the domain. A linear field is unchanged
    inside; a one-cell checkerboard along an axis is removed.

    Used for the strain rate whose Lode angle sets a Mohr-Coulomb or Matsuoka-Nakai yield
    factor: on the MAC grid a cell's normal strain rates come from its own faces only, so a
    slip line one cell wide along the grid diagonal is representable, and these criteria, weaker
    in shear (theta = 0) than in compression, let such lines grow (``physics.lode_strain_rate``).
    The thesis' collocated finite volumes take gradients from neighbour-interpolated faces,
    which spans this (1/4, 1/2, 1/4) stencil.
    """
    for d in range(ndim):
        pad = [(0, 0)] * f.ndim
        pad[d] = (1, 1)
        fp = jnp.pad(f, pad, mode="edge")
        n = f.shape[d]
        lo, mid, hi = (jnp.take(fp, jnp.arange(a, a + n), axis=d) for a in (0, 1, 2))
        f = 0.25 * lo + 0.5 * mid + 0.25 * hi
    return f


def strain_rate_norm(L):
    """||D|| = sqrt(tr(D^2)/2) (thesis I.8), 1/s."""
    D = 0.5 * (L + jnp.swapaxes(L, -1, -2))
    return jnp.sqrt(0.5 * jnp.sum(D * D, axis=(-1, -2)))
