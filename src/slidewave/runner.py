"""Runs a validated case: set-up, the time loop, outputs, checkpoints and failure handling.

The numerics receive plain arrays and frozen parameter objects built here once; the loop calls
one compiled time step and writes probes, VTK fields, checkpoints and ``summary.json``.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from . import __version__
from .grid.mac import Grid
from .models.two_component import (Geometry, Inlet, Model, Numerics, Physics, State, atmosphere_pressure, edge_mean,
                                   gravity_density_mode)
from .numerics.boundary import all_neumann, periodic_axes
from .numerics.kinematics import cell_velocity, strain_rate_norm
from .rheology.kinematics import strain_rate


class SimulationError(Exception):
    """A run that had to stop; the message is one line naming time, step, cause and where."""


# --------------------------------------------------------------------------------------
# set-up
# --------------------------------------------------------------------------------------
SIDE_NAMES = ("x", "y", "z")
RUNAWAY_CFL = 10.0


def side_name(d: int, k: int) -> str:
    """"x_lo" ... "z_hi": the case file's name of side k (0 lo, 1 hi) of axis d."""
    return f"{SIDE_NAMES[d]}_{('lo', 'hi')[k]}"


def _each_side(case):
    """(axis, 0/1 for lo/hi, side name, boundary or None) over every side of the domain."""
    for d in range(case.ndim):
        for k in (0, 1):
            yield d, k, side_name(d, k), case.boundary(side_name(d, k))


def _side_pairs(case, f) -> tuple:
    """Per axis (f(axis, 0, lo boundary), f(axis, 1, hi boundary)); a boundary is None where the
    case leaves the side out (a no-slip wall)."""
    return tuple(tuple(f(d, k, case.boundary(side_name(d, k))) for k in (0, 1)) for d in range(case.ndim))


def _sides(case) -> tuple:
    friction = {(d, k) for d, k, _, _ in _friction_walls(case)}
    return _side_pairs(case, lambda d, k, b: "friction" if (d, k) in friction
                       else b.type if b is not None else "no_slip")


def _open_total_pressure(case) -> tuple:
    """Per axis (lo, hi): whether inflow through that side sees the atmosphere's total pressure
    (open sides with ``inflow_pressure = "total"``, the default; other kinds: False)."""
    return _side_pairs(case, lambda d, k, b: b is not None and b.type == "open" and b.inflow_pressure == "total")


def _open_hydrostatic(case) -> tuple:
    """Per axis (lo, hi): whether the atmosphere beyond that side is the background at rest,
    hydrostatic (open sides with ``static_pressure = "hydrostatic"``, the default; other kinds:
    False)."""
    return _side_pairs(case, lambda d, k, b: b is not None and b.type == "open"
                       and b.static_pressure == "hydrostatic")


def _friction_walls(case) -> list:
    """(axis, 0/1 for lo/hi, side name, boundary) of the no-slip walls with Coulomb friction
    (mu_wall): the sides ``_sides`` calls "friction", and the walls ``Model`` gets as frictions."""
    return [(d, k, name, b) for d, k, name, b in _each_side(case)
            if b is not None and b.type == "no_slip" and getattr(b, "mu_wall", None) is not None]


def has_coulomb_wall(case) -> bool:
    """Whether a friction wall of the case uses the "coulomb" law (the one that
    physics.wall_normal_stress changes)."""
    return any((b.wall_law or "coulomb") == "coulomb" for _, _, _, b in _friction_walls(case))


def _moving_walls(case) -> tuple:
    """(axis, 0/1 for lo/hi, velocity per axis in m/s) of the no-slip walls given a velocity."""
    return tuple((d, k, tuple(float(v) for v in b.velocity)) for d, k, _, b in _each_side(case)
                 if b is not None and b.type == "no_slip" and b.velocity is not None)


def _inlets(case, components) -> tuple[Inlet, ...]:
    out = []
    for d, k, _, b in _each_side(case):
        if b is None or b.type != "inlet":
            continue
        tang = [a for a in range(case.ndim) if a != d]
        out.append(Inlet(axis=d, side=k, component=components.index(b.component) - 1,
                         speed=float(b.velocity), t_start=float(b.t_start),
                         t_end=float(b.t_end) if b.t_end is not None else math.inf,
                         range=tuple(b.range) if b.range is not None else None, tangent=tang[0],
                         tangential=tuple(float(v) for v in b.tangential_velocity or ())))
    return tuple(out)


def _materials(case, components):
    from .rheology.registry import make_viscosity

    rho, mu, models = [], [], []
    for name in components:
        m = case.materials[name]
        rho.append(float(m.density))
        spec = dict(m.viscosity)
        model = make_viscosity(spec)
        if model.is_newtonian:
            mu.append(float(spec["mu"]) if "mu" in spec else float(spec["nu"]) * float(m.density))
            models.append(None)
        else:
            mu.append(float(model.nu_max) * float(m.density))  # only used where u is unknown
            models.append(model)
    return tuple(rho), tuple(mu), tuple(models)


def hydrostatic_pore_pressure(case, grid: Grid):
    """p_hs = rho_c g.(x - x0) where positive, else 0 (II.35), at cell centres (Pa); None for
    effective_pressure = "total"."""
    ph = case.physics
    if ph.effective_pressure != "total_minus_hydrostatic":
        return None
    rho_c = float(case.materials[ph.pore_fluid].density)
    xs = np.meshgrid(*[grid.centers(d) for d in range(grid.ndim)], indexing="ij")
    depth = sum(float(gd) * (x - float(x0)) for gd, x, x0 in zip(case.gravity, xs, ph.free_surface))
    return jnp.asarray(rho_c * np.maximum(depth, 0.0))


def _shape_dict(s) -> dict:
    return s.model_dump(mode="json", exclude_none=True, exclude={"component", "velocity"})


def build_geometry(case, grid: Grid) -> Geometry:
    if not case.solids:
        return Geometry(jnp.ones(grid.shape), tuple(jnp.ones(grid.face_shape(d)) for d in range(grid.ndim)))
    from .grid.embedded import embed, shear_inverse_lengths, wall_shear_cells, wall_strain_cells
    from .grid.shapes import shape_from_spec

    shapes = [shape_from_spec(_shape_dict(s), grid.ndim, grid.axisymmetric) for s in case.solids]
    eg = embed(grid, shapes)
    return Geometry(jnp.asarray(eg.open_frac), tuple(jnp.asarray(f) for f in eg.face_frac),
                    tuple(tuple(jnp.asarray(x) for x in part) for part in wall_shear_cells(grid, eg)),
                    tuple(tuple(jnp.asarray(x) for x in pair)
                          for pair in shear_inverse_lengths(grid, eg, periodic=periodic_axes(_sides(case)))),
                    jax.tree_util.tree_map(jnp.asarray, wall_strain_cells(grid, eg)))


def region_fills(case, grid: Grid) -> list[np.ndarray]:
    """Volume fraction of each cell inside each initial region, in the case's order."""
    from .grid.regions import fill_fraction
    from .grid.shapes import shape_from_spec

    return [fill_fraction(grid, shape_from_spec(_shape_dict(reg), grid.ndim, grid.axisymmetric))
            for reg in case.initial.regions]


def region_open_fills(case, grid: Grid, geom: Geometry, fills: list) -> list[np.ndarray]:
    """Fraction of each cell's open (fluid) volume inside each initial region
    (``open_fill_fraction``): a region drawn on a solid fills the open part of the cut cells.
    ``fills``: the regions' ``region_fills``; returned as they are without solids."""
    if not case.solids:
        return fills
    from .grid.embedded import open_fill_fraction
    from .grid.shapes import shape_from_spec

    solids = [shape_from_spec(_shape_dict(s), grid.ndim, grid.axisymmetric) for s in case.solids]
    open_frac = np.asarray(geom.open_frac)
    return [open_fill_fraction(grid, shape_from_spec(_shape_dict(reg), grid.ndim, grid.axisymmetric), solids,
                               f, open_frac) for reg, f in zip(case.initial.regions, fills)]


def initial_fields(case, grid: Grid, components, fills=None):
    """Component fractions of the open volume (all components, background first) and face
    velocities; ``fills``: each region's fraction of the cells' open volume
    (``region_open_fills``; without solids ``region_fills``), if already computed."""
    nc = len(components)
    frac = np.zeros((nc,) + grid.shape)
    frac[0] = 1.0
    vel = np.zeros((grid.ndim,) + grid.shape)
    for reg, f in zip(case.initial.regions, region_fills(case, grid) if fills is None else fills):
        k = components.index(reg.component)
        frac = frac * (1.0 - f)[None]
        frac[k] += f
        if reg.velocity is not None:
            for d in range(grid.ndim):
                vel[d] = np.where(f > 0.5, reg.velocity[d], vel[d])
    u = []
    for d in range(grid.ndim):
        v = vel[d]
        pad = np.concatenate([v.take([0], d), v, v.take([-1], d)], axis=d)
        n = pad.shape[d]
        fa = 0.5 * (pad.take(range(0, n - 1), d) + pad.take(range(1, n), d))
        u.append(fa)
    return frac, u


def check_open_volume(case, geom: Geometry, fills: list) -> None:
    """Solids that leave no fluid, or an initial region wholly inside them, are case errors
    (a run would go on with zero volumes and say nothing). ``fills``: ``region_fills``."""
    from .io.case import CaseError

    if not case.solids:
        return
    open_frac = np.asarray(geom.open_frac)
    if not np.any(open_frac > 0):
        raise CaseError.make("solids", "the solids cover the whole domain", shown=f"{len(case.solids)} solid(s)",
                             allowed="solids that leave open (fluid) cells")
    for i, (reg, f) in enumerate(zip(case.initial.regions, fills)):
        if np.sum(f) > 0 and not np.any(f * open_frac > 0):
            raise CaseError.make(f"initial.regions.{i}", f"the {reg.component} region lies wholly inside the solids",
                                 shown=f"a {reg.shape} of {reg.component}",
                                 allowed="a region that overlaps the open (fluid) part of the domain")


def _probe_points(spec: dict, grid: Grid) -> np.ndarray | None:
    """The points (k, ndim) where a point, line, gauge or extent probe samples; None for the
    others (integral) and for an extent probe without ``at`` (it scans the whole domain)."""
    nd = grid.ndim
    t = spec.get("type")
    if t == "point":
        return np.asarray([spec["at"]], float)
    if t == "line":
        a, b = np.asarray(spec["start"], float), np.asarray(spec["end"], float)
        return a + np.linspace(0.0, 1.0, int(spec.get("n", 50)))[:, None] * (b - a)
    if t in ("gauge", "extent"):
        from .probes.core import axis_index

        axis = nd - 1 if t == "gauge" else axis_index(grid, spec["axis"])
        at = spec.get("x" if t == "gauge" else "at")
        if at is None:
            return None
        at = [float(at)] if np.isscalar(at) else [float(v) for v in at]
        line = grid.centers(axis)
        pts = np.zeros((line.size, nd))
        others = [d for d in range(nd) if d != axis]
        for d, v in zip(others, at):
            pts[:, d] = v
        pts[:, axis] = line
        return pts
    return None


def probes_in_solids(case, grid: Grid, open_frac: np.ndarray) -> list[str]:
    """Probes that sample only closed (solid) cells, e.g. a runout probe at z = 2 mm over a base
    raised by a solid: they would report nothing for the whole run. One line per probe."""
    out = []
    for spec in case.probe_specs():
        pts = _probe_points(spec, grid)
        if pts is None:
            continue
        idx = tuple(np.clip(((pts[:, d] - grid.lo[d]) / grid.dx[d]).astype(int), 0, grid.shape[d] - 1)
                    for d in range(grid.ndim))
        if np.all(open_frac[idx] == 0.0):
            out.append(f"{spec['name']} ({spec['type']}) samples only cells inside the solids")
    return out


def inlets_in_solids(case, grid: Grid, geom: Geometry) -> list[str]:
    """Inlets whose window is partly or wholly closed by the solids: they deliver only the open
    part (speed x open window), which `check` says, per side."""
    from .models.two_component import inlet_window

    out = []
    for inlet in _inlets(case, list(case.component_names)):
        w = inlet_window(grid, inlet)
        side = 0 if inlet.side == 0 else -1
        ff = np.take(np.asarray(geom.face_frac[inlet.axis]), side, axis=inlet.axis)
        area = np.broadcast_to(np.take(grid.face_area(inlet.axis), side, axis=inlet.axis), w.shape)
        share = float(np.sum(w * ff * area) / np.sum(w * area))
        if share < 1.0 - 1e-9:
            out.append(f"{side_name(inlet.axis, inlet.side)}: {100 * share:.0f} % of the inlet's "
                       "window is open, the rest lies inside the solids")
    return out


def _pressure_ref(case, grid: Grid):
    """Index of the cell holding ``physics.pressure_reference`` (None without one)."""
    x = case.physics.pressure_reference
    if x is None:
        return None
    return tuple(int(np.clip(np.floor((x[d] - grid.lo[d]) / grid.dx[d]), 0, grid.shape[d] - 1))
                 for d in range(grid.ndim))


def build(case):
    """Model, geometry and initial state for a case."""
    grid = case.grid()
    components = list(case.component_names)
    rho, mu, models = _materials(case, components)
    phys = Physics(rho=rho, mu=mu, gravity=tuple(float(g) for g in case.gravity), viscosity_models=models,
                   effective_pressure=case.physics.effective_pressure,
                   basal_pressure=case.physics.basal_pressure, edge_viscosity=case.physics.edge_viscosity,
                   lode_strain_rate=case.physics.lode_strain_rate,
                   gravity_density=gravity_density_mode(case.physics.gravity_density, any(m is not None for m in models),
                                                        case.gravity),
                   wall_normal_stress=case.physics.wall_normal_stress,
                   open_total_pressure=_open_total_pressure(case), open_hydrostatic=_open_hydrostatic(case),
                   p_hydrostatic=hydrostatic_pore_pressure(case, grid), pressure_ref=_pressure_ref(case, grid))
    t = case.time
    num = Numerics(cfl=t.cfl, dt_max=t.dt_max, dt_init=t.dt_init, viscous_cfl=t.viscous_cfl,
                   tol=case.solver.tol, viscous_tol=case.solver.viscous_tol, max_iter=case.solver.max_iter,
                   preconditioner=case.solver.preconditioner, viscosity_passes=t.viscosity_passes,
                   predictor_tol=case.solver.predictor_tol, predicted_gradient=t.predicted_pressure_gradient)
    frictions = tuple((d, k, float(b.mu_wall), b.wall_law or "coulomb") for d, k, _, b in _friction_walls(case))
    model = Model(grid, _sides(case), phys, num, _inlets(case, components), frictions, _moving_walls(case))
    geom = build_geometry(case, grid)
    fills = region_fills(case, grid)
    check_open_volume(case, geom, fills)
    if phys.pressure_ref is not None and not float(geom.open_frac[phys.pressure_ref]) > 0.0:
        from .io.case import CaseError
        raise CaseError.make("physics.pressure_reference", "the point lies inside a solid",
                             shown=str(list(case.physics.pressure_reference)), allowed="a point in the open fluid")
    frac, u = initial_fields(case, grid, components, region_open_fills(case, grid, geom, fills))
    alpha = frac[1:] * (np.asarray(geom.open_frac) > 0)[None]
    u = [np.asarray(x) * np.asarray(geom.face_frac[d] > 0) for d, x in enumerate(u)]
    state = model.initial_state(jnp.asarray(alpha), tuple(jnp.asarray(x) for x in u))
    state = state._replace(u=jax.jit(model.initial_velocity)(state, geom))
    state = state._replace(p=jax.jit(model.initial_pressure)(state, geom))
    return model, geom, state, components


FREE_PRESSURE_LEVEL = ("no open side: the pressure's level is the solver's zero mean over the cells, and the "
                       "granular rheology reads it as stress; set physics.pressure_reference to a point in the "
                       "open fluid (e.g. the air) where p = 0")


def free_pressure_level(case) -> bool:
    """A case whose granular rheology reads a pressure level nothing fixes: no open side (walls
    and periodic sides only), a granular material and no ``physics.pressure_reference``."""
    if case.physics.pressure_reference is not None or not all_neumann(_sides(case)):
        return False
    return any(m is not None for m in _materials(case, list(case.component_names))[2])


def pressure_level_warning(case) -> str | None:
    """The warning ``slidewave run`` prints for ``free_pressure_level`` cases (None otherwise)."""
    return f"physics.pressure_reference: {FREE_PRESSURE_LEVEL}" if free_pressure_level(case) else None


def describe_case(case) -> dict[str, Any]:
    grid = case.grid()
    ncomp = len(case.component_names)
    faces = sum(int(np.prod(grid.face_shape(d))) for d in range(grid.ndim))
    # state + solver work arrays (roughly 40 cell-sized float64 arrays per component/field)
    mem = (grid.ncells * (ncomp + 40) + faces * 30) * 8 / 2 ** 20
    from .numerics.pressure import n_levels

    nlev = n_levels(grid.shape)
    coarse = tuple(n >> (nlev - 1) for n in grid.shape)
    out = {
        "mode": case.domain.mode + (" 3D" if grid.ndim == 3 else " 2D"),
        "cells": list(grid.shape),
        "total_cells": grid.ncells,
        "dx_m": list(grid.dx),
        "components": list(case.component_names),
        "memory_mb_estimate": round(mem, 1),
        "first_dt_s": float(min(case.time.dt_init, case.time.dt_max)),
        "end_time_s": case.time.end,
        "multigrid_levels": nlev,
        "coarsest_grid": list(coarse),
    }
    rho, _, models = _materials(case, list(case.component_names))
    granular = any(m is not None for m in models)
    out["edge_viscosity"] = f"{edge_mean(case.physics.edge_viscosity, granular)} ({case.physics.edge_viscosity})"
    gd = case.physics.gravity_density
    out["gravity_density"] = f"{gravity_density_mode(gd, granular, case.gravity)} ({gd})"
    n = case.time.viscosity_passes
    if granular:
        grad = "; predicted pressure gradient" if case.time.predicted_pressure_gradient else ""
        out["viscosity_passes"] = (f"{n} (predicted granular viscosity{grad}; predictor CG tolerance "
                                   f"{case.solver.predictor_tol:g})" if n else f"{n} (lagged granular viscosity)")
    else:
        out["viscosity_passes"] = f"{n} (no granular material: not used)" if n else "0"
    if case.physics.pressure_reference is not None:
        out["pressure_level"] = f"p = 0 at {list(case.physics.pressure_reference)} (physics.pressure_reference)"
    elif free_pressure_level(case):
        out["pressure_level"] = FREE_PRESSURE_LEVEL
    if any(m is not None and m.surface != "DP" for m in models):
        out["lode_strain_rate"] = f"{case.physics.lode_strain_rate} (the Lode angle of the MC / MN yield factor)"
    walls = _friction_walls(case)
    friction = [f"{name}: mu_wall {b.mu_wall:g} ({b.wall_law or 'coulomb'})" for _, _, name, b in walls]
    if friction:
        out["friction_walls"] = ", ".join(friction)
    moving = [f"{side_name(d, k)}: {list(v)} m/s" for d, k, v in _moving_walls(case)]
    if moving:
        out["moving_walls"] = ", ".join(moving)
    atm = atmosphere_pressure(grid, _sides(case), tuple(float(g) for g in case.gravity), rho[0],
                              _open_hydrostatic(case))
    opened = []
    for d, k, name, b in _each_side(case):
        if b is None or b.type != "open":
            continue
        pb = atm[d][k]
        if b.static_pressure == "zero":
            static = "p = 0 along it"
        elif pb is None:
            static = "p = 0 (the background's hydrostatic pressure)"
        else:
            static = f"p = {pb.min():.4g} ... {pb.max():.4g} Pa (the background's hydrostatic pressure)"
        opened.append(f"{name}: {static}, inflow at {b.inflow_pressure} pressure")
    if opened:
        out["open_sides"] = "; ".join(opened)
    inlets = []
    for i in _inlets(case, list(case.component_names)):
        end = "end" if math.isinf(i.t_end) else f"{i.t_end:g} s"
        tang = f", tangential {list(i.tangential)} m/s" if i.tangential else ""
        inlets.append(f"{side_name(i.axis, i.side)}: {case.component_names[i.component + 1]} "
                      f"at {i.speed:g} m/s normal{tang}, {i.t_start:g} s to {end}")
    if inlets:
        out["inlets"] = "; ".join(inlets)
    if has_coulomb_wall(case):
        out["wall_normal_stress"] = (f"{case.physics.wall_normal_stress} (the normal stress of the Coulomb walls: "
                                     + ("p - 2 eta D_nn)" if case.physics.wall_normal_stress == "traction" else "p)"))
    if case.solids:  # cut cells cost a moment; only cases with solids need the check
        geom = build_geometry(case, grid)
        check_open_volume(case, geom, region_fills(case, grid))
        buried = probes_in_solids(case, grid, np.asarray(geom.open_frac))
        if buried:
            out["probes_in_solids"] = "; ".join(buried)
        shut = inlets_in_solids(case, grid, geom)
        if shut:
            out["inlets_in_solids"] = "; ".join(shut)
    if int(np.prod(coarse)) > 512:
        out["warning"] = (f"multigrid stops at {coarse} (few factors of 2 in the cell counts); "
                          "choose cells divisible by 2^k for a fast solve, e.g. " +
                          str([max(4, (n // 16) * 16) for n in grid.shape]))
    return out


# --------------------------------------------------------------------------------------
# fields for output
# --------------------------------------------------------------------------------------
def make_field_fn(model: Model, components):
    g = model.grid

    @jax.jit
    def fields(s: State, geom: Geometry):
        # no component inside a solid: the background's 1 - sum would put it there (air in a ramp)
        a = model.full_fractions(s.alpha) * (geom.open_frac > 0)[None]
        rho = model.density(s.alpha)
        L = model.velocity_gradient(s.u, geom, model.wall_velocity(s.t))
        eta = model.viscosity(s.alpha, s.u, s.p, D=strain_rate(L), geom=geom)
        out = {f"alpha.{c}": a[k] for k, c in enumerate(components)}
        out.update(p=s.p, u=cell_velocity(g, s.u), rho=rho, nu=eta / rho, D_norm=strain_rate_norm(L))
        return out

    return fields


def _host(d):
    return {k: np.asarray(v) for k, v in d.items()}


# --------------------------------------------------------------------------------------
# the run
# --------------------------------------------------------------------------------------
def _state_arrays(s: State) -> dict[str, np.ndarray]:
    out = {"t": np.asarray(s.t), "step": np.asarray(s.step), "dt": np.asarray(s.dt), "p": np.asarray(s.p),
           "alpha": np.asarray(s.alpha)}
    for d, x in enumerate(s.u):
        out[f"u{d}"] = np.asarray(x)
    return out


def _state_from(arrays, ndim) -> State:
    return State(jnp.asarray(arrays["t"]), jnp.asarray(arrays["step"]), jnp.asarray(arrays["dt"]),
                 tuple(jnp.asarray(arrays[f"u{d}"]) for d in range(ndim)), jnp.asarray(arrays["p"]),
                 jnp.asarray(arrays["alpha"]))


def _iteration_stats(counts):
    """{"mean", "max"} of per-step CG iteration counts (None for a run without steps)."""
    return {"mean": float(np.mean(counts)) if counts else None, "max": int(np.max(counts)) if counts else None}


class _Stats:
    def __init__(self):
        self.dts, self.p_iter, self.v_iter, self.cfl, self.vcfl = [], [], [], [], []
        self.p_pred, self.v_pred = [], []  # iterations of the predicting solves
        self.t_step = 0.0

    def add(self, info):
        self.dts.append(float(info.dt))
        self.p_iter.append(int(info.p_iter))
        self.v_iter.append(int(info.v_iter))
        self.p_pred.append(int(info.p_iter_pred))
        self.v_pred.append(int(info.v_iter_pred))
        self.cfl.append(float(info.cfl))
        self.vcfl.append(float(info.visc_cfl))

    def to_meta(self):
        return {"dts": self.dts, "p_iter": self.p_iter, "v_iter": self.v_iter, "cfl": self.cfl, "vcfl": self.vcfl,
                "p_pred": self.p_pred, "v_pred": self.v_pred, "t_step": self.t_step}

    @classmethod
    def from_meta(cls, m):
        s = cls()
        s.dts, s.p_iter, s.v_iter, s.cfl, s.vcfl = m["dts"], m["p_iter"], m["v_iter"], m["cfl"], m["vcfl"]
        # checkpoints written before the predictor counts existed: those steps count 0
        s.p_pred, s.v_pred = m.get("p_pred", [0] * len(s.dts)), m.get("v_pred", [0] * len(s.dts))
        s.t_step = m.get("t_step", 0.0)
        return s


def _where_max(arr, grid: Grid) -> str:
    a = np.asarray(arr)
    bad = ~np.isfinite(a)
    idx = np.unravel_index(np.argmax(bad) if bad.any() else np.argmax(np.abs(a)), a.shape)
    shp = a.shape
    xs = []
    for d, i in enumerate(idx):
        n = grid.shape[d]
        x = grid.lo[d] + (i + (0.5 if shp[d] == n else 0.0)) * grid.dx[d]
        xs.append(f"{x:.4g}")
    return "(" + ", ".join(xs) + ") m"


def _check(info, prev: State, new: State, model: Model, step: int):
    g = model.grid
    t = float(prev.t)
    if not bool(info.finite):
        arrs = [np.asarray(x) for x in new.u] + [np.asarray(new.p)]
        where = next((_where_max(a, g) for a in arrs if not np.all(np.isfinite(a))), "unknown")
        raise SimulationError(f"t = {t:.6g} s, step {step}: non-finite values (NaN/inf) near {where}")
    cfl_after = float(info.cfl_after)  # computed inside the step: no extra device work per step
    # a single step may end above the target CFL (the next dt then shrinks); a runaway is a
    # velocity that outruns the grid by an order of magnitude within one step
    if cfl_after > RUNAWAY_CFL:
        d = int(np.argmax([float(jnp.max(jnp.abs(new.u[k]))) / g.dx[k] for k in range(g.ndim)]))
        raise SimulationError(f"t = {t:.6g} s, step {step}: runaway CFL {cfl_after:.3g} (> {RUNAWAY_CFL:g}) with "
                              f"|u| = {float(info.umax):.3g} m/s near {_where_max(new.u[d], g)}")
    if not bool(info.p_ok):
        raise SimulationError(f"t = {t:.6g} s, step {step}: pressure solver did not converge "
                              f"({int(info.p_iter)} iterations, residual {float(info.p_res):.2e})")
    if not bool(info.v_ok):
        raise SimulationError(f"t = {t:.6g} s, step {step}: viscous solver did not converge "
                              f"({int(info.v_iter)} iterations, residual {float(info.v_res):.2e})")


# what a restart may change: when to stop and how often to checkpoint (everything else would
# make the continued run a different case, or break the probe and field series already written)
RESTART_MAY_CHANGE = ("time.end", "time.max_steps", "output.checkpoint_minutes", "description")


def _flat(d: dict, pre: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{pre}{k}."))
        else:
            out[f"{pre}{k}"] = v
    return out


def check_restart_case(case, previous_toml: str):
    """The case to continue with: ``case``, with the run's own output interval where the new
    one is only the default (time.end / 20, which moves with a new end time). Raises a
    CaseError naming the first other field in which it differs from the case of the run being
    continued (its case.toml), apart from RESTART_MAY_CHANGE."""
    import tomllib

    from .io.case import CaseError, _show, parse_case

    try:
        previous = parse_case(tomllib.loads(previous_toml))
    except (tomllib.TOMLDecodeError, CaseError):
        return case  # a case.toml from an older version: nothing reliable to compare against
    if case.output.every != previous.output.every and case.output.every == case.time.end / 20:
        case = case.model_copy(update={"output": case.output.model_copy(update={"every": previous.output.every})})
    before = _flat(previous.to_toml_dict())
    now = _flat(case.to_toml_dict())
    for key in sorted(set(before) | set(now)):
        if key in RESTART_MAY_CHANGE or before.get(key) == now.get(key):
            continue
        old = before.get(key, "nothing (unset)")
        raise CaseError.make(key, "differs from the run being continued (--restart)", now.get(key, ...),
                             f"the run's own value, {_show(old) if key in before else old}; a restart may change only "
                             + ", ".join(RESTART_MAY_CHANGE[:3]))
    return case


# what a finished or stopped run leaves that a new run in the same folder would not overwrite
# before its end: without this, a fresh run killed early sits next to the old run's "completed"
# summary.json, and a --restart after it would continue from the old run's checkpoint
STALE_OUTPUTS = ("summary.json", "checkpoint.npz", "analysis/pile_profile.csv", "analysis/dissipation_by_lode.csv")


def clear_stale_outputs(out_dir: Path) -> None:
    """Remove an earlier run's summary, checkpoint and end-of-run analysis from ``out_dir``."""
    for name in STALE_OUTPUTS:
        (Path(out_dir) / name).unlink(missing_ok=True)


def run_case(case, out_dir: Path, restart: bool = False, progress: bool = True,
             max_steps: int | None = None) -> dict:
    from .io.checkpoint import load_checkpoint, save_checkpoint
    from .io.summary import write_summary
    from .io.vtk import PvdSeries
    from .io.atomic import atomic_write_text
    from .probes import ProbeWriter, make_probe

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if restart and (out_dir / "case.toml").exists():
        case = check_restart_case(case, (out_dir / "case.toml").read_text())
    wall0 = time.perf_counter()
    model, geom, state, components = build(case)
    grid = model.grid
    t_end = float(case.time.end)
    every = float(case.output.every)
    probe_every = float(case.output.probe_every)
    max_steps = max_steps or case.time.max_steps
    ckpt_path = out_dir / "checkpoint.npz"
    fields_fn = make_field_fn(model, components)
    analysis = None
    if case.output.analysis:
        from .analysis.run import RunAnalysis, slide_index

        try:
            k_slide = slide_index(case, components)
        except ValueError as e:
            raise SimulationError(str(e)) from None
        analysis = RunAnalysis(model, geom, components, k_slide)

    vol0 = np.asarray(model.volumes(state.alpha, geom))
    stats = _Stats()
    n_out = 0
    wall_prev = 0.0
    restart_time = None
    if restart:
        if not ckpt_path.exists():
            raise SimulationError(f"--restart: no checkpoint at {ckpt_path}")
        arrays, meta = load_checkpoint(ckpt_path)
        state = _state_from(arrays, grid.ndim)
        if tuple(state.alpha.shape[1:]) != tuple(grid.shape):
            from .io.case import CaseError

            raise CaseError.make("domain.cells", "differs from the checkpoint's grid (--restart)", list(grid.shape),
                                 f"the checkpoint's cells, {list(state.alpha.shape[1:])}")
        stats = _Stats.from_meta(meta["stats"])
        n_out = int(meta["n_out"])
        vol0 = np.asarray(meta["vol0"])
        wall_prev = float(meta.get("wall_time_s", 0.0))
        restart_time = float(state.t)
        if analysis is not None and "analysis" in meta:
            analysis.load_meta(meta["analysis"])
    if not restart:
        clear_stale_outputs(out_dir)
    atomic_write_text(out_dir / "case.toml", case.to_toml())

    densities = {c: float(case.materials[c].density) for c in components}
    open_frac = np.asarray(geom.open_frac) if case.solids else None  # integrals weigh cut cells by it
    probes = [make_probe(p, grid, components, densities, case.gravity, open_frac) for p in case.probe_specs()]
    pw = ProbeWriter(out_dir, probes, restart_time=restart_time)
    pvd = PvdSeries(out_dir, "fields", restart_time=restart_time)
    vtk_fields = set(case.output.fields)

    def vtk_select(f):
        keep = {}
        for k, v in f.items():
            base = k.split(".")[0]
            if base in vtk_fields or k in vtk_fields or base == "D_norm":
                keep[k] = v
        return keep

    # compile once, timed apart from running
    step_fn = jax.jit(model.step)
    t0 = time.perf_counter()
    t_stop0 = jnp.asarray(min(t_end, (n_out + (0 if restart else 1)) * every) if every > 0 else t_end)
    compiled = step_fn.lower(state, geom, t_stop0).compile()
    compile_time = time.perf_counter() - t0

    def write_fields(s):
        f = _host(fields_fn(s, geom))
        keep = vtk_select(f)
        if open_frac is not None:  # the solids, for ParaView (threshold it) and `slidewave plot`
            keep["open_frac"] = open_frac
        if analysis is not None:
            keep.update(analysis.output_fields(s))
        pvd.write(grid, keep, float(s.t))
        return f

    if not restart:
        f = write_fields(state)
        pw.sample(f, 0.0)
        n_out = 1

    def save(s, status="running"):
        meta = {"stats": stats.to_meta(), "n_out": n_out, "vol0": vol0.tolist(), "status": status,
                "wall_time_s": wall_prev + time.perf_counter() - wall0, "case": case.name}
        if analysis is not None:
            meta["analysis"] = analysis.to_meta()
        save_checkpoint(ckpt_path, _state_arrays(s), meta)
        pw.flush()

    bar = None
    if progress:
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                       TextColumn("t = {task.completed:.4g} / {task.total:.4g} s"),
                       TextColumn("dt = {task.fields[dt]:.2e} s"), TimeRemainingColumn())
        bar.start()
        task = bar.add_task(case.name, total=t_end, completed=float(state.t), dt=float(state.dt))

    # steps also end on the inlets' opening and closing times, so an inlet delivers over exactly
    # its window (the step that straddled t_end delivered for the whole step)
    events = sorted({t for i in model.inlets for t in (i.t_start, i.t_end) if 0.0 < t < t_end})

    def next_event(t):
        return next((e for e in events if e > t * (1 + 1e-12) + 1e-300), t_end)

    last_ckpt = time.perf_counter()
    ckpt_every = 60.0 * float(case.output.checkpoint_minutes)
    next_probe = float(state.t) + probe_every
    status = "completed"
    error = None
    try:
        while float(state.t) < t_end * (1 - 1e-12) and (max_steps is None or int(state.step) < max_steps):
            t_stop = min(t_end, n_out * every, next_event(float(state.t)))
            ts = time.perf_counter()
            new, info = compiled(state, geom, jnp.asarray(t_stop))
            info = jax.device_get(info)
            stats.t_step += time.perf_counter() - ts
            _check(info, state, new, model, int(state.step))
            state = new
            stats.add(info)
            if analysis is not None:
                analysis.step(state, info.dt)
            t = float(state.t)
            f = None
            if probe_every == 0.0 or t >= next_probe - 1e-12 or t >= t_end * (1 - 1e-12):
                f = _host(fields_fn(state, geom))
                pw.sample(f, t)
                next_probe = t + probe_every
            if t >= n_out * every * (1 - 1e-12) or t >= t_end * (1 - 1e-12):
                write_fields(state)
                n_out += 1
            if time.perf_counter() - last_ckpt > ckpt_every:
                save(state)
                last_ckpt = time.perf_counter()
            if bar is not None:
                bar.update(task, completed=t, dt=float(info.dt))
    except SimulationError as e:
        status, error = "failed", str(e)
    except KeyboardInterrupt:
        status, error = "interrupted", f"interrupted by the user at t = {float(state.t):.6g} s"
    finally:
        if bar is not None:
            bar.stop()
    save(state, status)
    pw.flush()

    vol1 = np.asarray(model.volumes(state.alpha, geom))
    dts = np.asarray(stats.dts) if stats.dts else np.asarray([np.nan])
    summary = {
        "slidewave_version": __version__,
        "case": case.name,
        "status": status,
        "error": error,
        "cells": list(grid.shape),
        "steps": int(state.step),
        "sim_time_s": float(state.t),
        "wall_time_s": wall_prev + time.perf_counter() - wall0,
        "compile_time_s": compile_time,
        "step_time_s": stats.t_step,
        "dt": {"min": float(dts.min()), "mean": float(dts.mean()), "max": float(dts.max())},
        "cfl": {"max": float(np.max(stats.cfl)) if stats.cfl else None},
        "viscous_cfl": {"max": float(np.max(stats.vcfl)) if stats.vcfl else None,
                        "mean": float(np.mean(stats.vcfl)) if stats.vcfl else None},
        "solver_iterations": {
            "pressure": _iteration_stats(stats.p_iter),
            "viscous": _iteration_stats(stats.v_iter),
            # per step, the solves before the final ones: viscosity_passes predictors, or the
            # first solve of the friction Picard pass
            "predictor": {"pressure": _iteration_stats(stats.p_pred), "viscous": _iteration_stats(stats.v_pred)},
        },
        # the shear-edge mean "auto" resolved to (physics.edge_viscosity): what a rerun must match
        "edge_viscosity": model.vsolve.edge_mean,
        # the same for physics.gravity_density
        "gravity_density": model.phys.gravity_density,
        "volumes": {c: {"initial": float(vol0[k]), "final": float(vol1[k])} for k, c in enumerate(components)},
        "probes": pw.final_values(),
        "cell_steps_per_s": grid.ncells * len(stats.dts) / stats.t_step if stats.t_step > 0 else None,
    }
    if analysis is not None:
        summary["analysis"] = analysis.finish(state, out_dir)
    write_summary(out_dir / "summary.json", summary)
    pw.close()
    if status == "failed":
        raise SimulationError(error)
    if status == "interrupted":
        raise SimulationError(f"{error}; checkpoint written to {ckpt_path}, continue with --restart")
    return summary
