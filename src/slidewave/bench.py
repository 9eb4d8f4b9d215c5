"""`slidewave bench`: the dam break at three resolutions, timed by phase.

For each grid: compile time of the whole step (apart from running), median wall time per step
over batches of steps from a moving state (t = 0.1 s, the collapse under way), the same for
the phases (advection = VOF + momentum, the predictor steps of granular cases, the final viscous
solve and the final pressure solve, from the predictor's state), the CG
iterations, and cell-steps per second. Medians over several batches, because these machines
are shared and noisy; the best batch of the whole step is reported beside the median, and the
share of CPU time stolen by the hypervisor during the timing (``host_steal_fraction``, Linux).
"""
from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

RESOLUTIONS = ((64, 32), (128, 64), (256, 128))
QUICK = ((64, 32), (128, 64))


def cpu_times(path: str | Path = "/proc/stat") -> tuple[int, ...] | None:
    """The machine's CPU time counters (user nice system idle iowait irq softirq steal), in
    clock ticks, from the first line of /proc/stat; None where there is no such file."""
    try:
        with open(path) as f:
            fields = f.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != "cpu" or len(fields) < 9:
        return None
    return tuple(int(x) for x in fields[1:9])


def steal_fraction(before, after) -> float | None:
    """Share of the CPU time between two ``cpu_times`` readings that the hypervisor gave to
    other guests (steal). A high value explains slow timings on a shared virtual machine; a low
    one does not rule out neighbours (shared caches and memory bandwidth do not show as steal:
    measured here, a 64x32 step at 2.9 ms with 0 % steal against 1.5 ms an hour earlier)."""
    if before is None or after is None:
        return None
    d = [b - a for a, b in zip(before, after)]
    total = sum(d)
    return d[7] / total if total > 0 else None


def _batch_times(fn, args, repeats: int, batch: int) -> list[float]:
    """Seconds per call, one value per batch of ``batch`` calls (after one warm-up call)."""
    out = fn(*args)
    jax.block_until_ready(out)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(batch):
            out = fn(*args)
        jax.block_until_ready(out)
        ts.append((time.perf_counter() - t0) / batch)
    return ts


def _median_time(fn, args, repeats: int, batch: int) -> float:
    return float(np.median(_batch_times(fn, args, repeats, batch)))


DAM_BREAK = ("domain.hi=[0.4,0.2]",)  # the standard bench: the example's tank, 0.2 m high (square cells)


def bench_case(cells, case_path: Path, warm_time: float = 0.1, repeats: int = 9, batch: int = 5,
               overrides: tuple[str, ...] = DAM_BREAK) -> dict:
    """Time one case (its own cell counts where ``cells`` is None) from the state at
    ``warm_time`` [s]; ``overrides`` are ``--set`` strings (the dam break's domain by default)."""
    from .io.case import load_case
    from .runner import build

    sets = ([f"domain.cells=[{','.join(str(int(n)) for n in cells)}]"] if cells is not None else []) + list(overrides)
    case = load_case(case_path, sets)
    cells = list(case.domain.cells)
    model, geom, s, _ = build(case)
    step = jax.jit(model.step)
    t0 = time.perf_counter()
    compiled = step.lower(s, geom, jnp.asarray(10.0)).compile()
    compile_s = time.perf_counter() - t0
    nsteps = 0
    while float(s.t) < warm_time:
        s, info = compiled(s, geom, jnp.asarray(warm_time))
        nsteps += 1
    # the step itself, from the moving state, without outputs
    # the median is the figure of record; the best batch says what the code does when the
    # shared host steals no time (on these machines a batch can take 2x the best)
    cpu0 = cpu_times()
    ts = _batch_times(lambda st: compiled(st, geom, jnp.asarray(10.0)), (s,), repeats, batch)
    steal = steal_fraction(cpu0, cpu_times())
    t_step, t_best = float(np.median(ts)), float(min(ts))
    s1, info = compiled(s, geom, jnp.asarray(10.0))
    # phases, each compiled on its own from the same state
    dt = info.dt
    adv = jax.jit(model.advect)
    alpha, u_star, rho_face = adv(s, s.u, geom, dt)
    u = model.apply_inlets(s.u, s.t + dt)
    # granular cases: the viscosity_passes predictors, and the final solves from their state
    pred = jax.jit(model.predict)
    u_rheo, p_rheo, u_pred, _, _ = pred(s, u, alpha, u_star, rho_face, geom, dt)
    s_fin = model.pressure_base(s, p_rheo)  # the state the final solves correct from, as in the step
    visc = jax.jit(model.viscous)
    u_visc, eta, vinfo, _ = visc(s_fin, u, alpha, u_star, rho_face, geom, dt, u_rheo, p_rheo, x0=u_pred)
    proj = jax.jit(model.project)
    t_adv = _median_time(adv, (s, s.u, geom, dt), repeats, batch)
    t_pred = _median_time(pred, (s, u, alpha, u_star, rho_face, geom, dt), repeats, batch) if model.passes else 0.0
    t_visc = _median_time(lambda *a: visc(*a, x0=u_pred), (s_fin, u, alpha, u_star, rho_face, geom, dt, u_rheo, p_rheo),
                          repeats, batch)
    t_proj = _median_time(proj, (s_fin, alpha, u_visc, rho_face, geom, dt), repeats, batch)
    n = model.grid.ncells
    return {
        "cells": list(cells), "ncells": n, "compile_s": compile_s, "step_s": t_step,
        "cell_steps_per_s": n / t_step, "step_best_s": t_best, "cell_steps_per_s_best": n / t_best,
        "advect_s": t_adv, "predictor_s": t_pred, "viscous_s": t_visc, "pressure_s": t_proj,
        "pressure_iterations": int(info.p_iter), "viscous_iterations": int(info.v_iter),
        "predictor_pressure_iterations": int(info.p_iter_pred), "predictor_viscous_iterations": int(info.v_iter_pred),
        "dt_s": float(info.dt), "warm_steps": nsteps,
        "host_steal_fraction": steal,  # during the whole-step timing; None off Linux
    }


def main(quick: bool = False, json_out: Path | None = None, case: Path | None = None,
         cells: tuple[int, ...] | None = None, warm_time: float = 0.1) -> list[dict]:
    """The dam break at three resolutions (two with ``quick``), or one ``case`` file at its own
    or the given ``cells``, each timed from its state at ``warm_time`` s."""
    from rich.console import Console
    from rich.table import Table

    from . import examples_dir

    console = Console()
    where = f"JAX {jax.__version__} on {jax.devices()[0].platform} ({platform.processor() or platform.machine()})"
    if case is None:
        console.print(f"slidewave bench: dam break (0.4 x 0.2 m), {where}")
        jobs = [(c, examples_dir() / "dam_break.toml", DAM_BREAK) for c in (QUICK if quick else RESOLUTIONS)]
        title = "dam break"
    else:
        console.print(f"slidewave bench: {case}, from t = {warm_time:g} s, {where}")
        jobs = [(cells, Path(case), ())]
        title = Path(case).stem
    rows = []
    for c, path, ov in jobs:
        r = bench_case(c, path, warm_time=warm_time, overrides=ov)
        rows.append(r)
        console.print(f"  {'x'.join(map(str, r['cells']))}: {r['cell_steps_per_s']:.3g} cell-steps/s")
    t = Table(title=f"{title}, median per step (best batch beside it)")
    predicted = any(r["predictor_s"] > 0 for r in rows)
    for col in ("cells", "cell-steps/s", "step ms", "best step ms", "advect ms") + (("predictor ms",) if predicted else ()) + (
            "viscous ms", "pressure ms", "CG it p/v") + (("predictor CG it p/v",) if predicted else ()) + ("compile s", "steal %"):
        t.add_column(col)
    for r in rows:
        pm = (f"{1e3 * r['predictor_s']:.2f}",) if predicted else ()
        pit = (f"{r['predictor_pressure_iterations']}/{r['predictor_viscous_iterations']}",) if predicted else ()
        t.add_row("x".join(map(str, r["cells"])), f"{r['cell_steps_per_s']:.3g}", f"{1e3 * r['step_s']:.2f}", f"{1e3 * r['step_best_s']:.2f}",
                  f"{1e3 * r['advect_s']:.2f}", *pm, f"{1e3 * r['viscous_s']:.2f}", f"{1e3 * r['pressure_s']:.2f}",
                  f"{r['pressure_iterations']}/{r['viscous_iterations']}", *pit, f"{r['compile_s']:.1f}",
                  "-" if r["host_steal_fraction"] is None else f"{100 * r['host_steal_fraction']:.0f}")
    console.print(t)
    stolen = [r["host_steal_fraction"] for r in rows if r["host_steal_fraction"] is not None]
    if stolen and max(stolen) > 0.05:
        console.print(f"[yellow]the host gave up to {100 * max(stolen):.0f} % of its CPU time to other guests during "
                      "the timings (steal %): these figures are lower than the code's[/yellow]")
    if json_out is not None:
        Path(json_out).write_text(json.dumps(rows, indent=2))
    return rows
