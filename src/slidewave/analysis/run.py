"""The granular analysis a run writes when ``output.analysis = true`` (Paper I, sec. I.4-I.5).

- extra VTK fields at every output time: ``lode_angle`` (deg; of the cell strain rate, the
  rheology's), ``lode_angle_slide`` (deg; of the slide-side strain rate,
  ``numerics.kinematics.slide_velocity_gradient``: the same inside the slide, without the air's
  shear in its surface cells), ``stress_ratio_mc_dp``,
  ``stress_ratio_mn_dp``, ``dissipation`` (W/m^3), ``shear_band``, ``band_class`` (Fig. I.16);
- the dissipated energy binned by Lode angle, integrated over every step (Fig. I.17):
  ``analysis/dissipation_by_lode.csv`` (columns ``lode_lo_deg``, ``lode_hi_deg``,
  ``energy_J``; J per metre in 2D planar, J for the full ring in axisymmetric mode);
- the final pile profile: ``analysis/pile_profile.csv`` (``x``, ``h``, ``z_surface``);
- in summary.json under ``analysis``: the slide material, the extremes of the two stress ratios
  over all output times among cells that flow (||D|| > ``MIN_RATE``), and the energy per bin.

The slide is the first material with a non-Newtonian viscosity unless ``output.analysis_component``
names one. Its friction coefficient field mu comes from its own rheology at the current D and p.
"""
from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from ..io.atomic import atomic_write_text
from ..numerics.kinematics import slide_velocity_gradient
from .granular import dissipation_by_lode, granular_fields
from .profile import pile_profile, write_profile_csv

# 1/s: cells slower than this are "at rest" for the stress-ratio extremes; their Lode angle is
# set by round-off-sized strain rates and says nothing about the flow
MIN_RATE = 0.1
VTK_KEYS = ("lode_angle", "lode_angle_slide", "stress_ratio_mc_dp", "stress_ratio_mn_dp", "dissipation", "shear_band", "band_class")
BINS = 12


def slide_index(case, components) -> int:
    """Index (into the full component list, background first) of the analysed slide."""
    name = case.output.analysis_component
    if name is None:
        for k, c in enumerate(components):
            if case.materials[c].viscosity.get("model", "newtonian") != "newtonian":
                return k
        raise ValueError("output.analysis needs a granular material (none has a non-Newtonian viscosity)")
    return components.index(name)


class RunAnalysis:
    """Accumulates the granular analysis of one run; host-side state is JSON-able for restarts."""

    def __init__(self, model, geom, components, k_slide: int):
        self.model, self.geom, self.k = model, geom, k_slide
        self.name = components[k_slide]
        rheo = model.phys.viscosity_models[k_slide]
        g = model.grid
        vol = jnp.asarray(g.cell_volume) * geom.open_frac * g.full_volume_factor

        def fields(s):
            wall = model.wall_velocity(s.t)
            L = model.velocity_gradient(s.u, geom, wall)
            D = 0.5 * (L + jnp.swapaxes(L, -1, -2))
            a = model.full_fractions(s.alpha)[k_slide]
            mu = rheo.mu(D, model.effective_pressure(s.p)) if hasattr(rheo, "mu") else 0.0
            eta = model.viscosity(s.alpha, s.u, s.p, D=D, geom=geom)
            f = granular_fields(D, eta, a, mu)
            Ls = slide_velocity_gradient(g, model.sides, s.u, a, wall=wall)
            f["lode_angle_slide"] = granular_fields(0.5 * (Ls + jnp.swapaxes(Ls, -1, -2)), eta, a, mu)["lode_angle"]
            return f, a

        def accumulate(hist, s, dt):
            f, a = fields(s)
            _, e = dissipation_by_lode(f["lode_angle"], f["dissipation"], vol, a > 0.5, bins=BINS, dt=dt)
            return hist + e

        self._fields = jax.jit(fields)
        self._accumulate = jax.jit(accumulate)
        self.hist = jnp.zeros(BINS)
        self.edges = np.linspace(-30.0, 30.0, BINS + 1)
        self.extremes = {"stress_ratio_mc_dp": [None, None], "stress_ratio_mn_dp": [None, None]}

    def step(self, state, dt):
        """Add the energy dissipated in the step that produced ``state`` (rate at its end x dt)."""
        self.hist = self._accumulate(self.hist, state, jnp.asarray(dt))

    def output_fields(self, state) -> dict[str, np.ndarray]:
        f, _ = self._fields(state)
        f = {k: np.asarray(v) for k, v in f.items()}
        moving = f["D_norm"] > MIN_RATE
        for key, ext in self.extremes.items():
            if moving.any():
                lo, hi = float(f[key][moving].min()), float(f[key][moving].max())
                ext[0] = lo if ext[0] is None else min(ext[0], lo)
                ext[1] = hi if ext[1] is None else max(ext[1], hi)
        return {k: f[k] for k in VTK_KEYS}

    # --- restart ----------------------------------------------------------------------
    def to_meta(self) -> dict:
        return {"hist": np.asarray(self.hist).tolist(), "extremes": self.extremes}

    def load_meta(self, m: dict):
        self.hist = jnp.asarray(m["hist"])
        self.extremes = {k: list(v) for k, v in m["extremes"].items()}

    # --- final outputs ----------------------------------------------------------------
    def finish(self, state, out_dir: Path) -> dict:
        g = self.model.grid
        out = Path(out_dir) / "analysis"
        out.mkdir(parents=True, exist_ok=True)
        a = np.asarray(self.model.full_fractions(state.alpha)[self.k])
        open_frac = np.asarray(self.geom.open_frac)
        y_index = g.shape[1] // 2 if g.ndim == 3 else None
        prof = pile_profile(g.centers(0), g.nodes(g.ndim - 1), a, open_frac, y_index=y_index)
        write_profile_csv(out / "pile_profile.csv", prof)
        hist = np.asarray(self.hist)
        rows = ["lode_lo_deg,lode_hi_deg,energy_J"]
        rows += [f"{lo:.6g},{hi:.6g},{e:.17g}" for lo, hi, e in zip(self.edges[:-1], self.edges[1:], hist)]
        atomic_write_text(out / "dissipation_by_lode.csv", "\n".join(rows) + "\n")
        return {"component": self.name,
                "stress_ratio_mc_dp": {"min": self.extremes["stress_ratio_mc_dp"][0],
                                       "max": self.extremes["stress_ratio_mc_dp"][1]},
                "stress_ratio_mn_dp": {"min": self.extremes["stress_ratio_mn_dp"][0],
                                       "max": self.extremes["stress_ratio_mn_dp"][1]},
                "dissipation_by_lode": {"edges_deg": self.edges.tolist(), "energy_J": hist.tolist()}}
