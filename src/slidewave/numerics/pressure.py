"""Variable-density pressure projection: -div(dt/rho grad phi) = -div u*, GMG-preconditioned CG.

Integrated (finite-volume) form on the MAC grid:
    (A phi)_i = sum_faces T_f (phi_i - phi_nb) + e_i phi_i,
    T_f = a_f S_f dt / (rho_f d_f),
with S_f the face area, a_f the open aperture (cut cells), rho_f the face density, d_f the
distance between the two pressure points (h, or h/2 to an open boundary where p = 0), and e_i
a unit diagonal only in cells with no open face (fully solid), which keeps A regular there.

Multigrid follows NUMERICS-NOTES (robust at a 1e6 density jump): piecewise-constant
prolongation, restriction = its transpose (block sums), coarse face conductance = half the sum
of the fine faces it covers (the arithmetic mean of the fine coefficients), red-black
Gauss-Seidel 2+2 sweeps, dense Cholesky on the coarsest grid.
"""
from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from ..grid.mac import Grid
from . import stencil as st
from .boundary import Sides, all_neumann, periodic_axes, pressure_dirichlet
from .krylov import pcg
from .multigrid import MGOps, preconditioner


class PLevel(NamedTuple):
    T: tuple  # per axis, face conductances (face_shape(d))
    extra: jnp.ndarray  # cells
    diag: jnp.ndarray  # cells
    red: jnp.ndarray  # cells, 1.0 on red points


def _pad(p, d: int, periodic: tuple):
    """Ghost pressure: 0 (open sides; wall faces have T = 0 anyway) or periodic wrap."""
    return st.wrap_pad(p, d) if periodic and periodic[d] else st.pad0(p, d)


def _apply(c: PLevel, p, periodic: tuple = ()):
    out = c.extra * p
    for d, t in enumerate(c.T):
        out = out - st.diff(t * st.diff(_pad(p, d, periodic), d), d)
    return out


def _smooth(c: PLevel, p, b, reverse, periodic: tuple = ()):
    colours = (1.0 - c.red, c.red) if reverse else (c.red, 1.0 - c.red)
    for m in colours:
        p = p + m * (b - _apply(c, p, periodic)) / c.diag
    return p


def _scaled(c: PLevel, s) -> PLevel:
    """The level's operator divided by s (the colour mask unchanged)."""
    return PLevel(tuple(t / s for t in c.T), c.extra / s, c.diag / s, c.red)


def _restrict(c: PLevel, r):
    return st.block_sum(r)


def _prolong(c: PLevel, e):
    return st.repeat2(e)


def make_ops(periodic: tuple = ()) -> MGOps:
    return MGOps(apply=lambda c, x: _apply(c, x, periodic),
                 smooth=lambda c, x, b, rev: _smooth(c, x, b, rev, periodic),
                 restrict=_restrict, prolong=_prolong)


OPS = make_ops()


def _level(T: tuple, extra) -> PLevel:
    diag = extra
    for d, t in enumerate(T):
        n = t.ndim
        diag = diag + t[st.sl(n, d, slice(1, None))] + t[st.sl(n, d, slice(None, -1))]
    shape = extra.shape
    red = jnp.asarray(st.parity(shape) == 0, dtype=extra.dtype)
    return PLevel(T, extra, jnp.where(diag > 0, diag, 1.0), red)


def _coarsen_T(T: tuple) -> tuple:
    out = []
    for d, t in enumerate(T):
        n = t.ndim
        tc = t[st.sl(n, d, slice(None, None, 2))]  # fine faces coinciding with coarse faces
        for a in range(n):
            if a != d:
                tc = st.pair_sum(tc, a)
        out.append(0.5 * tc)
    return tuple(out)


def n_levels(shape: tuple[int, ...], coarsest_cells: int = 256) -> int:
    """Levels until the grid cannot be halved or has at most ``coarsest_cells`` cells."""
    k, s = 1, tuple(shape)
    while all(n % 2 == 0 and n >= 4 for n in s) and int(np.prod(s)) > coarsest_cells:
        s = tuple(n // 2 for n in s)
        k += 1
    return k


def face_conductance(grid: Grid, sides: Sides, rho_face: tuple, aperture: tuple, dt):
    """T_f = a S dt / (rho_f d) on every face (0 on walls, d = h/2 at open sides)."""
    T = []
    for d in range(grid.ndim):
        h = grid.dx[d]
        dist = np.full(grid.shape[d] + 1, h)
        lo_kind, hi_kind = sides[d]
        wall = np.ones(grid.shape[d] + 1)
        if lo_kind != "periodic":
            dist[0] = dist[-1] = 0.5 * h
        if not (pressure_dirichlet(lo_kind) or lo_kind == "periodic"):
            wall[0] = 0.0
        if not (pressure_dirichlet(hi_kind) or hi_kind == "periodic"):
            wall[-1] = 0.0
        shp = [1] * grid.ndim
        shp[d] = -1
        geom = jnp.asarray(grid.face_area(d) * (wall / dist).reshape(shp))
        T.append(aperture[d] * geom * dt / rho_face[d])
    return tuple(T)


class PressureSolver:
    """Builds the level hierarchy for given conductances and solves A phi = b."""

    def __init__(self, grid: Grid, sides: Sides, tol: float, max_iter: int, coarsest_cells: int = 256,
                 precond_dtype: str = "float32"):
        self.grid, self.sides = grid, sides
        self.precond_dtype = precond_dtype
        self.tol, self.max_iter = tol, max_iter
        self.nlev = n_levels(grid.shape, coarsest_cells)
        self.singular = all_neumann(sides)
        self.periodic = periodic_axes(sides)
        self.ops = make_ops(self.periodic)

    def levels(self, T: tuple, solid):
        """``solid``: cells with no open face (get a unit diagonal)."""
        extra = jnp.where(solid, 1.0, 0.0)
        lv = [_level(T, extra)]
        for _ in range(self.nlev - 1):
            T = _coarsen_T(T)
            extra = st.block_sum(extra)
            lv.append(_level(T, extra))
        return lv

    def solve(self, T: tuple, solid, b, x0=None, atol=0.0, tol=None):
        """phi with div(T grad phi) = b; ``tol``: relative residual (default the solver's)."""
        lv = self.levels(T, solid)
        fluid = jnp.where(solid, 0.0, 1.0)
        if self.singular:  # closed box: remove the constant null space from the data
            b = b - fluid * jnp.sum(b) / jnp.sum(fluid)
        apply = lambda x: self.ops.apply(lv[0], x)
        # a float32 cycle runs on conductances scaled to O(1) (cut cells and 3D faces make them
        # ~1e-10), so it neither under- nor overflows
        s = jnp.max(jnp.stack([jnp.max(t) for t in T]))
        precond = preconditioner(self.ops, self.ops.apply, lv, jnp.zeros_like(lv[-1].extra), self.precond_dtype,
                                 _scaled, jnp.where(s > 0, s, 1.0), singular=self.singular)
        x0 = jnp.zeros_like(b) if x0 is None else x0
        x, info = pcg(apply, b, x0, precond, self.tol if tol is None else tol, self.max_iter,
                      atol=jnp.maximum(atol, 1e-300))
        if self.singular:
            x = x - fluid * jnp.sum(x * fluid) / jnp.sum(fluid)
        return x, info


def flux_scale(grid: Grid, u: tuple, aperture: tuple):
    """2-norm over cells of sum_f |a S u|: the scale against which a divergence is small (m^3/s)."""
    out = 0.0
    for d in range(grid.ndim):
        f = jnp.abs(aperture[d] * jnp.asarray(grid.face_area(d)) * u[d])
        n = f.ndim
        out = out + f[st.sl(n, d, slice(1, None))] + f[st.sl(n, d, slice(None, -1))]
    return jnp.sqrt(jnp.sum(out * out))


def divergence(grid: Grid, u: tuple, aperture: tuple):
    """Integrated divergence sum_f a_f S_f u_f (m^3/s, per radian if axisymmetric)."""
    out = 0.0
    for d in range(grid.ndim):
        out = out + st.diff(aperture[d] * jnp.asarray(grid.face_area(d)) * u[d], d)
    return out


def face_gradient(grid: Grid, sides: Sides, phi):
    """grad phi on every face (per m): 0 on walls, phi = 0 beyond open sides, wrapped if periodic."""
    out = []
    for d in range(grid.ndim):
        h = grid.dx[d]
        inv = np.full(grid.shape[d] + 1, 1.0 / h)
        lo_kind, hi_kind = sides[d]
        periodic = lo_kind == "periodic"
        if not periodic:
            inv[0] = 2.0 / h if pressure_dirichlet(lo_kind) else 0.0
            inv[-1] = 2.0 / h if pressure_dirichlet(hi_kind) else 0.0
        shp = [1] * grid.ndim
        shp[d] = -1
        pp = st.wrap_pad(phi, d) if periodic else st.pad0(phi, d)
        out.append(st.diff(pp, d) * jnp.asarray(inv.reshape(shp)))
    return tuple(out)


def gradient_update(grid: Grid, sides: Sides, u: tuple, phi, rho_face: tuple, aperture: tuple, dt):
    """u - dt / rho_f grad phi on every face that the projection controls (interior + open)."""
    g = face_gradient(grid, sides, phi)
    return tuple(u[d] - jnp.where(aperture[d] > 0, dt * g[d] / rho_face[d], 0.0) for d in range(grid.ndim))
