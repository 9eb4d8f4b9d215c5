"""M1, the two-component model: one shared velocity, sharp VOF components (thesis II.2.2, III.2.1).

rho = sum_i alpha_i rho_i (I.36), eta = sum_i alpha_i eta_i (I.37). One time step (``step``)
reads top to bottom:

    dt           convective CFL (and optionally the thesis' viscous CFL, III.47)
    advect_vof   geometric PLIC transport of every component (mass conserving, bounded)
    momentum     conservative, with the same mass fluxes (stable at density ratio 1000+)
    viscous      backward Euler, full div(2 eta D), components coupled, GMG-PCG
    project      variable-density incremental pressure projection, GMG-PCG

Everything here is a pure function of arrays; ``Model`` holds the static set-up.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from ..grid.mac import Grid
from ..numerics import stencil as st
from ..numerics.boundary import Sides, all_neumann, periodic_axes, pressure_dirichlet, tangential_sign
from ..numerics.kinematics import embedded_wall_gradient, filtered_121, velocity_gradient
from ..rheology.kinematics import strain_rate
from ..numerics.momentum import advect_momentum, face_density
from ..numerics.pressure import (PressureSolver, divergence, face_conductance, face_gradient, flux_scale,
                                 gradient_update)
from ..numerics.viscous import ViscousSolver, _series, _volume
from ..numerics import vof_periodic


# absolute CG floor relative to the natural scale of each right-hand side (~1000 x machine eps):
# only stops the solvers from chasing round-off when the data are already in balance
ROUNDOFF_FLOOR = 1e-13


class State(NamedTuple):
    t: jnp.ndarray  # s
    step: jnp.ndarray  # int
    dt: jnp.ndarray  # s, last step's dt
    u: tuple  # face velocities per axis (m/s)
    p: jnp.ndarray  # pressure at cells (Pa)
    alpha: jnp.ndarray  # (m, *shape): fractions of the non-background components


class Geometry(NamedTuple):
    """Embedded-solid fractions (cut cells); all ones without solids. ``wall``: per cut cell
    the no-slip shear of its embedded wall, (c_lo, c_hi, keep) per axis (see
    ``grid.embedded.wall_shear_cells``); empty without solids. ``shear_inv``: per edge
    pair the inverse centroid distances of the shear strains next to cut cells (1/m, see
    ``grid.embedded.shear_inverse_lengths``); empty: 1/h. ``wall_cells``: per cut cell its
    wall normal, 1 / wall area, centre distance from the wall and face skews, for its strain
    rate and wall pressure (``grid.embedded.wall_strain_cells``)."""
    open_frac: jnp.ndarray
    face_frac: tuple
    wall: tuple = ()
    shear_inv: tuple = ()
    wall_cells: tuple = ()

    @property
    def has_solids(self) -> bool:
        """Static (the pytree's structure): embedded solids give the wall coefficients."""
        return len(self.wall) > 0

    @property
    def has_wall_cells(self) -> bool:
        """Static: embedded solids with the cut cells' wall data (``wall_cells``) for the
        granular strain rate and wall pressure."""
        return self.has_solids and len(self.wall_cells) > 0


class StepInfo(NamedTuple):
    dt: jnp.ndarray
    cfl: jnp.ndarray
    visc_cfl: jnp.ndarray
    p_iter: jnp.ndarray
    p_res: jnp.ndarray
    p_ok: jnp.ndarray
    v_iter: jnp.ndarray
    v_res: jnp.ndarray
    v_ok: jnp.ndarray
    umax: jnp.ndarray
    cfl_after: jnp.ndarray  # dt * sum_d max|u_new_d| / h_d: the step's CFL with its result
    finite: jnp.ndarray
    # CG iterations of the solves that only predict: the viscosity_passes predictors, or without
    # them the first solve of the friction Picard pass (p_iter / v_iter count the final solves)
    p_iter_pred: jnp.ndarray
    v_iter_pred: jnp.ndarray


@dataclass(frozen=True)
class Inlet:
    """Velocity inlet on one side: normal speed into the domain during [t_start, t_end)."""
    axis: int
    side: int  # 0 lo, 1 hi
    component: int  # index into the advected components (0-based, background excluded); -1 = background
    speed: float
    t_start: float
    t_end: float
    range: tuple[float, float] | None = None  # along the side's first tangential axis
    tangent: int = 0
    # velocity along the side's tangential axes (increasing axis order) while open, m/s: () = none,
    # the inflow is normal to the side
    tangential: tuple[float, ...] = ()


@dataclass(frozen=True)
class Physics:
    rho: tuple[float, ...]  # per component, background first (kg/m^3)
    mu: tuple[float, ...]  # per component dynamic viscosity (Pa s) for Newtonian materials
    gravity: tuple[float, ...]
    viscosity_models: tuple = ()  # per component: None (Newtonian) or a rheology model
    effective_pressure: str = "total"
    p_hydrostatic: object = None  # cell field p_hs (Pa) of II.35 for "total_minus_hydrostatic"
    basal_pressure: str = "wall"  # "wall": rheology pressure at the wall in wall-adjacent cells
    edge_viscosity: str = "auto"  # shear-edge mean: "harmonic", "arithmetic", "layered", "auto" (layered if granular)
    lode_strain_rate: str = "filtered"  # "filtered" or "cell": the D whose Lode angle MC / MN take (filtered_121)
    wall_normal_stress: str = "traction"  # Coulomb friction walls: "traction" (p - 2 eta D_nn) or "pressure" (p)
    gravity_density: str = "momentum"  # "momentum" or "layered" (Model.gravity_density; resolved, not "auto")
    # per axis (lo, hi): open sides whose inflow sees the atmosphere's total pressure (see
    # Model.pressure_gradient); () = all of them
    open_total_pressure: tuple = ()
    # per axis (lo, hi): open sides whose atmosphere is the background at rest, hydrostatic (see
    # atmosphere_pressure), the others p = 0 along the side; () = all of them
    open_hydrostatic: tuple = ()
    # index of the cell where p = 0 in a domain without an open side (physics.pressure_reference);
    # None: the pressure solver's own level (zero mean over the open cells)
    pressure_ref: tuple | None = None


@dataclass(frozen=True)
class Numerics:
    cfl: float = 0.5
    dt_max: float = 1e-2
    dt_init: float = 1e-4
    dt_growth: float = 1.2
    viscous_cfl: float | None = None
    tol: float = 1e-9
    viscous_tol: float = 1e-9
    max_iter: int = 300
    limiter: str = "van_leer"
    preconditioner: str = "float32"  # precision of the multigrid V-cycles (the CGs are float64)
    viscosity_passes: int = 2  # predictor steps the granular viscosity and friction come from
    # time.predicted_pressure_gradient: the final solve also takes the predictor's pressure
    # gradient, and its projection corrects from that pressure. Measured with arithmetic shear
    # edges: more accurate in time on coarse grids (C4 48x20 CFL 0.5 vs 0.005: -0.15 % instead of
    # -0.76 %), but at C4's thesis resolution (288x112) it let a grid-scale pressure mode grow
    # from t = 0.15 s (a diagonal line of cells at negative pressure and nu_min, sec. II.8.3's
    # pressure oscillations; the mu(I) of Table II.1 is ill-posed at every I) that reshaped the
    # pile. With layered edges and one pass neither held at CFL 0.5 (48x20: +0.49 % against the
    # default's +0.53 %; 288x112 p noise 0.34 against 3.10); with the two passes now default it is
    # 0.26 % against 0.29 % at 48x20 and the 288x112 mode is back (p noise 1.12 against 0.23),
    # so it stays off by default
    predicted_gradient: bool = False
    # relative residual of the predictor solves (solver.predictor_tol): their velocity and pressure
    # only feed the final solve's viscosity and friction (and its pressure gradient with
    # predicted_gradient, whose final projection corrects that pressure's error). Measured with
    # the predicted gradient, C4 96x40 at 1e-7 / 1e-5 / 1e-4 / 1e-3: predictor CG
    # iterations per step 26.8 / 13.5 / 6.9 / 2.5 (viscous) and 5.8 / 4.1 / 3.2 / 2.7 (pressure),
    # runout 0.404023 / 0.404023 / 0.404022 / 0.404156 m, the final solves' iterations unchanged;
    # at CFL 0.05, 1e-7 / 1e-4: runout 0.40015 / 0.40040 m (predictor viscous iterations 11.0 / 2.6)
    predictor_tol: float = 1e-4


def gravity_density_mode(gravity_density: str, granular: bool, gravity) -> str:
    """The gravity density a case gets: "momentum" or "layered" ("auto": layered without a
    granular material when gravity is along one axis, else momentum). Granular cases keep
    "momentum" under "auto": their validation was made with it, and rerun with the layered
    stacking two of its time-step claims fail (C4 96x40 runout CFL 0.5 vs 0.05 1.51 %, C2 a = 1/2
    thesis mode 1.19 % of h0; validation/collapses_layered.md)."""
    if gravity_density == "auto":
        one_axis = sum(float(g) != 0.0 for g in gravity) == 1
        return "layered" if one_axis and not granular else "momentum"
    return gravity_density


def edge_mean(edge_viscosity: str, granular: bool) -> str:
    """The shear-edge mean a case gets: "harmonic", "arithmetic" or "layered" ("auto": layered
    with a granular material, whose partly filled surface cells a harmonic mean would let slide;
    see viscous._edge_eta)."""
    if edge_viscosity == "auto":
        return "layered" if granular else "harmonic"
    return edge_viscosity


PICARD_TOL = 1e-7  # relative residual of the lagged friction Picard pass' first solve (below)


def _add_drag(a, b):
    if a is None:
        return b
    if b is None:
        return a
    return tuple(x + y for x, y in zip(a, b))


def inlet_window(grid: Grid, inlet: Inlet) -> np.ndarray:
    """Open fraction of each boundary face of the inlet side (face_shape without the normal
    axis): faces cut by the ends of ``range`` get the covered fraction, so the inflow is
    speed x range exactly, not rounded to whole cells."""
    shp = [n for k, n in enumerate(grid.shape) if k != inlet.axis]
    m = np.ones(shp)
    if inlet.range is not None:
        tang = [k for k in range(grid.ndim) if k != inlet.axis]
        a = tang.index(inlet.tangent)
        x0 = grid.nodes(inlet.tangent)
        lo = np.maximum(x0[:-1], inlet.range[0])
        hi = np.minimum(x0[1:], inlet.range[1])
        frac = np.clip((hi - lo) / grid.dx[inlet.tangent], 0.0, 1.0)
        m = m * frac.reshape([-1 if k == a else 1 for k in range(len(shp))])
    return m


def atmosphere_pressure(grid: Grid, sides: Sides, gravity, rho0: float, hydrostatic: tuple = ()):
    """Per axis (lo, hi): the atmosphere's static pressure on an open side's faces (Pa, numpy
    arrays of the side's face layer), or None where it is 0 everywhere (every side but an open
    one; an open top under vertical gravity; ``static_pressure = "zero"``). ``hydrostatic``: per
    axis (lo, hi) whether that side's atmosphere is hydrostatic; () = all of them.

    The atmosphere beyond the domain is the background material (density rho0, kg/m^3) at rest,
    so its pressure is hydrostatic, rho0 g . (x - x_top), 0 at the domain's highest point (along
    the non-periodic axes: a periodic atmosphere cannot carry a gradient along its period). With
    p = 0 all along a vertical open side (now ``static_pressure = "zero"``), air at rest in a box
    with an open top and an open side was out of balance by rho0 g H and ran at 3 m/s after
    0.5 s (H = 0.5 m)."""
    periodic = periodic_axes(sides)
    top = [grid.hi[e] if gravity[e] < 0 else grid.lo[e] for e in range(grid.ndim)]
    out = []
    for d in range(grid.ndim):
        pair = []
        for side, idx in ((0, 0), (1, -1)):
            pb = None
            if pressure_dirichlet(sides[d][side]) and (not hydrostatic or hydrostatic[d][side]):
                x = [c[st.sl(grid.ndim, d, idx)] for c in grid.face_mesh(d)]
                val = sum(rho0 * gravity[e] * (x[e] - top[e]) for e in range(grid.ndim)
                          if gravity[e] != 0.0 and not periodic[e])
                val = np.broadcast_to(np.asarray(val, dtype=float), x[0].shape)
                if np.any(val != 0.0):
                    pb = val
            pair.append(pb)
        out.append(tuple(pair))
    return tuple(out)


class Model:
    """Static set-up of a two-component run; ``step`` is a pure jittable function."""

    def __init__(self, grid: Grid, sides: Sides, physics: Physics, numerics: Numerics,
                 inlets: tuple[Inlet, ...] = (), frictions: tuple = (), moving_walls: tuple = ()):
        self.grid, self.sides, self.phys, self.num = grid, sides, physics, numerics
        self.inlets = inlets
        self.moving_walls = tuple(moving_walls)  # (axis, side 0/1, velocity per axis in m/s) of no-slip walls
        self.frictions = tuple(frictions)  # (axis, side 0/1, mu_wall, law) of "friction" walls
        self.open_total = physics.open_total_pressure or tuple((True, True) for _ in range(grid.ndim))
        self.ncomp = len(physics.rho)
        self.psolve = PressureSolver(grid, sides, numerics.tol, numerics.max_iter,
                                     precond_dtype=numerics.preconditioner)
        # the static pressure beyond each open side (None: 0 there)
        self.atmosphere = atmosphere_pressure(grid, sides, physics.gravity, physics.rho[0],
                                              physics.open_hydrostatic)
        # the basal correction is for granular (pressure-dependent) materials: Newtonian-only runs
        # keep the harmonic wall edges and their program as it was
        granular = any(m is not None for m in physics.viscosity_models)
        self.passes = numerics.viscosity_passes if granular else 0
        self.basal_wall = physics.basal_pressure == "wall" and granular
        self.vsolve = ViscousSolver(grid, sides, numerics.viscous_tol, numerics.max_iter,
                                    precond_dtype=numerics.preconditioner, side_mean=self.basal_wall,
                                    edge_mean=edge_mean(physics.edge_viscosity, granular))
        self._wall_head = self._wall_half_cell_head()
        self.face_vol = tuple(jnp.asarray(_volume(grid, (d,))) for d in range(grid.ndim))
        self.area = tuple(jnp.asarray(grid.face_area(d)) for d in range(grid.ndim))
        self._inlet_masks = tuple(inlet_window(grid, i) for i in inlets)
        # per inlet with a tangential velocity, per tangential axis d: the window's open fraction
        # at the nodes along d, where u_d lives (axis j of the mask is the j-th tangential axis)
        self._inlet_node_masks = tuple(
            tuple(np.asarray(st.avg(st.edge_pad(jnp.asarray(m), j), j)) for j in range(grid.ndim - 1))
            if i.tangential else () for i, m in zip(inlets, self._inlet_masks))

    # --- static masks ------------------------------------------------------------------
    def boundary_face_mask(self, d: int) -> np.ndarray:
        """1 on interior faces normal to d and on open sides' faces, 0 on the other boundary layers."""
        m = np.ones(self.grid.face_shape(d))
        for side, idx in ((0, 0), (1, -1)):
            kind = self.sides[d][side]
            # periodic: the first face is an unknown, the last its copy
            if not (pressure_dirichlet(kind) or (kind == "periodic" and side == 0)):
                m[st.sl(self.grid.ndim, d, idx)] = 0.0
        return m

    def unknown_mask(self, geom: Geometry) -> tuple:
        """Faces whose velocity the viscous solve determines (and momentum advection carries).

        An open side's normal velocity is one of them: it lives in the half cell inside the side
        and takes the shear of the flow beside it, with no viscous normal stress from beyond
        (``numerics.viscous``). Until 2026-12-22 it was advanced by gravity and the pressure
        gradient alone: no transport, no viscous stress. Under a flow along the side it stood
        still (a mu(I) layer under an open top grew a travelling wave, incline_bagnold.toml at
        40 x 40), and a channel flow leaving through open ends ran 20.6 % off its developed
        profile there (5.1 % mid-channel; tests/test_core_physics.py)."""
        return tuple(jnp.asarray(self.boundary_face_mask(d)) * (geom.face_frac[d] > 0)
                     for d in range(self.grid.ndim))

    # --- material fields -------------------------------------------------------------
    def full_fractions(self, alpha):
        bg = 1.0 - jnp.sum(alpha, axis=0)
        return jnp.concatenate([bg[None], alpha], axis=0)

    def density(self, alpha):
        rho = jnp.asarray(self.phys.rho)
        return rho[0] + jnp.tensordot(rho[1:] - rho[0], alpha, axes=1)

    def gravity_density(self, alpha, rho_face):
        """Per axis, the face density (kg/m^3) that gravity acts on: ``rho_face`` (the faces'
        momentum density), or with ``physics.gravity_density = "layered"`` on the faces normal
        to gravity the mass of each face's control volume (the halves of its two cells next to
        it) with every cell's components stacked by density along g, lightest against it.

        The momentum density spreads a cell's mass over the cell, so a sliver of water at a
        cell's bottom weighs at the cell's centre; its pressure then stands above the air's
        next to it at a sloping surface (0.4 Pa beside a 0.008 sliver, 64 x 32) and drives the
        air sideways. The stacking is exact for a surface inside a cell row, and the column's
        total weight is the same either way (each cell's two halves hold its mass)."""
        if self.phys.gravity_density != "layered":
            return rho_face
        g = self.grid
        e = next(d for d, gd in enumerate(self.phys.gravity) if gd != 0.0)
        frac = jnp.clip(self.full_fractions(alpha), 0.0, 1.0)
        rho = np.asarray(self.phys.rho, dtype=float)
        # the half against g holds the lightest half of the cell's contents
        filled, up = 0.0, 0.0
        for c in np.argsort(rho, kind="stable"):
            nxt = filled + frac[c]
            up = up + rho[c] * (jnp.minimum(nxt, 0.5) - jnp.minimum(filled, 0.5))
            filled = nxt
        rho_up = 2.0 * up
        rho_cell = jnp.tensordot(jnp.asarray(rho), frac, axes=1)
        rho_down = 2.0 * rho_cell - rho_up
        # the halves toward each face: g along -e puts the light half on the high-index side
        hi, lo = (rho_up, rho_down) if self.phys.gravity[e] < 0 else (rho_down, rho_up)
        n = g.shape[e]
        inner = 0.5 * (hi[st.sl(g.ndim, e, slice(0, n - 1))] + lo[st.sl(g.ndim, e, slice(1, n))])
        if self.psolve.periodic[e]:
            seam = 0.5 * (hi[st.sl(g.ndim, e, slice(n - 1, n))] + lo[st.sl(g.ndim, e, slice(0, 1))])
            first, last = seam, seam
        else:
            first, last = lo[st.sl(g.ndim, e, slice(0, 1))], hi[st.sl(g.ndim, e, slice(n - 1, n))]
        layered = jnp.concatenate([first, inner, last], axis=e)
        return tuple(layered if d == e else r for d, r in enumerate(rho_face))

    def velocity_gradient(self, u, geom: Geometry | None = None, wall=None):
        """(*shape, 3, 3) velocity gradient at cells (1/s, ``numerics.kinematics``): with
        embedded solids in ``geom``, cut cells see their walls (``embedded_wall_gradient``)."""
        if geom is None or not geom.has_wall_cells:
            return velocity_gradient(self.grid, self.sides, u, wall)
        L = velocity_gradient(self.grid, self.sides, u, wall, geom.shear_inv)
        return embedded_wall_gradient(self.grid, self.sides, u, L, geom.face_frac, geom.wall, geom.wall_cells,
                                      geom.shear_inv, wall)

    def viscosity(self, alpha, u=None, p=None, D=None, wall=None, geom: Geometry | None = None,
                  cut_wall_pressure: bool = False):
        """Mixture dynamic viscosity eta = sum_i alpha_i eta_i (Pa s), I.37.

        Newtonian components contribute their constant mu; granular ones (``viscosity_models``)
        rho_i nu_i(D, p_s) from the registered rheology, with D from the current velocity and the
        effective pressure p_s of ``effective_pressure``, truncated to [nu_min, nu_max].
        The step evaluates it at a predictor step's end velocity and pressure
        (``viscosity_passes`` >= 1, the default) or at its start (0: lagged); the stress is implicit.
        ``D``: the strain rate of ``u`` at cells (..., 3, 3) if the caller has it already;
        ``wall``: the sides' tangential velocities for it (``wall_velocity``); ``geom``: the
        embedded solids, whose walls the cut cells' strain rate sees (``velocity_gradient``);
        ``cut_wall_pressure``: the cut cells' rheology pressure extrapolated to their walls
        (``basal``), the viscosity of their wall drag; else their own (the bulk viscosity).
        """
        a = jnp.clip(self.full_fractions(alpha), 0.0, 1.0)
        models = self.phys.viscosity_models or (None,) * self.ncomp
        p_basal = None if p is None else self.basal(p, alpha, geom if cut_wall_pressure else None)
        eta = 0.0
        for k, (mu_k, model) in enumerate(zip(self.phys.mu, models)):
            if model is None or u is None:
                eta = eta + a[k] * mu_k
                continue
            if D is None:
                D = strain_rate(self.velocity_gradient(u, geom, wall))
            rho_k = self.phys.rho[k]
            # MC / MN take the Lode angle of the filtered strain rate (physics.lode_strain_rate)
            D_lode = (filtered_121(D, self.grid.ndim)
                      if self.phys.lode_strain_rate == "filtered" and model.surface != "DP" else None)
            eta = eta + a[k] * rho_k * model.nu(D, self.effective_pressure(p_basal), rho_k, D_lode)
        return eta

    def _wall_half_cell_head(self):
        """|g_n| h/2 (m^2/s^2) in the cells next to a no-slip or friction wall that gravity
        points at, 0 elsewhere; None unless ``basal_pressure = "wall"`` and a material is granular."""
        if not self.basal_wall:
            return None
        g = self.grid
        head = np.zeros(g.shape)
        for d in range(g.ndim):
            for side, idx in ((0, 0), (1, -1)):
                toward = -self.phys.gravity[d] if side == 0 else self.phys.gravity[d]
                if toward > 0 and self.sides[d][side] in ("no_slip", "friction"):
                    head[st.sl(g.ndim, d, idx)] += toward * 0.5 * g.dx[d]
        return jnp.asarray(head)

    def basal(self, p, alpha, geom: Geometry | None = None):
        """The pressure the rheology sees (Pa): p, or with ``basal_pressure = "wall"`` in
        wall-adjacent cells the pressure extrapolated over the half cell to the wall, where
        their wall shear acts. A layer one cell thick otherwise feels the pressure at its
        mid-depth, half its basal pressure, and slides on half its friction. With embedded
        solids in ``geom`` the same in their cut cells: extrapolated from the cell centre to
        the wall's plane along its normal n, by |g.n| times the centre's distance from it
        (``grid.embedded.wall_strain_cells``), where gravity points at the wall. That one is
        for the cut cells' wall drag only (``viscous``): their bulk stress acts at the cell,
        and with the wall's pressure there too a layer on an oblique cut-cell wall ran stiff
        at the wall (the regularised Bagnold layer of ``oblique_bagnold.toml``, 8 / 16 / 32
        cells across: profile error 5.98 / 2.59 / 1.36 % with it, 4.38 / 2.05 / 1.25 % with the
        wall pressure in the drag alone; embedded-floor Bagnold test 0.55 -> 0.49 %)."""
        if self._wall_head is None:
            return p
        head = self._wall_head
        if geom is not None and geom.has_wall_cells:
            normal, dist = geom.wall_cells[0], geom.wall_cells[2]
            g_in = -sum(gd * nd for gd, nd in zip(self.phys.gravity, normal))  # g . (-n): toward the wall
            head = head + jnp.maximum(g_in, 0.0) * dist
        return p + self.density(alpha) * head

    def effective_pressure(self, p):
        """p_s (Pa): the total pressure (II.34), or minus the pore fluid's hydrostatic pressure
        p_hs = rho_c g.(x - x0) below its free surface x0 (II.35-36)."""
        if self.phys.p_hydrostatic is None:
            return p
        return p - self.phys.p_hydrostatic

    # --- boundary values -------------------------------------------------------------
    def apply_inlets(self, u: tuple, t):
        u = list(u)
        for inlet, m in zip(self.inlets, self._inlet_masks):
            d = inlet.axis
            on = (t >= inlet.t_start) & (t < inlet.t_end)
            sign = 1.0 if inlet.side == 0 else -1.0
            idx = 0 if inlet.side == 0 else -1
            layer = u[d][st.sl(self.grid.ndim, d, idx)]
            val = jnp.where(on, sign * inlet.speed * jnp.asarray(m), 0.0)  # closed: a wall again
            u[d] = u[d].at[st.sl(self.grid.ndim, d, idx)].set(jnp.where(jnp.asarray(m) > 0, val, layer))
        return tuple(u)

    def wall_velocity(self, t):
        """Tangential velocities on the domain sides at time t (``boundary.wall_pair``): moving
        no-slip walls, and inlets with a tangential velocity while they are open (over their
        window; shut, a wall at rest). None when every side is at rest, so such runs keep the
        program they had before moving walls existed."""
        if not self.moving_walls and not any(i.tangential for i in self.inlets):
            return None
        nd = self.grid.ndim
        wall = [[[None, None] for _ in range(nd)] for _ in range(nd)]
        for e, k, vel in self.moving_walls:
            for d in range(nd):
                if d != e and vel[d] != 0.0:
                    wall[d][e][k] = jnp.asarray(vel[d])
        for inlet, nodes in zip(self.inlets, self._inlet_node_masks):
            if not inlet.tangential:
                continue
            e = inlet.axis
            on = (t >= inlet.t_start) & (t < inlet.t_end)
            tang = [a for a in range(nd) if a != e]
            for j, d in enumerate(tang):
                val = jnp.where(on, inlet.tangential[j] * jnp.asarray(nodes[j]), 0.0)
                wall[d][e][inlet.side] = jnp.expand_dims(val, e)
        return tuple(tuple(tuple(p) for p in row) for row in wall)

    def inflow_fractions(self, t):
        """Per axis (lo, hi): fraction of each advected component entering through the side."""
        g, m = self.grid, self.ncomp - 1
        out = []
        for d in range(g.ndim):
            shp = [n for k, n in enumerate(g.shape) if k != d]
            pair = [jnp.zeros([m] + shp), jnp.zeros([m] + shp)]
            for inlet, mask in zip(self.inlets, self._inlet_masks):
                if inlet.axis == d and inlet.component >= 0:
                    on = (t >= inlet.t_start) & (t < inlet.t_end)
                    pair[inlet.side] = pair[inlet.side].at[inlet.component].set(
                        jnp.where(on & (jnp.asarray(mask) > 0), 1.0, pair[inlet.side][inlet.component]))
            out.append(tuple(pair))
        return tuple(out)

    # --- time step size --------------------------------------------------------------
    def cfl_numbers(self, u, rho, eta, dt):
        g = self.grid
        conv = sum(jnp.max(jnp.abs(u[d])) / g.dx[d] for d in range(g.ndim)) * dt
        nu = eta / rho
        visc = jnp.max(nu) * sum(2.0 / h ** 2 for h in g.dx) * dt  # III.47 on a uniform grid
        return conv, visc

    def choose_dt(self, s: State, t_stop, geom: Geometry | None = None):
        """(dt, dt_target): dt_target from the CFL limits and growth, dt clipped to land on t_stop.

        The growth limit works from the previous *target*, so landing on an output time does
        not shrink the following steps; the same clipping in a restarted run keeps restarts
        bitwise identical to straight runs.
        """
        g, num = self.grid, self.num
        rate = sum(jnp.max(jnp.abs(s.u[d])) / g.dx[d] for d in range(g.ndim))
        dt = jnp.where(rate > 0, num.cfl / jnp.where(rate > 0, rate, 1.0), num.dt_max)
        dt = jnp.minimum(dt, num.dt_max)
        dt = jnp.where(s.step == 0, jnp.minimum(dt, num.dt_init), jnp.minimum(dt, num.dt_growth * s.dt))
        if num.viscous_cfl is not None:
            rho = self.density(s.alpha)
            nu = self.viscosity(s.alpha, s.u, s.p, geom=geom) / rho
            dt_v = num.viscous_cfl / (jnp.max(nu) * sum(2.0 / h ** 2 for h in g.dx))
            dt = jnp.minimum(dt, dt_v)
        remaining = t_stop - s.t
        # land exactly on t_stop; avoid a sliver step by splitting the last two evenly
        dt_step = jnp.where(remaining < 2.0 * dt, jnp.where(remaining <= dt, remaining, 0.5 * remaining), dt)
        return dt_step, dt

    # --- the time step ---------------------------------------------------------------
    def step(self, s: State, geom: Geometry, t_stop):
        """Advance one step, landing on ``t_stop`` (next output or end time) if it is near."""
        dt, dt_target = self.choose_dt(s, t_stop, geom)
        t_new = jnp.where(jnp.abs(s.t + dt - t_stop) <= 1e-12 * jnp.maximum(1.0, t_stop), t_stop, s.t + dt)
        # s.u is divergence-free with the inlets as they are at s.t (set by the last projection),
        # which the VOF step needs: its volume compensation assumes div u = 0
        u = s.u
        alpha, u_star, rho_face = self.advect(s, u, geom, dt, self.wall_velocity(s.t))
        u_in = self.apply_inlets(u, t_new)
        wall = self.wall_velocity(t_new)
        u_rheo, p_rheo, u_pred, p_pred_it, v_pred_it = self.predict(s, u_in, alpha, u_star, rho_face, geom, dt,
                                                                    wall)
        # predicted_gradient: the final solve's momentum takes the predicted pressure's gradient
        # too, and the projection corrects from that pressure (one base for p and its increment:
        # an increment on the old pressure with the new gradient ran C4 48x20 out 5 % short).
        # C4 48x20 runout at CFL 0.5 / 0.05 / 0.005 with arithmetic edges: 0.3592 / 0.3596 / 0.3620 m
        # without (the default), 0.3614 / 0.3608 / 0.3620 m with it; with layered edges 0.3571 /
        # 0.3556 / 0.3552 m without, 0.3569 m with it at CFL 0.5; see Numerics.predicted_gradient
        s_fin = self.pressure_base(s, p_rheo)
        u_visc, eta, vinfo, pre = self.viscous(s_fin, u_in, alpha, u_star, rho_face, geom, dt, u_rheo, p_rheo,
                                               x0=u_pred, wall=wall)
        v_pred_it = v_pred_it + pre
        u_new, p_new, pinfo = self.project(s_fin, alpha, u_visc, rho_face, geom, dt)

        conv, visc = self.cfl_numbers(u, self.density(alpha), eta, dt)
        umax_d = [jnp.max(jnp.abs(x)) for x in u_new]
        umax = jnp.max(jnp.asarray(umax_d))
        cfl_after = dt * sum(m / h for m, h in zip(umax_d, self.grid.dx))
        finite = jnp.isfinite(umax) & jnp.all(jnp.isfinite(p_new)) & jnp.all(jnp.isfinite(alpha))
        info = StepInfo(dt, conv, visc, pinfo.iterations, pinfo.residual, pinfo.converged,
                        vinfo.iterations, vinfo.residual, vinfo.converged, umax, cfl_after, finite,
                        p_pred_it, v_pred_it)
        return State(t_new, s.step + 1, dt_target, u_new, p_new, alpha), info

    def predict(self, s: State, u_in, alpha, u_star, rho_face, geom: Geometry, dt, wall=None):
        """The ``viscosity_passes`` predictor steps (none for Newtonian cases or 0 passes).

        Each takes the step with the viscosity and wall friction of the last estimate (first: the
        step's start), and its pressure gradient (``predicted_gradient``; else the start's), at
        tolerance ``predictor_tol``. Returns (u_rheo, p_rheo, u_pred, pressure CG iterations,
        viscous CG iterations): the velocity (m/s) and pressure (Pa) the final solve's rheology and
        friction (and with ``predicted_gradient`` its pressure gradient) are taken at, the last
        predictor's unprojected velocity (the final solve's first guess; None without passes)."""
        u_rheo, p_rheo, u_pred = u_in, s.p, None
        p_it, v_it = jnp.asarray(0), jnp.asarray(0)
        for _ in range(self.passes):
            # A lagged rheology pressure made the runout depend on dt (C4 96x40, CFL 0.5 vs 0.05:
            # 4 %). Extrapolating u and p linearly from the last two steps instead costs nothing and
            # fixed CFL 0.5 (0.4 %) but broke small steps (CFL 0.05: runout -13 %), presumably by
            # doubling step-to-step pressure noise (not measured)
            s_k = self.pressure_base(s, p_rheo)
            u_pred, _, pv, pre = self.viscous(s_k, u_in, alpha, u_star, rho_face, geom, dt, u_rheo, p_rheo,
                                              tol=self.num.predictor_tol, x0=u_pred, wall=wall)
            u_rheo, p_rheo, pp = self.project(s_k, alpha, u_pred, rho_face, geom, dt, tol=self.num.predictor_tol)
            v_it, p_it = v_it + pv.iterations + pre, p_it + pp.iterations
        return u_rheo, p_rheo, u_pred, p_it, v_it

    def pressure_base(self, s: State, p_rheo):
        """The state whose pressure a solve takes the gradient of and a projection corrects:
        the predicted pressure with ``predicted_gradient``, else the step's start."""
        return s._replace(p=p_rheo) if self.num.predicted_gradient else s

    def advect(self, s: State, u, geom: Geometry, dt, wall=None):
        """Geometric VOF transport, then momentum with the same mass fluxes; ``wall``: the
        sides' tangential velocities at the step's start (``wall_velocity``).

        Returns (alpha_new, u_star, rho_face): the advected velocity and the staggered density
        transported with it (kg/m^3).
        """
        g, phys = self.grid, self.phys
        if self.ncomp > 1:
            alpha, flux = vof_periodic.advect(s.alpha, u, dt, g, s.step, periodic_axes(self.sides),
                                              inflow=self.inflow_fractions(s.t),
                                              # without solids the cut-cell corrections are no-ops
                                              open_frac=geom.open_frac if geom.has_solids else None,
                                              face_frac=geom.face_frac if geom.has_solids else None)
        else:  # a single material fills the domain: nothing to transport
            alpha, flux = s.alpha, tuple(jnp.zeros((0,) + g.face_shape(d)) for d in range(g.ndim))
        rho_c = jnp.asarray(phys.rho)
        mass_flux = tuple(
            geom.face_frac[d] * self.area[d]
            * (rho_c[0] * u[d] * dt + jnp.tensordot(rho_c[1:] - rho_c[0], flux[d], axes=1))
            for d in range(g.ndim))
        rho_f = face_density(self.density(s.alpha), self.psolve.periodic)
        u_star, rho_face = advect_momentum(g, self.sides, u, rho_f, mass_flux, self.unknown_mask(geom),
                                           self.num.limiter, rho_floor=min(phys.rho), wall=wall)
        return alpha, u_star, rho_face

    def viscous(self, s: State, u, alpha, u_star, rho_face, geom: Geometry, dt, u_rheo=None, p_rheo=None, tol=None,
                x0=None, wall=None):
        """Backward-Euler viscous stress with gravity and the gradient of ``s.p`` (coupled, SPD).

        ``u_rheo``, ``p_rheo``: the velocity and pressure the viscosity and the wall friction are
        evaluated at (default ``u`` and ``s.p``, the step's start); ``tol``: the solve's relative
        residual (default ``viscous_tol``); ``x0``: the first guess (default ``u_star``); ``wall``:
        the sides' tangential velocities at the step's end (``wall_velocity``).

        Returns (u, eta, info of the last solve, CG iterations of a friction Picard pass' first
        solve: 0 without one)."""
        g, phys = self.grid, self.phys
        u_rheo = u if u_rheo is None else u_rheo
        p_rheo = s.p if p_rheo is None else p_rheo
        # cut cells under a granular wall head: their wall drag takes another viscosity (below)
        # on the same strain rate, computed once
        cut_head = geom.has_wall_cells and self._wall_head is not None
        D = None
        if cut_head:
            D = strain_rate(self.velocity_gradient(u_rheo, geom, wall))
        eta = self.viscosity(alpha, u_rheo, p_rheo, D=D, wall=wall, geom=geom)
        gradp = self.pressure_gradient(s.p, s.u)
        vol, vol_frac = self.face_vol, None
        if geom.has_solids:  # cut cells: the momentum of a face lives in its open volume
            vol_frac = tuple(st.face_mean(geom.open_frac, d, self.psolve.periodic[d]) for d in range(g.ndim))
            vol = tuple(v * f for v, f in zip(vol, vol_frac))
        rho_g = self.gravity_density(alpha, rho_face)
        rhs = tuple(rho_face[d] * vol[d] * u_star[d] / dt
                    + vol[d] * (rho_g[d] * phys.gravity[d] - gradp[d]) for d in range(g.ndim))
        if not all_neumann(self.sides):  # an open side
            rhs = tuple(r + f for r, f in zip(rhs, self.open_side_traction(u_rheo, eta)))
        # absolute floor: the residual is measured against the momentum and weight it balances,
        # so a fluid at rest (rhs ~ round-off) does not chase round-off
        mask = self.unknown_mask(geom)
        scale = jnp.sqrt(sum(jnp.sum((m * rho_face[d] * self.face_vol[d] * (jnp.abs(u_star[d]) / dt
                                                                           + abs(phys.gravity[d]))) ** 2)
                             for d, m in enumerate(mask)))
        eta_solve, embedded, keep = eta, None, ()
        if geom.has_solids:
            # embedded no-slip walls: the shear to the wall's true position as an implicit drag
            # on the cut faces, no normal strain across a closed face of a cut cell, and no
            # shear coupling into solid cells (zero there: the harmonic edge means across the
            # wall vanish); open volumes: eta x open fraction scales the cell and edge dissipation volumes
            eta_solve = jnp.where(geom.open_frac > 0, eta, 0.0)
            eta_wall = (self.viscosity(alpha, u_rheo, p_rheo, D=D, wall=wall, geom=geom, cut_wall_pressure=True)
                        if cut_head else eta)
            embedded, keep = self.embedded_wall_drag(eta_wall, geom), geom.wall[2]
        drag = self.wall_drag(u_rheo, p_rheo, alpha, eta) if self.frictions else None
        drag = _add_drag(drag, embedded)
        # without predictor steps, friction walls get a Picard pass below with the friction of the
        # new sliding speed, and this solve only predicts that speed: 1e-7 instead of 1e-9 here
        # takes 7 CG iterations instead of 10 (C4 288x112) and moves the result by ~4e-10
        # relative (1e-5: 4, 4e-8)
        picard = self.frictions and not self.passes
        if tol is None:
            tol = max(self.num.viscous_tol, PICARD_TOL) if picard else None
        else:
            tol = max(self.num.viscous_tol, tol)
        u_visc, vinfo = self.vsolve.solve(rho_face, eta_solve, dt, mask, rhs, u, u_star if x0 is None else x0,
                                          atol=ROUNDOFF_FLOOR * scale, drag=drag, vol_frac=vol_frac,
                                          shear_inv=geom.shear_inv, tol=tol, wall=wall, keep=keep)
        pre = jnp.asarray(0)
        if picard:  # one Picard pass: friction from the new sliding speed (O(dt^2) lag)
            pre = vinfo.iterations
            drag = _add_drag(self.wall_drag(u_visc, p_rheo, alpha, eta), embedded)
            u_visc, vinfo = self.vsolve.solve(rho_face, eta_solve, dt, mask, rhs, u, u_visc,
                                              atol=ROUNDOFF_FLOOR * scale, drag=drag, vol_frac=vol_frac,
                                              shear_inv=geom.shear_inv, wall=wall, keep=keep)
        return u_visc, eta, vinfo, pre

    def open_side_traction(self, u, eta):
        """Shear force (N; per radian if axisymmetric) on the tangential faces beside open sides,
        eta du_a/dx_t times their area on the side (a: the side's normal axis, t: tangential).

        The implicit operator's natural condition on an open side is zero shear traction on the
        tangential faces beside it (the symmetric stress form), while the side's normal faces take
        the shear of the flow beside them; a developed flow leaving through the side has shear
        there, and without this term it left 4.2 % (pipe 8.1 %) off its profile with a pressure
        disturbance of 4-7 % of rho g H at the ends (tests/test_core_physics.py). With it the
        side's traction is eta du_t/dn (pseudo-traction; du_t/dn = 0 by the ghost), which a
        developed flow meets exactly. Lagged (``u``: the velocity the rheology takes): at a
        viscous CFL of 128-2000 it relaxes slowly (an open channel of nu = 1 m^2/s from a random
        start: end pressure 31 -> 11 Pa in 1 s) but stays stable."""
        g = self.grid
        nd = g.ndim
        f = [jnp.zeros(g.face_shape(d)) for d in range(nd)]
        for a in range(nd):
            for k in (0, 1):
                if not pressure_dirichlet(self.sides[a][k]):
                    continue
                lay = st.sl(nd, a, slice(-1, None) if k else slice(0, 1))
                ua, eta_b = u[a][lay], eta[lay]
                for t in range(nd):
                    if t == a:
                        continue
                    signs = [tangential_sign(kind) for kind in self.sides[t]]  # None: periodic
                    dudt = st.diff(st.ghost_pad(ua, t, *signs), t) / g.dx[t]  # on the side's edges
                    pad = st.wrap_pad if self.psolve.periodic[t] else st.edge_pad
                    # harmonic mean of the two cells along the side: at a slide's surface the
                    # arithmetic one put half the slide's viscosity on the air's faces there, an
                    # explicit term far past its stability limit (a nu = 1 slide against an open
                    # side at nu dt / dx^2 ~ 80 blew up at 0.85 s)
                    e_pad = pad(eta_b, t)
                    e_lo = e_pad[st.sl(nd, t, slice(0, -1))]
                    e_hi = e_pad[st.sl(nd, t, slice(1, None))]
                    eta_n = _series(e_lo, e_hi)
                    area = jnp.asarray(_volume(g, (t, a))[lay]) / (0.5 * g.dx[a])
                    f[t] = f[t].at[lay].add((1.0 if k else -1.0) * eta_n * dudt * area)
        return tuple(f)

    def embedded_wall_drag(self, eta, geom: Geometry):
        """Implicit no-slip drag of embedded walls per face (kg/s; ``grid.embedded.wall_shear_cells``):
        the two cells' walls beside each face, each with its cut cell's own viscosity eta (Pa s)."""
        c_lo, c_hi, _ = geom.wall
        return tuple(st.pad0(eta * c_lo[d], d, 0, 1) + st.pad0(eta * c_hi[d], d, 1, 0) for d in range(self.grid.ndim))

    def wall_drag(self, u, p, alpha, eta=None, u_reg: float = 1e-4):
        """Implicit Coulomb friction on friction walls (thesis II.3), per axis on faces (kg/s).

        The shear stress on the wall is mu_wall times the wall pressure p_w (the wall-adjacent
        cell's pressure extrapolated hydrostatically over the half cell), against the sliding
        direction. With ``physics.wall_normal_stress = "traction"`` and ``eta`` (the cells'
        viscosity, Pa s) the ``coulomb`` law takes the normal traction p_w - 2 eta D_nn instead,
        D_nn the wall-adjacent cell's strain rate normal to the wall (1/s): a layer that slides and
        stretches along the wall thins (D_nn < 0), and a yielding granular layer then carries
        part of its weight in its deviatoric stress, so p alone is only about 1 / (1 + mu) of the
        weight there. Lagged in |u| and p, implicit in u, it enters the viscous system as a diagonal
        term k = tau A / |u| on the wall-adjacent tangential faces (u: their speed, m/s), by law:

        - ``coulomb``: tau = mu_wall p_w u / max(|u|, u_reg), u_reg in m/s.
        - ``face_viscosity``: the wall face's viscosity as the thesis' finite-volume code forms
          it: each component's viscosity model with mu_wall as its friction coefficient,
          truncated to its [nu_min, nu_max], mixed by volume fraction (I.37); Newtonian
          components keep their mu. tau = eta_w u / (dx/2), the wall shear of a no-slip face
          with ||D|| = |u| / dx. In a wall cell full of one granular material, where the
          truncation does not bind, this is ``coulomb``. A partly filled cell slides on its
          material's fraction of mu_wall p_w; at nu_min the law adds 2 rho nu_min / dx per unit
          speed, which grows as the grid is refined; below the speed where nu_max binds it is
          linear in u (``coulomb``: below u_reg).
        """
        g, nd = self.grid, self.grid.ndim
        rho = self.density(alpha)
        if any(f[3] == "face_viscosity" for f in self.frictions):
            frac = jnp.clip(self.full_fractions(alpha), 0.0, 1.0)
            models = self.phys.viscosity_models or (None,) * self.ncomp
        drag = [jnp.zeros(g.face_shape(d)) for d in range(nd)]
        for e, side, mu, law in self.frictions:
            idx = 0 if side == 0 else -1
            lay = st.sl(nd, e, slice(0, 1) if side == 0 else slice(-1, None))
            # + rho g h/2 towards a floor (side 0 with gravity pointing at it), - towards a ceiling
            toward = -self.phys.gravity[e] if side == 0 else self.phys.gravity[e]
            p_layer = p[lay] + rho[lay] * toward * 0.5 * g.dx[e]
            if law != "face_viscosity" and eta is not None and self.phys.wall_normal_stress == "traction":
                ue = u[e]
                inner, outer = (slice(1, 2), slice(0, 1)) if side == 0 else (slice(-1, None), slice(-2, -1))
                D_nn = (ue[st.sl(nd, e, inner)] - ue[st.sl(nd, e, outer)]) / g.dx[e]
                p_layer = p_layer - 2.0 * eta[lay] * D_nn
            for d in range(nd):
                if d == e:
                    continue
                p_face = jnp.maximum(st.face_mean(p_layer, d, self.psolve.periodic[d]), 0.0)
                area = jnp.asarray(_volume(g, (d,)) / g.dx[e])
                area = area[st.sl(nd, e, slice(0, 1))] if area.shape[e] > 1 else area
                u_layer = u[d][st.sl(nd, e, slice(0, 1) if side == 0 else slice(-1, None))]
                if law == "face_viscosity":
                    speed = jnp.maximum(jnp.abs(u_layer), 1e-300)
                    eta_w = 0.0
                    for c, (mu_c, model) in enumerate(zip(self.phys.mu, models)):
                        a_c = st.face_mean(frac[c][lay], d, self.psolve.periodic[d])
                        if model is None or getattr(model, "is_newtonian", False):
                            eta_w = eta_w + a_c * mu_c
                            continue
                        rho_c = self.phys.rho[c]
                        nu_c = jnp.clip(mu * p_face * g.dx[e] / (2.0 * rho_c * speed), model.nu_min, model.nu_max)
                        eta_w = eta_w + a_c * rho_c * nu_c
                    k = eta_w * area * 2.0 / g.dx[e]
                else:
                    k = mu * p_face * area / jnp.maximum(jnp.abs(u_layer), u_reg)
                drag[d] = drag[d].at[st.sl(nd, e, idx)].add(jnp.squeeze(k, axis=e))
        return tuple(drag)

    def project(self, s: State, alpha, u_visc, rho_face, geom: Geometry, dt, tol=None):
        """Incremental variable-density projection; returns (u, p, SolveInfo). ``tol``: the
        solve's relative residual (default ``tol``)."""
        g = self.grid
        mask = self.unknown_mask(geom)
        rho_edge = face_density(self.density(alpha), self.psolve.periodic)
        rho_proj = tuple(jnp.where(mask[d] > 0, rho_face[d], rho_edge[d]) for d in range(g.ndim))
        # a periodic axis' last face is its first: one density, so one correction, for both
        rho_proj = tuple(st.sync_faces(r, d) if self.psolve.periodic[d] else r for d, r in enumerate(rho_proj))
        T = face_conductance(g, self.sides, rho_proj, geom.face_frac, dt)
        b = -divergence(g, u_visc, geom.face_frac)
        # floor near round-off of the fluxes themselves: a divergence-free u** needs no iterations
        atol = ROUNDOFF_FLOOR * flux_scale(g, u_visc, geom.face_frac)
        phi, pinfo = self.psolve.solve(T, geom.open_frac <= 0.0, b, atol=atol,
                                       tol=None if tol is None else max(self.num.tol, tol))
        u_new = gradient_update(g, self.sides, u_visc, phi, rho_proj, geom.face_frac, dt)
        return u_new, self.pin_pressure(s.p + phi), pinfo

    def pin_pressure(self, p):
        """p (Pa) shifted to 0 at ``physics.pressure_ref``: the level a domain without an open side
        leaves free (only the rheology sees it); unchanged without a reference."""
        if self.phys.pressure_ref is None:
            return p
        return p - p[self.phys.pressure_ref]

    def pressure_gradient(self, p, u=None):
        """grad p on faces (Pa/m); 0 on walls. Beyond open sides p is the atmosphere's static
        pressure p_a where u leaves (``atmosphere_pressure``: hydrostatic, 0 on an open top), and
        with ``inflow_pressure = "total"`` (the default) its total pressure p_a where u enters:
        p_b = p_a - rho_0 w^2 / 2 with w the inflow speed of ``u`` and rho_0 the background
        density (inflow carries the background). A static 0 on inflow hands the
        entering fluid its kinetic energy for free; an air jet into the open top of a sloshing
        tank then grew by 5-10 m/s in 0.1 s, to 8-18 m/s. Lagged: u is the step's start velocity,
        so the projection's increment keeps phi = 0 beyond the side (Torricelli outflow in
        ``tests/test_core_physics.py``)."""
        g = self.grid
        grad = list(face_gradient(g, self.sides, p))
        for d in range(g.ndim):
            for side, idx in ((0, 0), (1, -1)):
                if not pressure_dirichlet(self.sides[d][side]):
                    continue
                sl = st.sl(g.ndim, d, idx)
                pb = self.atmosphere[d][side]
                pb = 0.0 if pb is None else jnp.asarray(pb)
                if u is not None and self.open_total[d][side]:
                    w = jnp.maximum(u[d][sl] if side == 0 else -u[d][sl], 0.0)  # inflow speed
                    pb = pb - 0.5 * self.phys.rho[0] * w * w
                if isinstance(pb, float):
                    continue
                # the face gradient takes p_b - p_cell (hi) or p_cell - p_b (lo) over h / 2
                grad[d] = grad[d].at[sl].add((2.0 / g.dx[d]) * (pb if side == 1 else -pb))
        return tuple(grad)

    # --- set-up helpers ----------------------------------------------------------------
    def initial_state(self, alpha, u=None, p=None) -> State:
        g = self.grid
        if u is None:
            u = tuple(jnp.zeros(g.face_shape(d)) for d in range(g.ndim))
        if p is None:
            p = jnp.zeros(g.shape)
        # t and dt typed as the step returns them (not weakly typed Python scalars): a jitted
        # step would otherwise compile twice, for the first state and for every later one
        f64 = jnp.float64
        return State(jnp.asarray(0.0, dtype=f64), jnp.asarray(0), jnp.asarray(self.num.dt_init, dtype=f64),
                     tuple(u), p, jnp.asarray(alpha))

    def initial_velocity(self, s: State, geom: Geometry):
        """The initial velocity with the inlets of t = 0 applied, made divergence-free."""
        u = self.apply_inlets(s.u, s.t)
        rho_f = face_density(self.density(s.alpha), self.psolve.periodic)
        T = face_conductance(self.grid, self.sides, rho_f, geom.face_frac, 1.0)
        phi, _ = self.psolve.solve(T, geom.open_frac <= 0.0, -divergence(self.grid, u, geom.face_frac))
        return gradient_update(self.grid, self.sides, u, phi, rho_f, geom.face_frac, 1.0)

    def initial_pressure(self, s: State, geom: Geometry):
        """Pressure in balance with gravity for the initial densities (Pa).

        Projecting the field g (on every face the projection controls) gives p with
        grad p / rho_f = g wherever a hydrostatic balance exists, so a fluid at rest starts with
        u** = 0 and the viscous step never sees the splitting error of a p = 0 start.
        """
        g = self.grid
        rho_f = face_density(self.density(s.alpha), self.psolve.periodic)
        rho_g = self.gravity_density(s.alpha, rho_f)
        ug = []
        for d in range(g.ndim):
            m = np.asarray(self.boundary_face_mask(d))  # open sides' faces included
            ugd = self.phys.gravity[d] * jnp.asarray(m) * (geom.face_frac[d] > 0)
            if rho_g is not rho_f:  # "layered": grad p / rho_f = g rho_g / rho_f at rest
                ugd = ugd * (rho_g[d] / rho_f[d])
            for side, idx in ((0, 0), (1, -1)):
                pb = self.atmosphere[d][side]
                if pb is None:
                    continue
                # p = phi inside; the side's face gradient is grad phi + (2 / h) p_b (hi) or
                # - (2 / h) p_b (lo), so grad phi / rho = g - that on the side's faces
                sl = st.sl(g.ndim, d, idx)
                corr = (2.0 / g.dx[d]) * jnp.asarray(pb) / rho_f[d][sl] * (geom.face_frac[d][sl] > 0)
                ugd = ugd.at[sl].add(-corr if side == 1 else corr)
            ug.append(ugd)
        if any(self.psolve.periodic):
            ug = [st.sync_faces(x, d) if self.psolve.periodic[d] else x for d, x in enumerate(ug)]
        T = face_conductance(g, self.sides, rho_f, geom.face_frac, 1.0)
        # floor near round-off of the fluxes, as in ``project``: where g needs no pressure (gravity
        # along a periodic axis past a cut-cell wall) the divergence is round-off, 1e-22, that a
        # singular system cannot take up, and CG chasing it broke down to NaN
        atol = ROUNDOFF_FLOOR * flux_scale(g, tuple(ug), geom.face_frac)
        phi, info = self.psolve.solve(T, geom.open_frac <= 0.0, -divergence(g, tuple(ug), geom.face_frac), atol=atol)
        return self.pin_pressure(phi)

    def volumes(self, alpha, geom: Geometry):
        """Volume of each component including the background (m^3; m^2 per m in 2D planar)."""
        V = jnp.asarray(self.grid.cell_volume) * geom.open_frac * self.grid.full_volume_factor
        a = self.full_fractions(alpha)
        return jnp.sum(a * V[None], axis=tuple(range(1, a.ndim)))
