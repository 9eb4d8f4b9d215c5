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


def edge_gradient(grid: Grid, sides: Sides, u: tuple, d: int, e: int, wall=None, shear_inv: tuple = ()):
    """du_d/dx_e (d != e) on the (d, e) edges (1/s), ghost faces on the domain sides.
    ``shear_inv``: per edge pair the inverse centroid distances of cut cells
    (``grid.embedded.shear_inverse_lengths``); empty: 1/h."""
    s = (tangential_sign(sides[e][0]), tangential_sign(sides[e][1]))
    diff = st.diff(st.ghost_pad(u[d], e, *s, wall_pair(wall, d, e)), e)
    if not shear_inv:
        return diff / grid.dx[e]
    pairs = [(a, b) for a in range(grid.ndim) for b in range(a + 1, grid.ndim)]
    return diff * shear_inv[pairs.index((min(d, e), max(d, e)))][0 if d < e else 1]


def velocity_gradient(grid: Grid, sides: Sides, u: tuple, wall=None, shear_inv: tuple = ()):
    """(*shape, 3, 3) velocity gradient at cell centres (1/s); ``wall``: the tangential
    velocities of moving walls and oblique inlets (``boundary.wall_pair``; None: at rest);
    ``shear_inv``: the cross differences' centroid distances next to cut cells (``edge_gradient``)."""
    nd = grid.ndim
    L = [[jnp.zeros(grid.shape) for _ in range(3)] for _ in range(3)]
    for d in range(nd):
        L[d][d] = st.diff(u[d], d) / grid.dx[d]
        for e in range(nd):
            if e == d:
                continue
            L[d][e] = st.avg(st.avg(edge_gradient(grid, sides, u, d, e, wall, shear_inv), d), e)
    if grid.axisymmetric:
        r = jnp.asarray(grid.centers(0)).reshape(-1, 1)
        L[2][2] = st.avg(u[0], 0) / r
    return jnp.stack([jnp.stack(row, axis=-1) for row in L], axis=-2)


def embedded_wall_gradient(grid: Grid, sides: Sides, u: tuple, L, face_frac: tuple, wall: tuple, wall_cells: tuple,
                           shear_inv: tuple = (), side_wall=None):
    """L (*shape, 3, 3) of ``velocity_gradient`` (with ``shear_inv``) with the cut cells'
    embedded no-slip walls in it (1/s).

    A cell next to a domain wall averages the edge gradient at the wall, from the no-slip
    ghost (2 u / h), with the one inside. In a cut cell the wall's shear is the implicit wall
    drag (``grid.embedded.wall_shear_cells``); the plain differences see u = 0 on the closed
    faces in the solid, at the grid spacing and not at the wall's distance, and take the
    differences of open faces as if their velocities sat at the faces' centres. A granular
    viscosity eta = mu p / (2 ||D||) taken from them is too stiff at the wall: a mu(I) layer
    on an embedded floor ran 8 % (a floor on a grid line) and 14 % (0.37 h above one) slower
    than on a domain wall.

    Here, in each cut cell (``wall_cells`` of ``grid.embedded.wall_strain_cells``: normal n
    into the fluid, 1 / wall area A, ...):
    - du_d/dx_e (d != e) averages the cell's edges between two open u_d faces, their
      differences over the open faces' centroid distances (``shear_inv``, as the viscous
      operator has them), and takes for each of the other edges the wall's G_d n_e, with
      G_d = (c_lo u_lo + c_hi u_hi) / A the wall-normal derivative of u_d that the wall drag
      imposes (c from ``wall``);
    - du_d/dx_d across a closed face (``keep`` = 0, a face in the solid) is G_d n_d; between
      two open faces whose open parts' centroids lie apart along e, the difference less
      du_d/dx_e times that offset over h_d (``skew``): the faces' velocities are those of
      their open parts.
    Every other cell keeps ``L``: its cross derivatives over the same centroid distances (1/h
    away from cut cells), its normal rates and the hoop rate. For a wall on a grid
    line this is the domain wall's ghost-cell gradient exactly. ``side_wall``: as ``wall`` of
    ``velocity_gradient`` (the domain sides' tangential velocities)."""
    nd = grid.ndim
    c_lo, c_hi, keep = wall
    normal, inv_area = wall_cells[0], wall_cells[1]
    cut = inv_area > 0.0
    G = []
    for d in range(nd):
        n = grid.shape[d]
        lo = u[d][st.sl(nd, d, slice(0, n))]
        hi = u[d][st.sl(nd, d, slice(1, n + 1))]
        G.append((c_lo[d] * lo + c_hi[d] * hi) * inv_area)
    for d in range(nd):
        for e in range(nd):
            if e == d:
                continue
            g = edge_gradient(grid, sides, u, d, e, side_wall, shear_inv)
            # 1 where both u_d faces the edge's difference spans are open (a face with a solid
            # cell beside it is closed); the domain sides' ghosts count as open
            o = _pair_min(_pad_cells((face_frac[d] > 0.0).astype(L.dtype), e, sides), e)
            num = st.avg(st.avg(o * g, d), e)
            solid = 1.0 - st.avg(st.avg(o, d), e)  # the cell's share of edges in the solid
            L = L.at[..., d, e].set(jnp.where(cut, num + solid * G[d] * normal[e], L[..., d, e]))
    skew = wall_cells[3]
    for d in range(nd):
        # the two d-faces' open parts lie at different heights along e: take that out
        skewed = L[..., d, d] - sum(L[..., d, e] * skew[d][e] for e in range(nd) if e != d)
        L = L.at[..., d, d].set(jnp.where(cut, jnp.where(keep[d] == 0.0, G[d] * normal[d], skewed), L[..., d, d]))
    return L


def _pair_min(x, axis: int):
    n = x.shape[axis]
    return jnp.minimum(x[st.sl(x.ndim, axis, slice(0, n - 1))], x[st.sl(x.ndim, axis, slice(1, n))])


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
            g = edge_gradient(grid, sides, u, d, e, wall)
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
