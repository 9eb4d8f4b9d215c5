"""Bagnold layer on a cut-cell wall at 35 deg to the grid (examples/oblique_bagnold.toml).

The steady mu(I) layer of incline_bagnold.toml, turned so that the wall, the shear and the free
surface all cross the cells obliquely (the wall an embedded boundary). Three materials on the same
wall and grids (dx = 2.5, 1.25, 0.625 mm: 8, 16, 32 cells across the 20 mm layer):
- Barker & Gray's regularised mu(I) (mu_inf = 0.3; well-posed), the example as shipped;
- Table II.1's plain mu(I) (nowhere well-posed, Barker et al. 2015), same d;
- a Newtonian film (nu = 4e-3 m^2/s, about the same speeds), the control: the half-Poiseuille
  profile u = g sin(theta) (h z - z^2 / 2) / nu.
Each run starts from its analytic profile in the sand (air at rest) and runs 3 s, about 30 times
the layer's viscous time; the change of the flow rate over the last 0.5 s is reported. On the
coarsest grid the granular runs also start from rest (10 s, as `slidewave run` would).

Measured: flow rate per unit width through the vertical sections (the mean over the columns)
against the analytic one; the tangential speed in full sand cells against the profile at their
centres' distance from the wall (largest error, as a fraction of the surface speed); the pressure
at mid-depth (0.25 h < z < 0.75 h) against the lithostatic rho g cos(theta) (h - z).

    .venv/bin/python validation/oblique_bagnold.py [--quick] [--only mu_I_regularised,mu_I,newtonian] [--report]

Each run's numbers go to validation/runs/oblique_bagnold/*.json (``--report`` only rebuilds the
page from them); writes validation/oblique_bagnold.md and oblique_bagnold.png.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from slidewave import examples_dir
from slidewave.analysis.incline import (bagnold_flux, bagnold_velocity, oblique_layer, steady_inertial_number,
                                        wall_distance)
from slidewave.io.atomic import atomic_write_text
from slidewave.io.case import load_case
from slidewave.runner import build

from marching import march

jax.config.update("jax_enable_x64", True)

HERE = Path(__file__).parent
RUNS = HERE / "runs" / "oblique_bagnold"
EXAMPLE = examples_dir() / "oblique_bagnold.toml"
# the example's wall: y = SLOPE x + WALL_B (mod LY), the top of its solid bands
SLOPE, WALL_B, LY = 0.7, 0.0273, 0.07
TH = np.arctan(SLOPE)
G = 9.81
NU_FILM = 4e-3
# the sand's viscosity (None: as shipped) and further overrides
RHEOLOGIES = {
    "mu_I_regularised": (None, ()),
    "mu_I": ('{model="mu_I", mu1=0.595, mu2=0.895, I0=0.25, d=2.5e-3, rho_s=1430.0, nu_min=1e-7, nu_max=1.0}', ()),
    "newtonian": (f'{{model="newtonian", nu={NU_FILM}}}', ()),
    # sensitivity: the cut cells' rheology pressure at their centres, not extrapolated to the wall
    "mu_I_regularised_cell": (None, ('physics.basal_pressure="cell"',)),
}
LABEL = {"mu_I_regularised": "regularised mu(I), mu_inf 0.3", "mu_I": "mu(I), Table II.1",
         "newtonian": f"Newtonian, nu {NU_FILM:g}",
         "mu_I_regularised_cell": "regularised mu(I), basal_pressure cell"}


def _case(rheo: str, nx: int, t_end: float):
    ov = [f"domain.cells=[{nx},{nx * 7 // 10}]", f"time.end={t_end}", f"output.every={t_end}"]
    visc, extra = RHEOLOGIES[rheo]
    if visc:
        ov.append(f"materials.sand.viscosity={visc}")
    return load_case(EXAMPLE, ov + list(extra))


class Exact:
    """The analytic layer: speed along the slope u(z) (m/s), flow rate (m^2/s) and pressure."""

    def __init__(self, model, rheo: str, h: float):
        self.h, self.rho = h, model.phys.rho[1]
        gn = G * np.cos(TH)
        if rheo == "newtonian":
            gs = G * np.sin(TH)
            self.u = lambda z: np.where(z < h, gs / NU_FILM * (h * np.clip(z, 0, h) - np.clip(z, 0, h) ** 2 / 2), 0.0)
            self.flux = gs * h ** 3 / (3 * NU_FILM)
            self.I = None
        else:
            fr = model.phys.viscosity_models[1].friction
            self.I = steady_inertial_number(fr, SLOPE)
            self.u = lambda z: np.where(z < h, bagnold_velocity(z, h, self.I, fr.d, gn), 0.0)
            self.flux = bagnold_flux(h, self.I, fr.d, gn)
        self.u_s = float(self.u(np.asarray(h * (1 - 1e-12))))
        self.p = lambda z: self.rho * gn * np.clip(h - z, 0, None)


def _faces_velocity(g, geom, exact):
    """The analytic speed along the slope on the faces (down the slope: -(cos, sin))."""
    u = []
    for d, comp in ((0, -np.cos(TH)), (1, -np.sin(TH))):
        x = g.nodes(0) if d == 0 else g.centers(0)
        y = g.nodes(1) if d == 1 else g.centers(1)
        X, Y = np.meshgrid(x, y, indexing="ij")
        u.append(jnp.asarray(comp * exact.u(wall_distance(X, Y, SLOPE, WALL_B, LY)) * (np.asarray(geom.face_frac[d]) > 0)))
    return tuple(u)


def measure(model, geom, s, exact):
    L = oblique_layer(model.grid, geom, s, SLOPE, WALL_B, LY, exact.u, exact.p, component=0)
    z, full, err = L["z"], L["full"], L["u_error"] / exact.u_s
    mid = full & (z > 0.25 * exact.h) & (z < 0.75 * exact.h)
    dev = L["p_error"][mid]
    p_minus = np.asarray(s.p) - exact.p(z)
    col = [np.mean(p_minus[i][mid[i]]) for i in range(model.grid.shape[0]) if mid[i].any()]
    a = np.asarray(s.alpha[0])
    tenths = [(lo, full & (z >= lo) & (z < lo + 0.1 * exact.h)) for lo in exact.h * np.arange(0, 1, 0.1)]
    return dict(flux_err=L["flux"] / exact.flux - 1, flux=L["flux"], profile_err=float(np.nanmax(np.abs(err))),
                err_by_depth=[[float(lo), float(err[sel].mean())] for lo, sel in tenths if sel.any()],
                p_dev_max=float(np.abs(dev).max()), p_dev_rms=float(np.sqrt(np.mean(dev ** 2))),
                p_column_ptp=float(np.ptp(col)), alpha_range=[float(a.min()), float(a.max())])


def run(rheo: str, nx: int, start: str = "analytic", t_end: float = 3.0, save: bool = True, late: float = 0.5) -> dict:
    """One run's numbers; ``steady``: the flow rate's relative change over the last ``late`` s;
    ``save``: its final pressure and sand fraction to RUNS for the plot."""
    case = _case(rheo, nx, t_end)
    model, geom, s, _ = build(case)
    g = model.grid
    vol = float((np.asarray(s.alpha[0]) * np.asarray(geom.open_frac)).sum() * g.dx[0] * g.dx[1])
    h = vol * np.cos(TH) / (g.hi[0] - g.lo[0])  # the layer's depth from its volume (rounding in the file)
    exact = Exact(model, rheo, h)
    if start == "analytic":
        s = s._replace(u=_faces_velocity(g, geom, exact))
        s = s._replace(u=model.initial_velocity(s, geom))
    late_flux = []

    def after(s):  # the flow rate once, ``late`` s before the end
        if not late_flux and float(s.t) >= t_end - late:
            late_flux.append(measure(model, geom, s, exact)["flux"])

    s, infos, compile_s, wall, failed = march(model, geom, s, t_end, after)
    q_late = late_flux[0] if late_flux else None
    out = dict(rheology=rheo, nx=nx, ny=g.shape[1], across=exact.h / g.dx[1], start=start, t_end=t_end,
               steps=len(infos), wall_s=wall, compile_s=compile_s, h=exact.h, I_theta=exact.I, u_s=exact.u_s,
               flux_exact=exact.flux, v_ok=all(bool(i.v_ok) for i in infos),
               p_ok=all(bool(i.p_ok) for i in infos), failed=failed,
               v_iter=float(np.mean([i.v_iter for i in infos])), p_iter=float(np.mean([i.p_iter for i in infos])))
    if failed is None:
        m = measure(model, geom, s, exact)
        out.update(m, steady=abs(m["flux"] / q_late - 1))
    if failed is None and save:
        X, Y = np.meshgrid(g.centers(0), g.centers(1), indexing="ij")
        np.savez_compressed(RUNS / f"{rheo}_{nx}_{start}.npz", p=np.asarray(s.p), a=np.asarray(s.alpha[0]),
                            z=wall_distance(X, Y, SLOPE, WALL_B, LY), x=X, open=np.asarray(geom.open_frac))
    print(f"{rheo} {nx} {start}: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                             for k, v in out.items() if k != "err_by_depth"), flush=True)
    return out


def _pct(x):
    return f"{100 * x:+.2f} %"


def report(results: list[dict]):
    key = {(r["rheology"], r["nx"], r["start"]): r for r in results}
    lines = ["# Bagnold layer on a cut-cell wall at 35° to the grid", "",
             "Generated by `validation/oblique_bagnold.py` from `examples/oblique_bagnold.toml`: a 20 mm layer on an",
             "embedded wall y = 0.7 x + b, doubly periodic, gravity vertical, air above (nu 1e-3 m²/s),",
             "`pressure_reference` in the air. Flow rate: through the vertical sections, against the analytic one;",
             "profile: the largest error of the speed along the slope in full sand cells, as a fraction of the surface",
             "speed; pressure: p / (rho g cos θ (h − z)) − 1 in full cells at mid-depth (0.25 h < z < 0.75 h), its largest",
             "value and the spread of the columns' mean p − p_exact along the slope. `analytic`: started from the",
             "analytic profile, 3 s; `rest`: from rest, 10 s. Steady: the flow rate's change over the last 0.5 s.",
             "Wall times: one process per core of a 2-core VM, the other core busy (not a benchmark).", "",
             "| material | grid | cells across h | start | steps | wall s | compile s | flow rate | profile | p mid-depth max | p columns spread | steady |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for rheo in RHEOLOGIES:
        for r in sorted((r for r in results if r["rheology"] == rheo), key=lambda r: (r["start"] != "analytic", r["nx"])):
            grid = f"{r['nx']}x{r['ny']}"
            if r.get("failed"):
                lines.append(f"| {LABEL[rheo]} | {grid} | {r['across']:.0f} | {r['start']} | {r['steps']} | "
                             f"{r['wall_s']:.0f} | {r['compile_s']:.0f} | {r['failed']} | | | | |")
                continue
            lines.append(f"| {LABEL[rheo]} | {grid} | {r['across']:.0f} | {r['start']} | {r['steps']} | {r['wall_s']:.0f} | "
                         f"{r['compile_s']:.0f} | {_pct(r['flux_err'])} | {100 * r['profile_err']:.2f} % | "
                         f"{100 * r['p_dev_max']:.2f} % | {r['p_column_ptp']:.2f} Pa | {r['steady']:.1e} |")
    lines.append("")
    for rheo in RHEOLOGIES:
        rs = sorted((r for r in results if r["rheology"] == rheo and r["start"] == "analytic" and not r.get("failed")),
                    key=lambda r: r["nx"])
        if len(rs) < 2:
            continue
        errs = [abs(r["flux_err"]) for r in rs]
        orders = [np.log(e0 / e1) / np.log(r1["nx"] / r0["nx"]) for (e0, r0), (e1, r1) in
                  zip(zip(errs, rs), zip(errs[1:], rs[1:]))]
        pdev = ", ".join(f"{100 * r['p_dev_max']:.2f} %" for r in rs)
        prof = ", ".join(f"{100 * r['profile_err']:.2f} %" for r in rs)
        trend = "falls" if all(b < a for a, b in zip(errs, errs[1:])) else (
            "grows" if all(b > a for a, b in zip(errs, errs[1:])) else "does not fall steadily")
        lines.append(f"- {LABEL[rheo]}: |flow-rate error| {', '.join(f'{100 * e:.2f} %' for e in errs)} on "
                     f"{', '.join(str(r['nx']) for r in rs)} cells along x: it {trend} with the grid "
                     f"(observed orders {', '.join(f'{o:.2f}' for o in orders)}); largest profile error {prof}; largest "
                     f"pressure deviation at mid-depth {pdev}.")
    lines += ["", "The depth profile of the error (mean over full cells in tenths of h from the wall, as a fraction of "
                  "the surface speed):", ""]
    for rheo in RHEOLOGIES:
        rs = sorted((r for r in results if r["rheology"] == rheo and r["start"] == "analytic" and not r.get("failed")),
                    key=lambda r: r["nx"])
        for r in rs:
            lines.append(f"- {LABEL[rheo]}, {r['nx']}x{r['ny']}: " + " ".join(
                f"{100 * e:+.2f}" for _, e in r["err_by_depth"]) + " %")
    lines += ["", "The regularised layer's error is a speed deficit that builds up over the lowest tenths of the",
              "layer, at the wall's cut cells and their neighbours, and falls at about first order. By default the",
              "cut cells' wall drag takes their rheology pressure extrapolated to the wall's plane and their bulk",
              "viscosity their own (until late 2026-12-22 both took the extrapolated one: profile error 5.98 / 2.59 /",
              "1.36 % on these grids). `basal_pressure = \"cell\"` (the cells' own pressure for the drag too) gives",
              "about the same errors and the same order; its small flow-rate error on the coarsest grid is a deficit",
              "at the wall and an excess at the surface cancelling."]
    lines += ["", "Why plain mu(I) is run at all: Table II.1's parameters (mu1 0.595, mu2 0.895, I0 0.25) leave mu(I)",
              "ill-posed at every inertial number (Barker et al. 2015: C > 0 everywhere; a well-posed range needs the",
              "high-I term mu_inf ≥ 0.2175, `rheology.friction.barker_gray_min_mu_inf`). Where the wall and the shear",
              "lie along the grid (`incline_bagnold.toml`) the same law matches the analytic profile to 0.74 %; on",
              "this wall the discrete layer's pressure, which the viscosity is proportional to, departs from the",
              "lithostatic more the finer the grid, as a law without a well-posed range lets it. Barker & Gray's regularised law is",
              "well-posed (C < 0 on its low-I branch for alpha < 2 and on the extended curve above I_1^N), and on",
              "the same wall and grids it converges.", "",
              "Measured apart (`slidewave run examples/incline_bagnold.toml --set domain.cells=[40,40]`, the wall",
              "along the grid with 40 cells along the slope too, d = 2.5 mm, 10 s): plain mu(I) 0.71 %, the regularised",
              "law 0.54 % of the surface speed, both steady and uniform (|u_z| < 1e-9 m/s); plain mu(I) at d = 1 mm",
              "0.73 % (since 2026-12-22: the open top's normal velocity is advected). On a grid-aligned wall the",
              "discrete uniform layer is an equilibrium and what perturbs it decays (under air on 40 x 48 cells: u_z up",
              "to 8e-5 m/s at 0.8 s, 1e-9 m/s by 4 s); on this wall the cut cells and the",
              "staircase surface perturb it everywhere, and the ill-posed law's error grows with the grid. That",
              "ill-posedness is what amplifies it is the reading all these runs agree with, not a proof."]
    atomic_write_text(HERE / "oblique_bagnold.md", "\n".join(lines) + "\n")
    _plot(results)


def _plot(results):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for rheo, ls in (("mu_I_regularised", "-"), ("mu_I", "--"), ("newtonian", ":")):
        for r in sorted((r for r in results if r["rheology"] == rheo and r["start"] == "analytic"
                         and not r.get("failed")), key=lambda r: r["nx"]):
            zz = np.array(r["err_by_depth"])
            axes[0].plot(100 * zz[:, 1], (zz[:, 0] + 0.05 * r["h"]) / r["h"], ls, marker="o", ms=3,
                         label=f"{LABEL[rheo]}, {r['nx']}x{r['ny']}")
    axes[0].set_xlabel("(u - u_exact) / u_surface (%)")
    axes[0].set_ylabel("z / h (distance from the wall)")
    axes[0].axvline(0, color="k", lw=0.5)
    axes[0].legend(fontsize=7)
    axes[0].set_title("error of the speed along the slope")
    finest = {}
    for r in results:
        if r["start"] == "analytic" and not r.get("failed") and r["rheology"] in ("mu_I", "mu_I_regularised"):
            if r["nx"] >= finest.get(r["rheology"], {"nx": 0})["nx"]:
                finest[r["rheology"]] = r
    for rheo, r in finest.items():
        f = RUNS / f"{rheo}_{r['nx']}_analytic.npz"
        if not f.exists():
            continue
        d = np.load(f)
        full = (d["a"] > 0.999) & (d["open"] == 1.0)
        mid = full & (d["z"] > 0.45 * r["h"]) & (d["z"] < 0.55 * r["h"])
        pex = 1430.0 * G * np.cos(TH) * (r["h"] - d["z"][mid])
        s = (d["x"][mid] / np.cos(TH))  # position along the slope (m), up to a constant
        axes[1].plot(s, 100 * (d["p"][mid] / pex - 1), ".", ms=3, label=f"{LABEL[rheo]}, {r['nx']}x{r['ny']}")
    axes[1].set_xlabel("x / cos θ (m)")
    axes[1].set_ylabel("p / p_exact - 1 at z = 0.45 ... 0.55 h (%)")
    axes[1].legend(fontsize=7)
    axes[1].set_title("pressure at mid-depth along the slope")
    fig.tight_layout()
    fig.savefig(HERE / "oblique_bagnold.png", dpi=110)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="8 and 16 cells across only")
    ap.add_argument("--only", default=",".join(RHEOLOGIES))
    ap.add_argument("--report", action="store_true", help="rebuild the page from the stored runs")
    a = ap.parse_args()
    RUNS.mkdir(parents=True, exist_ok=True)
    if not a.report:
        grids = (40, 80) if a.quick else (40, 80, 160)
        for rheo in a.only.split(","):
            two = rheo in ("newtonian", "mu_I_regularised_cell")  # the control and the sensitivity
            plan = [(n, "analytic", 3.0) for n in (grids[:2] if two else grids)]
            if not two:
                plan.append((40, "rest", 10.0))
            for n, start, t_end in plan:
                r = run(rheo, n, start, t_end)
                atomic_write_text(RUNS / f"{rheo}_{n}_{start}.json", json.dumps(r, indent=1))
    results = [json.loads(f.read_text()) for f in sorted(RUNS.glob("*.json"))]
    report(results)


if __name__ == "__main__":
    main()
