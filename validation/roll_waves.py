"""Roll waves: the long-wave instability of a layer flowing down an incline (examples/roll_waves.toml).

A layer h0 = 20 mm deep on a 35 deg plane (periodic along the slope, 20 depths long, air above),
started from its steady uniform profile with its depth perturbed in the longest wave the domain
holds, h = h0 (1 + eps cos(k x)), k h0 = 0.314. The wave's amplitude |A(t)| (Fourier mode 1 of
the column depths) grows or decays as exp(sigma t); it travels at c.

- Newtonian films (the check of the method): linear theory is exact (Orr-Sommerfeld with the free
  surface, ``analysis.film_stability.film_wave``): at this k h the threshold is R = U_s h / nu =
  2.443 and the wave speed 2.67 ... 2.80 u_mean. (The long-wave first term, R_c = (5/4)
  cot(theta) = 1.79 and c = 3 u_mean, holds only for k h -> 0; at k h = 0.314 its growth rates
  are off by up to a factor four.)
- mu(I), Table II.1 (the example's sand), with the grain size d setting the Froude number
  Fr = u_mean / sqrt(g cos(theta) h0) = (2/5) I_theta h0 / d: no exact threshold is known to this
  project; the depth-averaged equations give 2/3 (plug profile) or 0.894 (Bagnold profile's shape
  factor 5/4; ``whitham_froude``). As k -> 0 the wave speed tends to the kinematic one, (5/2) u_mean.

sigma is a least-squares fit of log |A| over t >= 0.5 s (after the start's adjustment) while
|A| < 5 % of h0; the threshold is where sigma, interpolated linearly between
the two runs around the sign change, is zero.

    .venv/bin/python validation/roll_waves.py [--only newtonian,mu_I] [--grid 2] [--values ...] [--report]

(``make validate`` runs the 200x32 series, about 10 minutes on one core; the page's 400x64 rows
came from ``--only newtonian --grid 2 --values 2.5e-3,3e-3,3.5e-3,4e-3``, 3 minutes a run.)

Each run's numbers go to validation/runs/roll_waves/*.json (``--report`` only rebuilds the page
from them); writes validation/roll_waves.md and roll_waves.png.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from slidewave import examples_dir
from slidewave.analysis.film_stability import film_wave, long_wave_growth_rate, surface_mode
from slidewave.analysis.incline import (bagnold_flux, bagnold_velocity, mode_amplitude, steady_inertial_number,
                                        whitham_froude)
from slidewave.io.atomic import atomic_write_text
from slidewave.io.case import load_case
from slidewave.runner import build

from marching import march

jax.config.update("jax_enable_x64", True)

HERE = Path(__file__).parent
RUNS = HERE / "runs" / "roll_waves"
EXAMPLE = examples_dir() / "roll_waves.toml"
TH = np.arctan(0.7)
G = 9.81
H0, EPS = 0.02, 0.02
MU_I = '{{model="mu_I", mu1=0.595, mu2=0.895, I0=0.25, d={d}, rho_s=1430.0, nu_min=1e-7, nu_max=1.0}}'
# the runs: (material, parameter): Newtonian nu (m^2/s), mu(I) grain size d (m)
SERIES = {"newtonian": (2.5e-3, 3.0e-3, 3.5e-3, 4.0e-3, 5.0e-3), "mu_I": (2.0e-3, 1.5e-3, 1.2e-3, 1.0e-3)}
T_END = {"newtonian": 3.0, "mu_I": 4.0}
A_FIT = 0.05  # and ends where |A| reaches 5 % of h0 (past it the growth slows: the wave is nonlinear)
T_FIT = 0.5  # s: the fit starts after the start's adjustment (viscous time h0^2 / nu < 0.2 s here)


def _case(material: str, value: float, t_end: float, grid: int):
    visc = f'{{model="newtonian", nu={value}}}' if material == "newtonian" else MU_I.format(d=value)
    ov = [f"materials.sand.viscosity={visc}", f"time.end={t_end}", f"output.every={t_end}",
          f"domain.cells=[{200 * grid},{32 * grid}]"]
    return load_case(EXAMPLE, ov)


class Layer:
    """The steady uniform layer: speed u(z, h) (m/s) of a layer h deep, its mean speed and Fr."""

    def __init__(self, model, material: str, value: float):
        gn, gs = G * np.cos(TH), G * np.sin(TH)
        if material == "newtonian":
            self.u = lambda z, h: gs / value * (h * np.clip(z, 0, h) - np.clip(z, 0, h) ** 2 / 2)
            self.u_mean = gs * H0 ** 2 / (3 * value)
            self.R = 1.5 * self.u_mean * H0 / value  # surface speed x depth / nu
            self.c_theory = lambda k: film_wave(k, H0, value, G, TH)[1]
            self.sigma_theory = lambda k: film_wave(k, H0, value, G, TH)[0]
            self.sigma_long_wave = lambda k: long_wave_growth_rate(k, H0, value, G, TH)
        else:
            fr = next(m for m in model.phys.viscosity_models if m is not None).friction
            I = steady_inertial_number(fr, np.tan(TH))
            self.u = lambda z, h: bagnold_velocity(z, h, I, fr.d, gn)
            self.u_mean = bagnold_flux(H0, I, fr.d, gn) / H0
            self.R = None
            self.c_theory = lambda k: 2.5 * self.u_mean  # the kinematic wave's, k -> 0
            self.sigma_theory = self.sigma_long_wave = lambda k: None
        self.Fr = self.u_mean / np.sqrt(gn * H0)


def _start(model, geom, s, sand: int, layer: Layer):
    """Perturbed depth, each column filled to its mean depth; the layer's profile for the local
    depth on the x faces (the air above at the surface speed), made divergence-free."""
    g = model.grid
    L, k = g.hi[0] - g.lo[0], 2 * np.pi / (g.hi[0] - g.lo[0])
    xc, xn, zc, dz = g.centers(0), g.nodes(0), g.centers(1), g.dx[1]
    # mean of h0 (1 + eps cos(k x)) over each column
    xl, xr = xc - g.dx[0] / 2, xc + g.dx[0] / 2
    h_col = H0 * (1 + EPS * (np.sin(k * xr) - np.sin(k * xl)) / (k * g.dx[0]))
    a = np.clip((h_col[:, None] - (zc[None, :] - dz / 2)) / dz, 0.0, 1.0)
    alpha = np.asarray(s.alpha).copy()
    alpha[sand] = a
    h_node = H0 * (1 + EPS * np.cos(k * xn))
    ux = layer.u(zc[None, :], h_node[:, None])
    s = s._replace(alpha=jnp.asarray(alpha), u=(jnp.asarray(ux), jnp.zeros_like(s.u[1])))
    s = s._replace(u=jax.jit(model.initial_velocity)(s, geom))
    return s._replace(p=jax.jit(model.initial_pressure)(s, geom)), L, k


def growth(t, amp, t_from: float, amp_max: float):
    """Least-squares slope of log amp over t >= t_from while amp < amp_max (1/s), and the window."""
    t, amp = np.asarray(t), np.asarray(amp)
    sel = t >= t_from
    big = np.nonzero(sel & (amp >= amp_max))[0]
    if big.size:
        sel &= np.arange(t.size) < big[0]
    if sel.sum() < 10:
        return float("nan"), (float("nan"), float("nan"))
    return float(np.polyfit(t[sel], np.log(amp[sel]), 1)[0]), (float(t[sel][0]), float(t[sel][-1]))


def run(material: str, value: float, grid: int = 1, t_end: float | None = None, save: bool = True) -> dict:
    t_end = T_END[material] if t_end is None else t_end
    case = _case(material, value, t_end, grid)
    model, geom, s, comps = build(case)
    sand = comps.index("sand") - 1
    layer = Layer(model, material, value)
    s, L, k = _start(model, geom, s, sand, layer)
    dz = model.grid.dx[1]
    depth = jax.jit(lambda a: jnp.sum(a[sand], axis=1) * dz)
    ts, amps, phases = [], [], []

    def record(s):  # the wave's amplitude and phase; stop past 20 % of h0 (nonlinear: no more to fit)
        A = mode_amplitude(np.asarray(depth(s.alpha)), L)
        ts.append(float(s.t)), amps.append(abs(A)), phases.append(np.angle(A))
        return amps[-1] > 0.2 * H0 and ts[-1] > T_FIT

    record(s)
    vol0 = float(np.asarray(depth(s.alpha)).sum())
    s, infos, compile_s, wall, failed = march(model, geom, s, t_end, record)
    ts, amps = np.asarray(ts), np.asarray(amps)
    sigma, window = growth(ts, amps, T_FIT, A_FIT * H0)
    ph = np.unwrap(np.asarray(phases))
    sel = (ts >= window[0]) & (ts <= window[1])
    c = float(-np.polyfit(ts[sel], ph[sel], 1)[0] / k) if sel.sum() >= 10 else float("nan")
    out = dict(material=material, value=value, grid=grid, cells=list(model.grid.shape), t_end=t_end,
               steps=len(infos), wall_s=wall, compile_s=compile_s, Fr=layer.Fr, R=layer.R, u_mean=layer.u_mean,
               kh=k * H0, sigma=sigma, window=window, sigma_theory=layer.sigma_theory(k),
               sigma_long_wave=layer.sigma_long_wave(k),
               c=c, c_over_u=c / layer.u_mean, c_theory_over_u=layer.c_theory(k) / layer.u_mean,
               amp0=float(amps[0]), amp_end=float(amps[-1]), amp_max=float(amps.max()),
               volume_change=float(np.asarray(depth(s.alpha)).sum()) / vol0 - 1, failed=failed,
               v_ok=all(bool(i.v_ok) for i in infos), p_ok=all(bool(i.p_ok) for i in infos),
               series=[ts[::10].tolist(), amps[::10].tolist()])
    print(f"{material} {value:g} grid {grid}: " + ", ".join(
        f"{k_} {v:.4g}" if isinstance(v, float) else f"{k_} {v}" for k_, v in out.items() if k_ != "series"),
        flush=True)
    if save:
        RUNS.mkdir(parents=True, exist_ok=True)
        atomic_write_text(RUNS / f"{material}_{value:g}_g{grid}.json", json.dumps(out, indent=1))
    return out


def threshold(results: list[dict], key: str, sigma: str = "sigma"):
    """The control value (``key``: "R" or "Fr") where ``sigma`` (the runs' or the theory's at the
    runs' values) crosses zero, linear between the runs beside the sign change; None without one."""
    rs = sorted((r for r in results if r[sigma] is not None and np.isfinite(r[sigma])), key=lambda r: r[key])
    for a, b in zip(rs, rs[1:]):
        if a[sigma] < 0 <= b[sigma]:
            return a[key] + (b[key] - a[key]) * (-a[sigma]) / (b[sigma] - a[sigma])
    return None


def report(results: list[dict]):
    from scipy.optimize import brentq
    kh = 2 * np.pi / 0.4 * H0
    rc = brentq(lambda R: surface_mode(kh, R, 1 / np.tan(TH)).imag, 1.0, 5.0, xtol=1e-10)
    lines = ["# Roll waves: the long-wave instability of a layer down an incline", "",
             "Generated by `validation/roll_waves.py` (`examples/roll_waves.toml`: h0 = 20 mm, 35 deg, periodic",
             f"over 20 h0, air above; start: the steady profile with the depth perturbed by {EPS:.0%} in the",
             "longest wave, k h0 = 0.314). sigma: growth rate of the wave's amplitude (a fit of log |A| over the",
             "window, where |A| < 5 % of h0); c: its speed; u_mean: the steady layer's mean speed. Linear theory:",
             "the Newtonian film's Orr-Sommerfeld surface mode at this k (`analysis.film_stability`); long-wave",
             "term: its first term in k h; the mu(I) wave speed's theory is the kinematic wave's, 2.5 u_mean.",
             "The fits started later (from 1, 1.5, 2 s, on every 10th step) show how much the start's transient",
             "still weighs: the mu(I) layers carry an oscillation of about 0.6 s from their start to about 2 s.", ""]
    for material, key, title in (("newtonian", "R", "Newtonian film (nu in m^2/s)"),
                                 ("mu_I", "Fr", "mu(I), Table II.1 (grain size d in m)")):
        rs = sorted((r for r in results if r["material"] == material), key=lambda r: (r["grid"], r[key]))
        if not rs:
            continue
        lines += [f"## {title}", "",
                  "| value | cells | Fr | R = U_s h / nu | sigma (1/s) | linear theory | long-wave term | window (s) | sigma from 1 / 1.5 / 2 s | c / u_mean | theory | |A| 0 -> end (mm) | steps | wall s |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rs:
            th = "" if r["sigma_theory"] is None else f"{r['sigma_theory']:+.3f}"
            lw = "" if r.get("sigma_long_wave") is None else f"{r['sigma_long_wave']:+.3f}"
            R = "" if r["R"] is None else f"{r['R']:.3f}"
            t, a = (np.asarray(x) for x in r["series"])  # (every 10th step)
            later = " / ".join(f"{x:+.3f}" if np.isfinite(x) else "-"
                               for x in (growth(t, a, t0, A_FIT * H0)[0] for t0 in (1.0, 1.5, 2.0)))
            lines.append(f"| {r['value']:g} | {r['cells'][0]}x{r['cells'][1]} | {r['Fr']:.3f} | {R} | {r['sigma']:+.3f} | {th} | {lw} "
                         f"| {r['window'][0]:.2f}-{r['window'][1]:.2f} | {later} | {r['c_over_u']:.3f} | {r['c_theory_over_u']:.2f} "
                         f"| {1e3 * r['amp0']:.3f} -> {1e3 * r['amp_end']:.3f} | {r['steps']} | {r['wall_s']:.0f} |")
        lines.append("")
        for grid in sorted({r["grid"] for r in rs}):
            base = [r for r in rs if r["grid"] == grid]
            cells = f"{base[0]['cells'][0]}x{base[0]['cells'][1]}"
            th = threshold(base, key)
            if th is None:
                lines.append(f"No sign change of sigma among the {cells} runs.")
            elif material == "newtonian":
                th_lin = threshold(base, key, "sigma_theory")
                lines.append(f"Threshold ({cells}): R_c = {th:.3f} against the exact {rc:.3f} at this k h "
                             f"({100 * (th / rc - 1):+.1f} %; the same linear interpolation of the exact sigma at these "
                             f"runs' R gives {th_lin:.3f}; the long-wave limit's {1.25 / np.tan(TH):.3f} holds for k h -> 0).")
            else:
                lines.append(f"Threshold ({cells}): Fr_c = {th:.3f}; no exact value is known to this project at this k h. "
                             f"Depth-averaged long-wave estimates: {whitham_froude(1.5):.3f} (plug profile), "
                             f"{whitham_froude(1.5, 1.25):.3f} (Bagnold profile's shape factor 5/4).")
            lines.append("")
        vc = max(abs(r["volume_change"]) for r in rs)
        lines += [f"Largest relative change of the layer's volume over a run: {vc:.1e}.", ""]
    atomic_write_text(HERE / "roll_waves.md", "\n".join(lines) + "\n")
    _plot(results)


def _plot(results):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, material, key in ((axes[0], "newtonian", "R"), (axes[1], "mu_I", "Fr")):
        for r in sorted((r for r in results if r["material"] == material and r["grid"] == 1), key=lambda r: r[key]):
            t, a = r["series"]
            ax.semilogy(t, np.asarray(a) / H0, label=f"{key} = {r[key]:.2f}")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("|A| / h0")
        ax.set_title("Newtonian film" if material == "newtonian" else "mu(I), Table II.1")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "roll_waves.png", dpi=110)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="newtonian,mu_I")
    ap.add_argument("--grid", type=int, default=1, help="refinement of the example's 200x32 cells")
    ap.add_argument("--values", default="", help="comma-separated nu or d values instead of the series")
    ap.add_argument("--report", action="store_true", help="only rebuild the page from the saved runs")
    args = ap.parse_args()
    if not args.report:
        for material in args.only.split(","):
            values = [float(v) for v in args.values.split(",")] if args.values else SERIES[material]
            for v in values:
                run(material, v, args.grid)
    report([json.loads(p.read_text()) for p in sorted(RUNS.glob("*.json"))])


if __name__ == "__main__":
    main()
