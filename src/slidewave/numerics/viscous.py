"""Implicit viscous stress: (rho V / dt) u - div(2 eta D(u)) V = rhs, all components coupled.

The operator is written as A = M + B^T K B (B: velocity -> strain-rate components, K: the
viscous weights), so it is symmetric positive definite by construction (NUMERICS-NOTES):
the discrete dissipation Phi = sum eta D:D V over cells (normal and hoop strains) and over
edges (shear strains), and A u = M u + grad Phi / 2 ... = M u + B^T K B u.

- normal strains D_dd = du_d/dx_d at cells, K = 2 eta_c V_c;
- hoop strain D_tt = u_r / r at cells (axisymmetric), K = 2 eta_c V_c;
- shear strains D_de = (du_d/dx_e + du_e/dx_d)/2 on the edges, K = 4 eta_e V_e with eta_e the
  harmonic mean of the cells touching the edge (in granular runs "layered", see _edge_eta) and
  V_e the dual (edge) volume, halved on walls;
- walls through ghost values (no-slip: ghost = -u, free-slip / open / axis: ghost = +u); a moving
  wall or an oblique inlet (tangential velocity U_w) has ghost = 2 U_w - u, whose affine part
  goes to the right-hand side (``solve``'s ``wall``), so the operator stays the same SPD matrix;
- fixed faces (walls, inlets, solid faces) are removed by a mask; an open side's normal face is
  an unknown in the half cell inside the side, with no normal viscous stress beyond it. Its
  shear edges on the side take du_t/dn = 0 (ghost +u), so the normal face feels the shear of
  the flow beside it, while the tangential faces next to the side get no shear traction from
  it (this form's natural condition); the model adds that traction, lagged, on the right-hand
  side (``Model.open_side_traction``), so a developed outflow leaves exactly.

Multigrid (NUMERICS-NOTES, robust at a 1e8 viscosity contrast): coarse eta and rho by
arithmetic 2x2 averaging, prolongation linear across a face and constant along it, restriction
its transpose, four-colour (per component red/black) Gauss-Seidel 2+2, dense coarsest solve.
"""
from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..grid.mac import Grid
from . import stencil as st
from .boundary import Sides, periodic_axes, tangential_sign, wall_pair
from .krylov import pcg
from .multigrid import MGOps, preconditioner


class VLevel(NamedTuple):
    M: tuple  # per axis: rho V / dt on faces (0 where fixed)
    Kc: jnp.ndarray  # 2 eta V at cells
    Kh: jnp.ndarray  # 2 eta V / r^2 at cells (hoop), zeros if planar
    Ke: tuple  # per pair (d, e), d < e: 4 eta_e V_e on edges
    mask: tuple  # per axis: 1 unknown, 0 fixed
    diag: tuple  # per axis
    red: tuple  # per axis: checkerboard colour of the faces
    inv_h: tuple  # 1/h per axis
    cmask: tuple  # mask of the next coarser level (ones on the coarsest)
    shear_inv: tuple = ()  # per pair (d, e): (1/L of du_d/dx_e, 1/L of du_e/dx_d); () = 1/h
    keep: tuple = ()  # per axis: weight of the cells' normal strain (0: cut cells' closed faces); () = 1


def _pairs(ndim):
    return [(d, e) for d in range(ndim) for e in range(d + 1, ndim)]


class ViscousOperator:
    """Static description (grid, boundary kinds) plus the level-wise operator functions."""

    def __init__(self, grid: Grid, sides: Sides):
        self.grid, self.sides = grid, sides
        self.ndim = grid.ndim
        self.axisym = grid.axisymmetric
        self.signs = tuple((tangential_sign(a), tangential_sign(b)) for a, b in sides)
        self.periodic = periodic_axes(sides)

    def sync(self, u):
        return tuple(st.sync_faces(x, d) if self.periodic[d] else x for d, x in enumerate(u))

    def fold(self, y):
        return tuple(st.fold_faces(x, d) if self.periodic[d] else x for d, x in enumerate(y))

    # --- strain map B and its transpose --------------------------------------------
    @staticmethod
    def _shear_scales(c: VLevel, k: int, d: int, e: int):
        """(1/L of du_d/dx_e, 1/L of du_e/dx_d) for edge pair k = (d, e): 1/h unless cut cells
        set centroid distances (``VLevel.shear_inv``)."""
        return c.shear_inv[k] if c.shear_inv else (c.inv_h[e], c.inv_h[d])

    def strain(self, c: VLevel, u, wall=None):
        """Strain rates (normal, hoop, shear) of u; ``wall`` (see ``wall_pair``): the tangential
        velocities on the domain sides, the affine part of the wall ghosts (None: at rest)."""
        nd = self.ndim
        normal = tuple(st.diff(u[d], d) * c.inv_h[d] for d in range(nd))
        hoop = st.avg(u[0], 0) if self.axisym else None
        shear = []
        for k, (d, e) in enumerate(_pairs(nd)):
            a_de, a_ed = self._shear_scales(c, k, d, e)
            gde = st.diff(st.ghost_pad(u[d], e, *self.signs[e], wall_pair(wall, d, e)), e) * a_de
            ged = st.diff(st.ghost_pad(u[e], d, *self.signs[d], wall_pair(wall, e, d)), d) * a_ed
            shear.append(0.5 * (gde + ged))
        return normal, hoop, tuple(shear)

    def strain_t(self, c: VLevel, normal, hoop, shear):
        nd = self.ndim
        out = [st.diff_t(normal[d], d) * c.inv_h[d] for d in range(nd)]
        if self.axisym:
            out[0] = out[0] + st.avg_t(hoop, 0)
        for k, (d, e) in enumerate(_pairs(nd)):
            s = 0.5 * shear[k]
            a_de, a_ed = self._shear_scales(c, k, d, e)
            out[d] = out[d] + st.ghost_pad_t(st.diff_t(s * a_de, e), e, *self.signs[e])
            out[e] = out[e] + st.ghost_pad_t(st.diff_t(s * a_ed, d), d, *self.signs[d])
        return out

    def apply_raw(self, c: VLevel, u, wall=None):
        normal, hoop, shear = self.strain(c, u, wall)
        if c.keep:  # cut cells: no normal strain across a closed face (the wall drag has it)
            normal = tuple(c.Kc * k * n for k, n in zip(c.keep, normal))
        else:
            normal = tuple(c.Kc * n for n in normal)
        hoop = c.Kh * hoop if self.axisym else None
        shear = tuple(k * s for k, s in zip(c.Ke, shear))
        v = self.strain_t(c, normal, hoop, shear)
        return tuple(c.M[d] * u[d] + v[d] for d in range(self.ndim))

    def apply(self, c: VLevel, u):
        # periodic axes: the last face copies the first (P), the result folds back (P^T): symmetric
        x = self.sync(tuple(m * ui for m, ui in zip(c.mask, u)))
        y = self.fold(self.apply_raw(c, x))
        return tuple(m * yi + (1.0 - m) * ui for m, yi, ui in zip(c.mask, y, u))

    # --- multigrid pieces ------------------------------------------------------------
    def smooth(self, c: VLevel, u, b, reverse):
        order = [(d, col) for d in range(self.ndim) for col in (0, 1)]
        if reverse:
            order = order[::-1]
        u = list(u)
        for d, col in order:
            m = c.red[d] if col == 0 else 1.0 - c.red[d]
            r = b[d] - self.apply(c, tuple(u))[d]
            u[d] = u[d] + m * r / c.diag[d]
        return tuple(u)

    def prolong(self, c: VLevel, e):
        out = []
        e = self.sync(e)
        for d in range(self.ndim):
            x = e[d]
            n = x.ndim
            mid = st.avg(x, d)
            nf = 2 * (x.shape[d] - 1) + 1
            shp = list(x.shape)
            shp[d] = nf
            y = jnp.zeros(shp, x.dtype)
            y = y.at[st.sl(n, d, slice(0, None, 2))].set(x)
            y = y.at[st.sl(n, d, slice(1, None, 2))].set(mid)
            for a in range(n):
                if a != d:
                    y = jnp.repeat(y, 2, axis=a)
            out.append(y * c.mask[d])
        return tuple(out)

    def restrict(self, c: VLevel, r):
        out = []
        for d in range(self.ndim):
            x = r[d] * c.mask[d]
            n = x.ndim
            for a in range(n):
                if a != d:
                    x = st.pair_sum(x, a)
            even = x[st.sl(n, d, slice(0, None, 2))]
            odd = x[st.sl(n, d, slice(1, None, 2))]
            # transpose of fine[2I+1] = (coarse[I] + coarse[I+1]) / 2
            even = even + 0.5 * (st.pad0(odd, d, 0, 1) + st.pad0(odd, d, 1, 0))
            if self.periodic[d]:
                even = st.fold_faces(even, d)
            out.append(even * c.cmask[d])
        return tuple(out)


# --- geometry of the control volumes ---------------------------------------------------
def _dual_len(n: int, h: float, on_nodes: bool) -> np.ndarray:
    """Length of the control volume around each point along one axis."""
    if not on_nodes:
        return np.full(n, h)
    w = np.full(n + 1, h)
    w[0] = w[-1] = 0.5 * h
    return w


def _volume(grid: Grid, staggered: tuple[int, ...]) -> np.ndarray:
    """Dual volume of points staggered (on nodes) along the axes in ``staggered``."""
    nd = grid.ndim
    v = np.ones([1] * nd)
    for a in range(nd):
        w = _dual_len(grid.shape[a], grid.dx[a], a in staggered)
        if grid.axisymmetric and a == 0:
            r = grid.nodes(0) if 0 in staggered else grid.centers(0)
            w = w * r
        v = v * w.reshape([-1 if k == a else 1 for k in range(nd)])
    return v


def _scaled(c: VLevel, s) -> VLevel:
    """The level's operator divided by s (masks, colours and spacings unchanged)."""
    return c._replace(M=tuple(x / s for x in c.M), Kc=c.Kc / s, Kh=c.Kh / s, Ke=tuple(x / s for x in c.Ke),
                      diag=tuple(x / s for x in c.diag))


def _series(a, b):
    """Two equal layers in series: the harmonic mean of two viscosities (0 if both are)."""
    return 2.0 * a * b / jnp.where(a + b > 0, a + b, 1.0)


def _edge_eta(eta, d: int, e: int, periodic: tuple = (), side_mean: bool = False, mean: str = "harmonic"):
    """Viscosity on each (d, e) edge from the four cells touching it (0 wherever one of them is 0,
    i.e. solid, except for the harmonic mean, which is 0 there anyway).

    ``mean``:
    - "harmonic": right for a Newtonian viscosity jump along the edge (layered flow: the stresses
      are in series). For a granular material it lets one weak cell switch off the shear of its
      neighbours: a partly filled surface cell, whose centre sees almost no pressure and so almost
      no yield stress, then slides off a slope far below the friction angle.
    - "arithmetic": the mean of the four, the face interpolation of the thesis' finite-volume code.
      It holds such slopes, but an edge with one stiff corner among three air cells becomes stiff
      while two of its four faces (one per component) lie between air cells only. Those two can
      move together at zero shear on the edge (du_d/dx_e = -du_e/dx_d): a mode whose energy is
      air's against a diagonal that is the slide's, one per corner of a staircase surface. The
      component-wise smoother cannot reach them, so CG needs more iterations: C4 288x112 once
      settled 183 against 14 with "layered", 62.4 against 11.3 per step over the run.
    - "layered": the 2x2 block as two layers in series, each the arithmetic mean of its two cells,
      taking the stiffer of the two orientations (layers along d or along e). Equal to the
      arithmetic mean on a plane interface between two uniform layers (a layer's top, a flat
      surface), so a layer's partly filled surface cells still hold their slope; weak (about
      twice the weak viscosity) where only one corner is stiff, which removes the mode above.

    Edges on a domain side (edge-replicated) see the two cells beside them along that side.
    With ``side_mean`` those take the arithmetic mean of the two instead: both cells touch the
    side, in parallel, each with its own shear. (The harmonic mean lets one air-filled cell
    switch off the wall shear of its granular neighbour: a thin slide's tip then slides almost
    without friction.)
    """
    def rep(x, a):
        return st.wrap_pad(x, a) if periodic and periodic[a] else st.edge_pad(x, a)

    x = rep(rep(eta, d), e)
    n = x.ndim
    corners = []
    for sd in (slice(None, -1), slice(1, None)):
        for se in (slice(None, -1), slice(1, None)):
            idx = [slice(None)] * n
            idx[d], idx[e] = sd, se
            corners.append(x[tuple(idx)])
    if mean == "harmonic":
        out = 4.0 / sum(1.0 / c for c in corners)
    else:
        low = functools.reduce(jnp.minimum, corners)
        if mean == "arithmetic":
            out = 0.25 * sum(corners)
        elif mean == "layered":
            c00, c01, c10, c11 = corners  # (d, e) offsets (0, 0), (0, 1), (1, 0), (1, 1)
            out = jnp.maximum(_series(0.5 * (c00 + c10), 0.5 * (c01 + c11)),  # layers along e
                              _series(0.5 * (c00 + c01), 0.5 * (c10 + c11)))  # layers along d
        else:
            raise ValueError(f"edge mean {mean!r}: harmonic, arithmetic or layered")
        out = jnp.where(low > 0, out, 0.0)
    if not side_mean:
        return out
    for wall, along in ((e, d), (d, e)):
        if periodic and periodic[wall]:
            continue
        beside = st.avg(rep(eta, along), along)  # arithmetic mean along the side
        for k in (0, -1):
            out = out.at[st.sl(n, wall, k)].set(beside[st.sl(n, wall, k)])
    return out


class ViscousSolver:
    """Level hierarchy and GMG-preconditioned CG for the implicit viscous step."""

    def __init__(self, grid: Grid, sides: Sides, tol: float, max_iter: int, coarsest_cells: int = 128,
                 precond_dtype: str = "float32", side_mean: bool = False, edge_mean: str = "harmonic"):
        from .pressure import n_levels

        self.grid, self.sides, self.tol, self.max_iter = grid, sides, tol, max_iter
        self.precond_dtype = precond_dtype
        self.side_mean = side_mean  # arithmetic wall-edge viscosity (see _edge_eta)
        self.edge_mean = edge_mean  # "harmonic", "arithmetic" or "layered" (see _edge_eta)
        self.op = ViscousOperator(grid, sides)
        self.nlev = n_levels(grid.shape, coarsest_cells)
        self.grids = [grid]
        for _ in range(self.nlev - 1):
            self.grids.append(self.grids[-1].coarsen())
        self.ops = MGOps(apply=self.op.apply, smooth=self.op.smooth,
                         restrict=self.op.restrict, prolong=self.op.prolong)

    def face_volume(self, d: int, level: int = 0) -> np.ndarray:
        return _volume(self.grids[level], (d,))

    def _make(self, g: Grid, M, Kc, eta, mask, cmask, probe: bool = True, shear_inv: tuple = (),
              keep: tuple = ()) -> VLevel:
        nd = g.ndim
        if g.axisymmetric:
            Kh = Kc / jnp.asarray(g.centers(0).reshape(-1, 1) ** 2)
        else:
            Kh = jnp.zeros(())
        Ke = tuple(4.0 * _edge_eta(eta, d, e, self.op.periodic, self.side_mean, self.edge_mean) * jnp.asarray(_volume(g, (d, e))) for d, e in _pairs(nd))
        if shear_inv:  # the dual (edge) area spans centroid to centroid: L_de L_ed instead of h_e h_d
            Ke = tuple(k / (a_de * g.dx[e] * a_ed * g.dx[d]) for k, (a_de, a_ed), (d, e) in zip(Ke, shear_inv, _pairs(nd)))
        red = tuple(jnp.asarray(st.parity(g.face_shape(d)) == 0, dtype=jnp.float64) for d in range(nd))
        inv_h = tuple(1.0 / h for h in g.dx)
        ones = tuple(jnp.ones(g.face_shape(d)) for d in range(nd))
        c = VLevel(tuple(M), Kc, Kh, Ke, tuple(mask), ones, red, inv_h, cmask, tuple(shear_inv), tuple(keep))
        return c._replace(diag=self._diag(c)) if probe else c

    def _diag(self, c: VLevel):
        """Exact diagonal by probing with 2^ndim interleaved unit patterns per component.

        Faces of one component with the same index parities never couple, so one probe per
        (component, parity class) recovers the diagonal; all probes go through a single
        vmapped operator application (keeps the traced program, and compile time, small).
        """
        nd = self.grid.ndim
        shapes = [c.mask[k].shape for k in range(nd)]
        probes = [[] for _ in range(nd)]
        pats = []
        for d in range(nd):
            for code in range(2 ** nd):
                bits = [(code >> a) & 1 for a in range(nd)]
                pat = np.ones(shapes[d])
                for a in range(nd):
                    idx = np.arange(shapes[d][a]).reshape([-1 if k == a else 1 for k in range(nd)])
                    pat = pat * ((idx % 2) == bits[a])
                pats.append((d, pat))
                for k in range(nd):
                    probes[k].append(pat if k == d else np.zeros(shapes[k]))
        batch = tuple(jnp.asarray(np.stack(p)) for p in probes)
        out = jax.vmap(lambda *u: self.op.apply(c, u))(*batch)
        diag = [jnp.zeros(shapes[d]) for d in range(nd)]
        for b, (d, pat) in enumerate(pats):
            diag[d] = diag[d] + pat * out[d][b]
        return tuple(jnp.where(x > 0, x, 1.0) for x in diag)

    def _fine_terms(self, rho_face: tuple, eta, dt, drag=None, vol_frac=None):
        """Mass term rho V / dt per face (V times ``vol_frac``, the open fraction of cut faces,
        if given; plus the implicit wall drag, a diagonal term that keeps the system SPD) and
        the cell weights 2 eta V of the finest level."""
        g, nd = self.grid, self.grid.ndim
        M = tuple(rho_face[d] * jnp.asarray(_volume(g, (d,))) / dt for d in range(nd))
        if vol_frac is not None:
            M = tuple(m * f for m, f in zip(M, vol_frac))
        if drag is not None:
            M = tuple(m + k for m, k in zip(M, drag))
        return M, 2.0 * eta * jnp.asarray(_volume(g, ()))

    def levels(self, rho_face: tuple, eta, dt, mask: tuple, drag=None, vol_frac=None, shear_inv: tuple = (),
               keep: tuple = ()):
        """rho_face per axis (kg/m^3), eta at cells (Pa s), mask per axis (1 unknown);
        drag: optional per-axis implicit drag coefficients on faces (kg/s), added to the mass term;
        shear_inv, keep: the finest level's shear lengths and normal-strain weights next to cut
        cells (``VLevel``; the coarse levels, a preconditioner, keep every normal strain)."""
        nd = self.grid.ndim
        out = []
        M, Kc = self._fine_terms(rho_face, eta, dt, drag, vol_frac)
        masks = [tuple(mask)]
        for lev in range(1, self.nlev):
            fm = masks[-1]
            cm = []
            for d in range(nd):
                x = fm[d][st.sl(nd, d, slice(0, None, 2))]
                for a in range(nd):
                    if a != d:
                        x = st.pair_sum(x, a)
                cm.append(jnp.where(x > 0, 1.0, 0.0))
            masks.append(tuple(cm))
        for lev in range(self.nlev):
            g = self.grids[lev]
            cmask = masks[lev + 1] if lev + 1 < self.nlev else tuple(jnp.ones(g.face_shape(d)) for d in range(nd))
            c = self._make(g, M, Kc, eta, masks[lev], cmask, shear_inv=shear_inv if lev == 0 else (),
                           keep=keep if lev == 0 else ())
            out.append(c)
            if lev + 1 < self.nlev:
                # lumped Galerkin mass and volume-weighted arithmetic viscosity on the coarse grid
                Mc = self.op.restrict(c._replace(mask=tuple(jnp.ones_like(m) for m in M),
                                                 cmask=tuple(jnp.ones(self.grids[lev + 1].face_shape(d)) for d in range(nd))), M)
                Kc = st.block_sum(Kc)
                eta = Kc / (2.0 * jnp.asarray(_volume(self.grids[lev + 1], ())))
                M = Mc
        return out

    def stiffness(self, rho_face: tuple, eta, dt):
        """max over faces of dt (eta_f / rho_f) sum_e 2 / h_e^2: viscous over mass diagonal."""
        from .momentum import face_density

        eta_f = face_density(eta)
        lap = sum(2.0 / h ** 2 for h in self.grid.dx)
        return dt * lap * jnp.max(jnp.asarray([jnp.max(e / r) for e, r in zip(eta_f, rho_face)]))

    def solve(self, rho_face: tuple, eta, dt, mask: tuple, rhs: tuple, u_fixed: tuple, x0: tuple, atol=0.0,
              drag=None, vol_frac=None, shear_inv: tuple = (), tol=None, wall=None, keep: tuple = ()):
        """Solve A u = rhs on the unknown faces, u = u_fixed on the fixed ones.

        rhs is the integrated right-hand side (N: rho V u*/dt + body forces V); ``tol`` (relative
        residual) overrides the solver's own for this solve; ``wall``: tangential velocities on
        the domain sides (``wall_pair``), whose shear goes to the right-hand side like the fixed
        faces' values; ``keep``: the cells' normal-strain weights next to cut cells
        (``VLevel.keep``). Returns (u, SolveInfo).
        """
        tol = self.tol if tol is None else tol
        op = self.op
        g, nd = self.grid, self.grid.ndim
        M0, Kc0 = self._fine_terms(rho_face, eta, dt, drag, vol_frac)
        ones = tuple(jnp.ones(g.face_shape(d)) for d in range(nd))
        fine = self._make(g, M0, Kc0, eta, mask, ones, probe=False, shear_inv=shear_inv, keep=keep)
        fixed = tuple((1.0 - m) * uf for m, uf in zip(mask, u_fixed))
        # a periodic axis' last face is not a boundary value: the first face's unknown sets it
        fixed = tuple(x.at[st.sl(x.ndim, d, -1)].set(0.0) if op.periodic[d] else x for d, x in enumerate(fixed))
        a_fix = op.fold(op.apply_raw(fine, fixed, wall))
        b = tuple(m * (r - af) for m, r, af in zip(mask, op.fold(rhs), a_fix))
        x0 = tuple(m * x for m, x in zip(mask, x0))
        atol = jnp.maximum(atol, 1e-300)
        apply = lambda v: op.apply(fine, v)

        def multigrid(_):
            lv = self.levels(rho_face, eta, dt, mask, drag, vol_frac, shear_inv, keep)
            zeros = tuple(jnp.zeros_like(m) for m in lv[-1].mask)
            # a float32 cycle runs on coefficients scaled by the largest diagonal
            s = jnp.max(jnp.stack([jnp.max(x) for x in lv[0].diag]))
            precond = preconditioner(self.ops, op.apply, lv, zeros, self.precond_dtype, _scaled, s)
            return pcg(apply, b, x0, precond, tol, self.max_iter, atol=atol)

        def mass_jacobi(_):
            inv = tuple(jnp.where(m > 0, 1.0 / jnp.where(m > 0, mm, 1.0), 1.0) for m, mm in zip(mask, op.fold(M0)))
            return pcg(apply, b, x0, lambda r: tuple(i * x for i, x in zip(inv, r)), tol, self.max_iter, atol=atol)

        # where the viscous part is a small correction to the mass matrix (water and air at
        # convective time steps) CG with the mass diagonal converges in a few iterations and
        # skips the multigrid set-up; stiff (slide) steps take the multigrid path
        stiff = self.stiffness(rho_face, eta, dt)
        x, info = jax.lax.cond(stiff < 0.5, mass_jacobi, multigrid, None)
        u = op.sync(tuple(m * xi + f for m, xi, f in zip(mask, x, fixed)))
        return u, info
