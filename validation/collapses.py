"""Granular collapses of Papers I and II: the three yield criteria on the cylinder (a = 1/2, 2) and
ring collapses (Figs. I.6-I.17), and the grid, time-step, nu_max and base-friction sensitivity
and the run time of the subaerial collapse C4 (Figs. II.16-II.21, sec. II.3.1).

    .venv/bin/python validation/collapses.py [--quick] [--only NAME[,NAME]] [--out DIR] [--force]
                                             [--set KEY=VALUE ...] [--md FILE]

NAME: edge_means criteria_a05 criteria_a2 criteria_ring shape_measures dissipation shear_bands grid_c4 grid_a05
timestep viscosity_passes thesis_mode pressure_modes nu_max smooth_base friction_models c4_timing c4_pressure
runout_scaling lode_strain_rate regularised_mu_i wall_normal_stress reproducibility (shape_measures / dissipation /
shear_bands reuse the criteria runs; the list is EXPERIMENTS below).
Writes validation/collapses.md (every measured number and one PASS / FAIL / INFO line per claim)
and validation/collapses_*.png. Runs go to DIR/<name> (default validation/runs/collapses); a run
whose summary.json says "completed" for the same case.toml is reused unless --force. Two
processes may share DIR (one per core, pinned, with different --only lists): a run is made under a
lock file and the other process waits for it. Measured 2026-12-17: the 42 C4 runs with a Coulomb
base, redone for physics.wall_normal_stress, took 52 min wall in two such processes.

Cost (estimated from trial runs of 0.05-0.1 s and the thesis_mode --quick run on 2 otherwise
idle cores): a step costs ~7 ms at 48x20-80x32, ~20 ms at 120x48, 96x72 and 144x48, ~45 ms at
C4 144x56; a compile 3 s with a warm JAX cache, 10-40 s cold. --quick has 22 distinct runs:
~9000 steps (~2.5 min) plus the 48000 steps of thesis_mode's viscous CFL runs (`--quick --only
thesis_mode` took 5.3 min), ~2 min of output and set-up and 1-10 min of compiling:
about 11-20 min in all. With other work on the same 2 cores the
per-step cost rose 5-50x (C4 48x20: 60-550 ms/step against two busy loops, with or without
single-threaded XLA), so time it on a quiet machine. The full mode has not been run from an
empty cache in one go; its runs were made over several sessions and it is several core-hours:
the C4 Coulomb runs alone 52 min wall on two cores (above), the 384x160 C4 runs ~8 min each, the
560x224 a05 runs (grid_a05_finer, and criteria at that grid in a05_shape_checks) 915 / 1526 /
1576 s for DP / MC / MN on one core each (2026-12-18), the 576x224 C4 run (grid_c4_finest) 1846 s
on one core with the other busy. In --quick, C4 in thesis_mode ends at
QUICK_C4_THESIS_END = 0.5 s instead of 0.8 s (viscous_cfl = 1 needs dt ~ 2.6e-5 s there).
"""
from __future__ import annotations

import argparse
import json
import os
import time
import traceback
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from slidewave import cases as thesis_cases
from slidewave import examples_dir
from slidewave.analysis.granular import pressure_roughness, slip_line_cells
from slidewave.analysis.profile import (film_free_difference, front_at_thickness, on_ref_columns, pile_profile,
                                        read_profile_csv, runout_and_height, shape_difference)
from slidewave.io.atomic import atomic_write_text
from slidewave.io.case import Physics, Time, load_case
from slidewave.io.vtk import read_pvd, read_vtr
from slidewave.models.two_component import edge_mean
from slidewave.rheology.friction import barker_gray_C, barker_gray_min_mu_inf, mu_I
from slidewave.rheology.registry import make_viscosity
from slidewave.runner import has_coulomb_wall, run_case

HERE = Path(__file__).parent
# key: (example file stem, h0 [m]) from the case registry
CASES = {k: (thesis_cases.get(i).example, thesis_cases.get(i).h0)
         for k, i in {"a05": "C2-a05", "a2": "C2-a2", "ring": "C3", "c4": "C4"}.items()}
CRITERIA = {"DP": "drucker_prager", "MC": "mohr_coulomb", "MN": "matsuoka_nakai"}
# a2 and the ring run at dx = 2.5 mm in the full mode, not the thesis' 1.67 mm: 240x180 and 360x120
# stop the multigrid at 60x45 / 45x15 (dense or smoothed coarsest solves, several times slower);
# their examples name 256x192 and 384x128 (dx 1.56 mm) for thesis-like runs
# grid_a05 full: the thesis' own refinement study of this case, dx = 2.5, 1.67, 1.25 mm (sec. I.4.1)
GRIDS = {  # name: (full, quick); cells must be multiples of 4 (so 80x32, not 90x36)
    "a05": ([300, 120], [120, 48]), "a2": ([160, 120], [96, 72]), "ring": ([240, 80], [144, 48]),
    "grid_c4": ([[96, 40], [192, 80], [288, 112]], [[48, 20], [96, 40], [144, 56]]),
    "grid_a05": ([[200, 80], [300, 120], [400, 160]], [[60, 24], [80, 32], [120, 48]]),
    "coarse_c4": ([96, 40], [48, 20]), "coarse_a05": ([120, 48], [60, 24]),
    "thesis_c4": ([48, 20], [48, 20]), "thesis_a05": ([60, 24], [60, 24]),
    "timing_c4": ([288, 112], [96, 40]), "fine_ring": ([[384, 128], [480, 160]], [[192, 64]]),
    "scaling_c4": ([320, 96], [160, 48]),  # on 0.8 x 0.24 m: dx 2.5 mm (quick 5 mm)
    # grid_c4 only: one grid finer than the thesis' (dx 1.30 x 1.25 mm), to see whether the toe's
    # film keeps thinning; not in the other experiments that take grid_c4's finest
    "grid_c4_finer": ([[384, 160]], []),
    # grid_c4 only: twice the thesis' resolution (dx 0.87 x 0.89 mm), so that one refinement step
    # is a factor 2 (288x112 -> 576x224) and not only the 1.33-1.5 of the steps before it
    "grid_c4_finest": ([[576, 224]], []),
    # grid_a05 only, the same question for C2 a = 1/2's toe film: dx 0.89 mm (refinement 1.4 from
    # 400x160; 560x224 coarsens to 35x14, a dense coarsest solve)
    "grid_a05_finer": ([[560, 224]], [])}
# the deposit's front where it is at least this thick [m] (5 grain diameters in C4, two cells of
# the coarser grid of each grid study's finest pair): the toe's film, about two cells thick at
# any grid, is left out
FRONT_H = 0.005
FRONT_HS = (0.002, 0.003, 0.004, 0.005, 0.0075, 0.01)  # thicknesses [m] for the front-by-thickness table
# Balmforth & Kerswell (2005) fits over their materials (abstract): (l_inf - L)/L ~ a^n and
# H/h_inf ~ a^m, wide channels n = 0.9 +- 0.1, m = 0.6; narrow slots n = 0.65 +- 0.05, m = 0.5
BK_RUNOUT = {"wide channels": (0.9, 0.1), "narrow slots": (0.65, 0.05)}
BK_HEIGHT = {"wide channels": 0.6, "narrow slots": 0.5}
SCALING_H = (0.05, 0.1, 0.2)  # column heights [m] at L = 0.2 m: a = 1/4, 1/2, 1
QUICK_C4_THESIS_END = 0.5
THESIS_C4_HOURS, THESIS_C4_CORES, OUR_CORES = 6.9, 8, 2
MIN_RATE = 0.1  # 1/s: cells slower than this are not "within the slide that moves"
# extra: --set overrides given to every run (e.g. a default to be changed, tried on the whole
# validation in its own --out folder)
S = {"quick": False, "out": HERE / "runs" / "collapses", "force": False, "extra": [], "png": HERE / "collapses"}


def png(name) -> Path:
    """Where a plot goes: validation/collapses_<name>.png, or beside the --md report and named
    after it when --set overrides are given (so they do not replace the default runs' plots)."""
    return S["png"].parent / f"{S['png'].name}_{name}.png"
RUNS: dict = {}  # name -> Run
PPG = ["time.predicted_pressure_gradient=true"]


def vp(n):
    return [f"time.viscosity_passes={n}"]


def G(key):
    return GRIDS[key][1 if S["quick"] else 0]


# ----------------------------------------------------------------------------------------------
# runs and measurements
# ----------------------------------------------------------------------------------------------
@dataclass
class Run:
    name: str
    out: Path
    s: dict
    case: object
    cached: bool

    @property
    def probe(self):
        return {k: (np.nan if v is None else v) for k, v in self.s["probes"].items()}

    @cached_property
    def _frame_measures(self) -> tuple:
        """(pressure_roughness, slip_line_cells count) per output frame after t = 0, one read of each."""
        rho = self.case.materials["sand"].density
        g = float(np.linalg.norm(self.case.physics.gravity))
        rough, lines = [], []
        for _, path in read_pvd(self.out / "fields.pvd")[1:]:
            _, f = read_vtr(path)
            rough.append(float(pressure_roughness(f["p"], f["alpha.sand"], rho, g, self.case.grid().dx[-1])))
            if "D_norm" in f:
                lines.append(slip_line_cells(f["D_norm"], f["alpha.sand"])[0])
        return rough, lines

    @cached_property
    def p_noise(self) -> tuple:
        """(median, max) of pressure_roughness over the run's frames after t = 0, in cell
        hydrostatic steps: the thesis' "oscillations in pressure" (sec. II.8.3). The median shows
        a mode that persists; single frames of a fast collapse's start reach about 3."""
        vals = self._frame_measures[0]
        return (float(np.median(vals)), max(vals)) if vals else (np.nan, np.nan)

    @cached_property
    def slip_lines(self) -> tuple:
        """(median, max) over the same frames of the cells on slip lines one cell wide."""
        vals = self._frame_measures[1]
        return (float(np.median(vals)), max(vals)) if vals else (np.nan, np.nan)

    def cols(self):
        dx = "×".join(f"{1000 * d:.2f}" for d in self.case.grid().dx)
        return [f"{self.s['cells'][0]}×{self.s['cells'][1]}", dx, str(self.s["steps"]), f"{self.s['wall_time_s']:.0f}"]


RUN_COLS = ["cells", "dx mm", "steps", "wall s"]


@dataclass
class Claim:
    name: str
    value: str
    target: str
    passed: bool | None

    def line(self):
        verdict = {True: "PASS", False: "FAIL", None: "INFO"}[self.passed]
        return f"- **{verdict}** {self.name}: {self.value} (target: {self.target})"


@dataclass
class Section:
    title: str
    header: list
    rows: list = field(default_factory=list)
    claims: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    def lines(self):
        out = [f"## {self.title}", ""] + [x for n in self.notes for x in (n, "")]
        if self.rows:
            out += ["| " + " | ".join(self.header) + " |", "|---" * len(self.header) + "|"]
            out += ["| " + " | ".join(str(c) for c in r) + " |" for r in self.rows]
            out.append("")
        return out + [c.line() for c in self.claims] + [""]


# VTK fields of the granular analysis newer than some runs in the cache (lode_angle_slide,
# 2026-12-18): an experiment that reads one asks for it, and a cached run without it is made again
LODE_FIELDS = ("lode_angle_slide",)


def _has_fields(out: Path, needs=()) -> bool:
    """Whether the run's last VTK frame holds every field in ``needs``."""
    if not needs:
        return True
    frames = read_pvd(out / "fields.pvd") if (out / "fields.pvd").exists() else []
    text = frames[-1][1].read_bytes() if frames else b""
    return all(f'Name="{k}"'.encode() in text for k in needs)


def _cached(out: Path, case, needs=()):
    """The completed run's summary in ``out`` if it ran ``case`` and its frames hold the
    fields ``needs``, else None."""
    done = out / "summary.json"
    old = json.loads(done.read_text()) if done.exists() else {}
    ok = (not S["force"] and old.get("status") == "completed"
          and same_case(out / "case.toml", case, old.get("edge_viscosity")) and _has_fields(out, needs))
    return old if ok else None


def run(name, key, overrides=(), needs=()) -> Run:
    """load_case + run_case into OUT/name, reusing a completed run with the same case.toml
    (and the VTK fields ``needs``).

    Two processes (e.g. one per core, with different --only lists) may share OUT: a run is made
    under OUT/name.lock, taken with O_EXCL, and a process that finds the lock waits for the
    other's result. A lock left by a killed process must be deleted by hand (its path is printed)."""
    if name in RUNS and _has_fields(RUNS[name].out, needs):
        return RUNS[name]
    out = S["out"] / name
    case = load_case(examples_dir() / f"{CASES[key][0]}.toml", list(overrides) + S["extra"])
    s = _cached(out, case, needs)
    cached = s is not None
    lock = S["out"] / f"{name}.lock"
    waited = False
    while s is None:
        try:
            S["out"].mkdir(parents=True, exist_ok=True)
            os.close(os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            if not waited:
                print(f"  waiting for {name} (another process holds {lock}) ...", flush=True)
                waited = True
            time.sleep(5)
            s = _cached(out, case, needs)
            cached = s is not None
            continue
        try:
            s = _cached(out, case, needs)  # finished by the other process just before the lock was taken
            cached = s is not None
            if s is None:
                print(f"  running {name} ...", flush=True)
                s = run_case(case, out, progress=False)
        finally:
            lock.unlink(missing_ok=True)
    print(f"  {name}: {s['steps']} steps, {s['wall_time_s']:.0f} s{' (cached)' if cached else ''}", flush=True)
    RUNS[name] = Run(name, out, s, case, cached)
    return RUNS[name]


# fields added to the case format, and the value a run made before the field existed had, as a
# test on that run's case.toml text (old) or on the new case (case: the rest of both must match
# anyway). viscosity_passes = 0 and predictor_tol = 0.0001 reproduce the runs
# made before them (lagged runs have no predictor; predictor runs older than the 1e-4 default,
# 2026-12-17, were deleted). Runs with predictor passes made before predicted_pressure_gradient
# existed (6944ac7 ... this field) took the predicted gradient: they are the "true" runs
NEUTRAL_NEW_FIELDS = {
    "viscosity_passes = 0": lambda old, case: True,
    'lode_strain_rate = "cell"': lambda old, case: True,  # the only behaviour before the field (2026-12-17)
    'lode_strain_rate = "filtered"': lambda old, case: "mohr_coulomb" not in old and "matsuoka_nakai" not in old,
    "predictor_tol = 0.0001": lambda old, case: True,
    'wall_normal_stress = "pressure"': lambda old, case: True,  # the only behaviour before the field (2026-12-17)
    # the rest of the two case files must match, so the new case's walls are the old run's
    'wall_normal_stress = "traction"': lambda old, case: not has_coulomb_wall(case),
    "predicted_pressure_gradient = false": lambda old, case: _lagged(old),
    "predicted_pressure_gradient = true": lambda old, case: not _lagged(old),
}


def _lagged(toml_text: str) -> bool:
    """Whether a case.toml ran without predictor passes (0, or from before the field existed)."""
    return not any(ln.strip().startswith("viscosity_passes") and ln.strip() != "viscosity_passes = 0"
                   for ln in toml_text.splitlines())


def _edge_line(toml_text: str, resolved: str) -> str:
    """The case's physics.edge_viscosity line replaced by the mean it resolved to."""
    return "".join(f'edge_viscosity = "{resolved}"\n' if ln.startswith("edge_viscosity = ") else ln
                   for ln in toml_text.splitlines(keepends=True))


def _old_edge_mean(toml_text: str, recorded: str | None) -> str:
    """The shear-edge mean a run used: summary.json's "edge_viscosity" where it records it; runs
    from before (2026-12-14 ... 2026-12-17, all granular here) resolved "auto" to arithmetic."""
    if recorded:
        return recorded
    for ln in toml_text.splitlines():
        if ln.startswith("edge_viscosity = "):
            v = ln.split("=", 1)[1].strip().strip('"')
            return "arithmetic" if v == "auto" else v
    return "harmonic"  # before the field existed (such runs fail the text match anyway)


def _gravity_line(toml_text: str) -> str:
    """physics.gravity_density "auto" written as what it resolves to in the granular cases here
    ("momentum", ``gravity_density_mode``), the value every run before the "auto" default had."""
    return toml_text.replace('gravity_density = "auto"\n', 'gravity_density = "momentum"\n')


def same_case(path, case, edge_recorded: str | None = None) -> bool:
    """Whether the run folder's case.toml is ``case`` as written by this code, comparing the
    shear-edge mean by what it resolved to (``edge_recorded``: the run's summary.json value,
    None for runs older than it), so a run whose "auto" meant arithmetic edges does not pass as a
    layered one, and does pass for an explicit "arithmetic" case. A run made before
    a field of NEUTRAL_NEW_FIELDS existed, which lacks its line, still matches when the case has
    that field at the value such a run had. Anything else must match exactly: an older default
    (e.g. the harmonic edges before physics.edge_viscosity) must not pass as the current one."""
    if not path.exists():
        return False
    old, new = path.read_text(), case.to_toml()
    old = _gravity_line(_edge_line(old, _old_edge_mean(old, edge_recorded)))
    new = _gravity_line(_edge_line(new, edge_mean(case.physics.edge_viscosity, granular=True)))
    if old == new:
        return True
    old_lines = old.splitlines(keepends=True)
    lines = [ln for ln in new.splitlines(keepends=True)
             if not (ln.strip() in NEUTRAL_NEW_FIELDS and ln not in old_lines
                     and NEUTRAL_NEW_FIELDS[ln.strip()](old, case))]
    return "".join(lines) == old


def cells_ov(cells):
    return [f"domain.cells=[{cells[0]},{cells[1]}]"]


def tag(key, cells, t):
    return f"{key}_{cells[0]}x{cells[1]}_{t}"


def crit_extra(key):
    """Overrides every criteria run of a case has: the ring's Lode extremes appear in single
    surface cells at single times, so it is sampled finely."""
    return ["output.every=0.025"] if key == "ring" else []


def crit_run(key, cells, crit="DP", extra=(), extra_tag="", needs=()):
    """A run of the cylinder or ring examples with a yield criterion; ``extra`` overrides on top
    (tagged ``extra_tag`` in the run's name). The same case, whichever experiment asks first."""
    visc = f'materials.sand.viscosity={{model="{CRITERIA[crit]}", phi=36.5, nu_min=1e-5, nu_max=1.0}}'
    return run(tag(key, cells, crit + extra_tag), key, cells_ov(cells) + [visc] + crit_extra(key) + list(extra), needs)


def c4_run(cells, t="base", extra=()):
    return run(tag("c4", cells, t), "c4", cells_ov(cells) + list(extra))


def frame(r: Run, t=None):
    """(time, node coordinates, fields) of the VTK frame nearest t (the last one for None)."""
    entries = read_pvd(r.out / "fields.pvd")
    tt, path = entries[-1] if t is None else min(entries, key=lambda e: abs(e[0] - t))
    coords, f = read_vtr(path)
    return tt, coords, f


def profile(r: Run, t=None):
    csv = r.out / "analysis" / "pile_profile.csv"
    if t is None and csv.exists():
        return read_profile_csv(csv)
    _, (xn, zn), f = frame(r, t)
    return pile_profile(0.5 * (xn[1:] + xn[:-1]), zn, f["alpha.sand"])


def film(r: Run):
    """1.5 cell heights (m): thinner surface columns are a film at the grid scale."""
    return 1.5 * r.case.grid().dx[1]


def lode_range(r: Run, t=None):
    """(time, min, max Lode angle [deg], cells) over slide cells with ||D|| > MIN_RATE."""
    tt, _, f = frame(r, t)
    m = (f["alpha.sand"] > 0.5) & (f["D_norm"] > MIN_RATE)
    th = f["lode_angle"][m]
    return tt, (float(th.min()) if th.size else np.nan), (float(th.max()) if th.size else np.nan), int(m.sum())


def _interior(a):
    """Slide cells whose four face neighbours are slide cells too (alpha > 0.5; the domain
    side counts as a neighbour like the cell itself): no air in the strain-rate stencil."""
    m = a > 0.5
    p = np.pad(m, 1, mode="edge")
    return m & p[2:, 1:-1] & p[:-2, 1:-1] & p[1:-1, 2:] & p[1:-1, :-2]


def lode_census(r: Run, beyond: float, fields=("lode_angle_slide", "lode_angle")) -> dict:
    """One pass over every output frame, slide cells with ||D|| > MIN_RATE, per Lode field
    (``fields``: "lode_angle_slide" of the slide-side strain rate, "lode_angle" of the cell's):
    the angle's (min, max) [deg], the cells counted, those below -beyond and above beyond [deg],
    and the (min, max) over interior cells only (``_interior``): whether an extreme is a field or
    a few surface cells; and of the cells above beyond, the (min, max) sand fraction and how many
    have an air neighbour. Returns {field: that dict}."""
    acc = {k: {"n": 0, "below": 0, "above": 0, "above_surface": 0, "rng": [np.inf, -np.inf],
               "inner": [np.inf, -np.inf], "above_alpha": [np.inf, -np.inf]} for k in fields}
    for _, path in read_pvd(r.out / "fields.pvd"):
        f = read_vtr(path)[1]
        moving = f["D_norm"] > MIN_RATE
        a = f["alpha.sand"]
        m = (a > 0.5) & moving
        interior = _interior(a)
        for k, c in acc.items():
            th = f[k]
            for sel, box in ((m, c["rng"]), (interior & moving, c["inner"])):
                if sel.any():
                    box[:] = min(box[0], float(th[sel].min())), max(box[1], float(th[sel].max()))
            c["n"] += int(m.sum())
            c["below"] += int((m & (th < -beyond)).sum())
            up = m & (th > beyond)
            c["above"] += int(up.sum())
            c["above_surface"] += int((up & ~interior).sum())
            if up.any():
                c["above_alpha"][:] = min(c["above_alpha"][0], float(a[up].min())), max(c["above_alpha"][1], float(a[up].max()))
    fin = lambda b: tuple(float(x) if np.isfinite(x) else np.nan for x in b)
    return {k: {"range": fin(c["rng"]), "cells": c["n"], "below": c["below"], "above": c["above"],
                "interior": fin(c["inner"]), "above_surface": c["above_surface"], "above_alpha": fin(c["above_alpha"])}
            for k, c in acc.items()}


def series(r: Run, probe: str):
    """A scalar probe's time series: rows (t [s], value)."""
    return np.loadtxt(r.out / "probes" / f"{probe}.csv", delimiter=",", skiprows=1, ndmin=2)


def settle_time(r: Run, tol=1e-3):
    """Time after which the runout probe stays within tol [m] of its final value."""
    d = series(r, "runout")
    off = np.flatnonzero(~(np.abs(d[:, 1] - d[-1, 1]) < tol))
    return float(d[off[-1] + 1, 0]) if off.size else float(d[0, 0])


def _inline(v):
    """A value as TOML inline text (tables, arrays, strings, numbers, booleans)."""
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_inline(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    return json.dumps(v)


def with_probe(key, spec: dict) -> str:
    """An override that keeps the example's probes and adds one (the other runs' case files, and
    so their cached results, stay as they are)."""
    base = load_case(examples_dir() / f"{CASES[key][0]}.toml").probe_specs()
    return "probes=" + _inline(base + [spec])


def energy_end(d, frac=0.01):
    """(peak, its time, first time after the peak below frac * peak) of an energy series d."""
    k = int(np.argmax(d[:, 1]))
    below = np.flatnonzero(d[k:, 1] < frac * d[k, 1])
    return float(d[k, 1]), float(d[k, 0]), (float(d[k + below[0], 0]) if below.size else np.nan)


def rel(a, b):
    return abs(a - b) / abs(b)


def pct(x):
    return f"{100 * x:.2f} %"


def f3(x):
    return "nan" if x is None or not np.isfinite(x) else f"{x:.4g}"


def plot_profiles(fname, curves, title, xlabel="x (r) [m]"):
    """curves: (label, profile, matplotlib style kwargs); draws z_surface."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.6))
    for label, p, kw in curves:
        ax.plot(p["x"], np.nan_to_num(p["z_surface"]), label=label, **kw)
    ax.set(xlabel=xlabel, ylabel="surface z_s [m]", title=title)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png(fname), dpi=120)
    plt.close(fig)


# ----------------------------------------------------------------------------------------------
# experiments
# ----------------------------------------------------------------------------------------------
def criteria(key, fig):
    cells, h0 = G(key), CASES[key][1]
    runs = {c: crit_run(key, cells, c, needs=LODE_FIELDS) for c in CRITERIA}  # lode_census reads them
    sec = Section(f"{key}: Drucker-Prager, Mohr-Coulomb, Matsuoka-Nakai ({fig})",
                  ["criterion"] + RUN_COLS + ["runout m", "height m"] + (["inner front m"] if key == "ring" else [])
                  + ["profile runout m", "max dz/h0 vs DP", "L1(h) vs DP", "max MC/DP", "max MN/DP"]
                  + [f"Lode min/max deg, t={t} (cells)" for t in ("0.1", "0.2", "end")])
    prof = {c: profile(r) for c, r in runs.items()}
    diffs, lodes = {}, {}
    for c, r in runs.items():
        pr, a = r.probe, r.s["analysis"]
        diffs[c] = shape_difference(prof[c], prof["DP"], h0)
        lodes[c] = [lode_range(r, t) for t in (0.1, 0.2, None)]
        sec.rows.append([c] + r.cols() + [f3(pr["runout"]), f3(pr["height"])]
                        + ([f3(pr["inner_front"])] if key == "ring" else [])
                        + [f3(runout_and_height(prof[c])[0]), pct(diffs[c][0]), pct(diffs[c][1]),
                           f3(a["stress_ratio_mc_dp"]["max"]), f3(a["stress_ratio_mn_dp"]["max"])]
                        + [f"{lo:.1f} / {hi:.1f} ({n} at {tt:g} s)" for tt, lo, hi, n in lodes[c]])
    d_mc_mn = shape_difference(prof["MC"], prof["MN"], h0)
    sec.notes.append(f"Profiles z_s(r) at the end (t = {runs['DP'].s['sim_time_s']:g} s) from analysis/pile_profile.csv; "
                     f"dz = z_s - z_s,DP over h0 = {h0} m, L1(h) = sum|h - h_DP| / sum h_DP over the columns. "
                     f"MC vs MN: max dz/h0 {pct(d_mc_mn[0])}, L1(h) {pct(d_mc_mn[1])}. Lode angles over slide cells "
                     f"with ||D|| > {MIN_RATE} 1/s, from the slide-side strain rate (lode_angle_slide: a surface cell's shear "
                     "from the edges on its slide side only, not the air's beside it; the table's columns and the lines "
                     "marked 'cell strain rate' take the cell's plain strain rate, the one the rheology sees); "
                     "stress ratios: extremes over all output times (moving cells).")
    worst = max(diffs["MC"][0], diffs["MN"][0])
    if key == "a2":
        sec.claims.append(Claim("largest shape difference DP vs MC/MN", pct(worst), "about 5 % (2.5-10 %)", 0.025 <= worst <= 0.10))
        sec.claims.append(Claim("MC and MN closer to each other than to DP", f"MC-MN {pct(d_mc_mn[0])} vs DP {pct(min(diffs['MC'][0], diffs['MN'][0]))}",
                                "MC, MN overlap, DP visibly different", d_mc_mn[0] < min(diffs["MC"][0], diffs["MN"][0])))
    else:
        sec.claims.append(Claim("shapes MC, MN vs DP (max dz/h0)", f"MC {pct(diffs['MC'][0])}, MN {pct(diffs['MN'][0])}", "< 1 %", worst < 0.01))
        ff = {c: film_free_difference(prof[c], prof["DP"], h0, film(runs["DP"])) for c in ("MC", "MN")}
        sec.claims.append(Claim("shapes MC, MN vs DP (max dz/h0) where both piles are >= 1.5 cells thick",
                                f"MC {pct(ff['MC'])}, MN {pct(ff['MN'])}", "report (the claim above is the must-show)", None))
        if key == "a05":
            sec.claims += a05_shape_checks(h0)
        if key == "ring":
            sec.claims.append(ring_fine_check(h0))
    at = {c: where_largest(prof[c], prof["DP"]) for c in ("MC", "MN")}
    sec.claims.append(Claim("where the largest surface difference vs DP is",
                            "; ".join(f"{c} {1000 * dz:+.2f} mm at r = {x:.3f} m (DP surface z = {z:.3f} m)" for c, (x, z, dz) in at.items())
                            + f"; DP runout {f3(runout_and_height(prof['DP'])[0])} m", "report (+: the criterion's pile is higher there)", None))
    for ratio, target in (("mc_dp", 1.40), ("mn_dp", 1.25)):
        v = float(np.nanmax([r.s["analysis"][f"stress_ratio_{ratio}"]["max"] or np.nan for r in runs.values()]))
        sec.claims.append(Claim(f"max stress ratio {ratio.upper().replace('_', '/')}", f3(v), f"~{target} (±5 %)",
                                None if key == "ring" else bool(abs(v / target - 1) <= 0.05)))
    if key != "a2":  # the thesis' "differ by not more than 1 %" may mean runout and height: report them
        rd = {c: (rel(runs[c].probe["runout"], runs["DP"].probe["runout"]), rel(runs[c].probe["height"], runs["DP"].probe["height"]))
              for c in ("MC", "MN")}
        sec.claims.append(Claim("runout and height MC, MN vs DP", ", ".join(f"{c} {pct(a)} / {pct(b)}" for c, (a, b) in rd.items()),
                                "report (the strict shape claim above is the must-show)", None))
    beyond = 25.0 if key == "ring" else 1.0
    frames = f"all {len(read_pvd(runs['DP'].out / 'fields.pvd'))} output frames"
    # the must-show lines read the slide-side strain rate (lode_angle_slide); the cell strain
    # rate (the rheology's, lode_angle) is reported beside it
    censuses = {c: lode_census(r, beyond) for c, r in runs.items()}
    for field, what, must in (("lode_angle_slide", "slide-side strain rate", True), ("lode_angle", "cell strain rate", False)):
        census = {c: x[field] for c, x in censuses.items()}
        lo = min((x["range"][0] for x in census.values() if np.isfinite(x["range"][0])), default=np.nan)
        hi = max((x["range"][1] for x in census.values() if np.isfinite(x["range"][1])), default=np.nan)
        label = f"{what}, {frames}"
        if key == "ring":
            sec.claims.append(Claim(f"Lode angle range ({label})", f"{lo:.1f} ... {hi:.1f} deg",
                                    "-30 ... 30 deg (min <= -25, max >= 25)" if must else "report (the line above is the must-show)",
                                    bool(lo <= -25 and hi >= 25) if must else None))
            sec.claims.append(Claim(f"Lode census ({label}): cells < -25 / > 25 deg of all counted; range over interior cells (no air neighbour)",
                                    "; ".join(f"{c} {x['below']} / {x['above']} of {x['cells']}, {x['interior'][0]:.1f} ... "
                                              f"{x['interior'][1]:.1f} deg" for c, x in census.items()),
                                    "report (where the extremes are)", None))
        else:
            sec.claims.append(Claim(f"only negative Lode angles ({label})", f"{lo:.1f} ... {hi:.1f} deg",
                                    "[-30, 0] deg (max <= 1 deg)" if must else "report (the line above is the must-show)",
                                    bool(hi <= 1.0) if must else None))
            sec.claims.append(Claim(f"Lode census ({label}): cells > 1 deg of all counted (of them with an air neighbour; "
                                    "their sand fraction); range over interior cells (no air neighbour)",
                                    "; ".join(f"{c} {x['above']} of {x['cells']}"
                                              + (f" ({x['above_surface']}; alpha {x['above_alpha'][0]:.2f} ... {x['above_alpha'][1]:.2f})"
                                                 if x["above"] else "")
                                              + f", {x['interior'][0]:.1f} ... {x['interior'][1]:.1f} deg" for c, x in census.items()),
                                    "report (the claim above is the must-show)", None))
    colours = {"DP": "tab:blue", "MC": "tab:red", "MN": "tab:green"}
    curves = [("initial", profile(runs["DP"], 0.0), {"color": "0.6", "lw": 0.8})]
    for c, r in runs.items():
        for t, ls in ((0.1, ":"), (0.2, "-."), (None, "--")):
            lab = f"{c} t={'end' if t is None else t}"
            curves.append((lab, profile(r, t), {"color": colours[c], "ls": ls}))
    plot_profiles(f"criteria_{key}", curves, f"{key} {cells[0]}x{cells[1]}: pile profiles ({fig})")
    return sec


def where_largest(p, ref):
    """(x, z_s of ref, dz) at the column where p's surface differs most from ref's [m]."""
    (za, _), (zb, _) = on_ref_columns(p, ref)
    i = int(np.argmax(np.abs(za - zb)))
    return float(ref["x"][i]), float(zb[i]), float(za[i] - zb[i])


def strict_and_thick(ref: Run, r: Run, h0):
    """(max dz/h0, the same where both piles are >= 1.5 cells thick) of r against the reference
    run ref, each profile read once."""
    p, q = profile(r), profile(ref)
    return shape_difference(p, q, h0)[0], film_free_difference(p, q, h0, film(ref))


def a05_shape_checks(h0):
    """Is the DP / MC / MN shape difference at a = 1/2 a resolution or time-step effect? The same
    difference on the grid study's finest grid and the finer one, and MN vs DP at CFL 0.5 and 0.05."""
    parts = []
    for fine in G("grid_a05")[-1:] + G("grid_a05_finer"):
        fr = {c: crit_run("a05", fine, c) for c in CRITERIA}
        fd = {c: shape_difference(profile(fr[c]), profile(fr["DP"]), h0) for c in ("MC", "MN")}
        parts.append(f"{fine[0]}x{fine[1]}: MC {pct(fd['MC'][0])}, MN {pct(fd['MN'][0])} "
                     f"(L1(h) {pct(fd['MC'][1])} / {pct(fd['MN'][1])})")
    co = G("coarse_a05")
    dt_pairs = []
    for extra, et in (((), ""), (("time.cfl=0.05",), "_cfl0.05")):
        dt_pairs.append(strict_and_thick(crit_run("a05", co, "DP", extra, et), crit_run("a05", co, "MN", extra, et), h0))
    return [Claim("shapes MC, MN vs DP (max dz/h0) on the finer grids", "; ".join(parts),
                  "report (does the difference shrink with dx?)", None),
            Claim(f"shape MN vs DP (max dz/h0) at {co[0]}x{co[1]}, CFL 0.5 / 0.05",
                  f"{pct(dt_pairs[0][0])} / {pct(dt_pairs[1][0])} (>= 1.5 cells thick: "
                  f"{pct(dt_pairs[0][1])} / {pct(dt_pairs[1][1])})", "report (does it depend on dt?)", None)]


def ring_fine_check(h0):
    """The ring's MC / MN vs DP shape differences on finer grids (dx 1.56 and 1.25 mm in the full
    mode): do the film columns that set the strict number shrink with dx?"""
    parts = []
    for fine in G("fine_ring"):
        dp = crit_run("ring", fine, "DP")
        d = {c: strict_and_thick(dp, crit_run("ring", fine, c), h0) for c in ("MC", "MN")}
        parts.append(f"{fine[0]}x{fine[1]}: " + ", ".join(f"{c} {pct(a)} (>= 1.5 cells thick: {pct(b)})" for c, (a, b) in d.items()))
    return Claim("shapes MC, MN vs DP (max dz/h0) on finer grids", "; ".join(parts),
                 "report (does the difference shrink with dx?)", None)


NOISE_CFLS = (0.45, 0.4)  # time steps of the shape-noise runs, next to the default CFL 0.5


def shape_noise(key):
    """How far apart are two final piles of the same criterion that differ only in the time step
    (CFL 0.5 / 0.45 / 0.4)? The size of a max dz/h0 that is not the criterion's doing, to read
    the MC / MN vs DP differences against: the constant-friction criteria are ill-posed (slip
    lines), so a pile's surface carries steps that move with any perturbation. Also: do MC and MN
    differ from DP by the same amount, at the same place, at CFL 0.45?"""
    cells, h0 = G(key), CASES[key][1]
    sec = Section(f"{key}: run-to-run spread of the shape measure (time step CFL 0.5 / "
                  + " / ".join(f"{c:g}" for c in NOISE_CFLS) + ")",
                  ["run", "criterion", "cfl"] + RUN_COLS + ["runout m", "max dz/h0 vs the criterion at CFL 0.5",
                                                            "L1(h)", "largest at x (r) m, dz mm"])
    sec.notes.append("The same criterion at three time steps on the grid of the criteria section. A pile's final "
                     "surface against the same criterion's at CFL 0.5 (max |dz| / h0, L1(h), main piles as in the "
                     "criteria section): differences that come from the time step alone, not from the yield criterion.")
    et = {c: f"_cfl{c:g}" for c in NOISE_CFLS}
    base = {c: crit_run(key, cells, c) for c in CRITERIA}
    prof0 = {c: profile(r) for c, r in base.items()}
    runs = [(c, 0.5, base[c]) for c in CRITERIA] + [("DP", f, crit_run(key, cells, "DP", (f"time.cfl={f:g}",), et[f]))
                                                    for f in NOISE_CFLS]
    runs += [(c, NOISE_CFLS[0], crit_run(key, cells, c, (f"time.cfl={NOISE_CFLS[0]:g}",), et[NOISE_CFLS[0]]))
             for c in ("MC", "MN")]
    self_d, prof = {}, {}
    for c, f, r in runs:
        p = prof[(c, f)] = profile(r)
        d = shape_difference(p, prof0[c], h0)
        x, _, dz = where_largest(p, prof0[c])
        self_d[(c, f)] = d[0]
        sec.rows.append([r.name, c, f"{f:g}"] + r.cols() + [f3(r.probe["runout"]), pct(d[0]), pct(d[1]),
                                                             f"{x:.4f}, {1e3 * dz:+.2f}"])
    dp_self = [self_d[("DP", f)] for f in NOISE_CFLS]
    sec.claims.append(Claim("DP against DP at CFL " + " / ".join(f"{f:g}" for f in NOISE_CFLS) + " (max dz/h0)",
                            " / ".join(pct(x) for x in dp_self), "report (a difference the criterion did not make)", None))
    f = NOISE_CFLS[0]
    dp_f = prof[("DP", f)]
    parts = []
    for c in ("MC", "MN"):
        at05 = shape_difference(prof0[c], prof0["DP"], h0)[0]
        pf = prof[(c, f)]
        atf = shape_difference(pf, dp_f, h0)[0]
        x05, _, dz05 = where_largest(prof0[c], prof0["DP"])
        xf, _, dzf = where_largest(pf, dp_f)
        parts.append(f"{c} {pct(at05)} / {pct(atf)} (largest at {x05:.3f} / {xf:.3f} m, {1e3 * dz05:+.2f} / {1e3 * dzf:+.2f} mm; "
                     f"{c} against itself {pct(self_d[(c, f)])})")
    sec.claims.append(Claim(f"MC, MN vs DP (max dz/h0) at CFL 0.5 / {f:g}", "; ".join(parts),
                            "report (is the criteria's difference the same at both time steps, and above the spread?)", None))
    return sec


def shape_noise_a05():
    return shape_noise("a05")


def shape_noise_ring():
    return shape_noise("ring")


def criteria_a05():
    return criteria("a05", "Figs. I.6-I.8")


def criteria_a2():
    return criteria("a2", "Figs. I.9-I.11")


def criteria_ring():
    return criteria("ring", "Figs. I.13-I.15")


def shape_measures():
    """The thesis gives its shape differences as "not more than 1 %" (a = 1/2, ring) and "about
    5 %" (a = 2) without naming the measure: the three criteria runs under three measures."""
    sec = Section("Which shape measure gives the thesis' 1 % / 5 %? (Figs. I.6, I.9, I.13)",
                  ["case", "criterion", "max dz/h0", "L1(h) (per column)", "volume of the difference / pile volume", "thesis"],
                  notes=["Final piles against DP. max dz/h0 is the measure of the must-show lines above; L1(h) = sum |h - h_DP| / "
                         "sum h_DP over the columns; the volume measure weights each column by r (axisymmetric), i.e. the volume "
                         "between the two surfaces over the DP pile's volume."])
    thesis = {"a05": "< 1 %", "ring": "< 1 %", "a2": "about 5 %"}
    worst = {}
    for key in ("a05", "ring", "a2"):
        cells, h0 = G(key), CASES[key][1]
        ref = profile(crit_run(key, cells, "DP"))
        for c in ("MC", "MN"):
            dz, l1, vol = shape_difference(profile(crit_run(key, cells, c)), ref, h0, axisymmetric=True)  # a05, ring, a2: all (r, z)
            worst[key] = [max(a, b) for a, b in zip(worst.get(key, [0, 0, 0]), (dz, l1, vol))]
            sec.rows.append([key, c, pct(dz), pct(l1), pct(vol), thesis[key]])
    for i, name in enumerate(("max dz/h0", "L1(h)", "volume")):
        sec.claims.append(Claim(f"largest MC/MN vs DP difference by {name}",
                                ", ".join(f"{k} {pct(v[i])}" for k, v in worst.items()),
                                "report (thesis: a05 and ring < 1 %, a2 about 5 %)", None))
    low = lambda i: max(worst["a05"][i], worst["ring"][i])
    sec.notes.append(f"By max dz/h0 the tall column differs by {pct(worst['a2'][0])} against the thesis' 5 %, and the low "
                     f"collapses by up to {pct(low(0))}; by the two integral measures the tall column differs by "
                     f"{pct(worst['a2'][1])} / {pct(worst['a2'][2])} and the low collapses by up to {pct(low(1))} / {pct(low(2))}. "
                     "The thesis' pair of numbers fits an integral measure better than the largest local height difference; "
                     "the must-show lines keep max dz/h0, the strictest of the three.")
    return sec


def dissipation():
    from slidewave.analysis.plots import plot_dissipation_histogram

    sec = Section("Dissipated energy over the Lode angle (Fig. I.17)", ["run"] + RUN_COLS + ["total J", "fraction in [-5, 5] deg"])
    curves, frac = {}, {}
    for key in ("a05", "ring", "a2"):
        for c in CRITERIA:
            r = crit_run(key, G(key), c)
            d = r.s["analysis"]["dissipation_by_lode"]
            e, edges = np.asarray(d["energy_J"]), np.asarray(d["edges_deg"])
            inside = (edges[:-1] >= -5 - 1e-9) & (edges[1:] <= 5 + 1e-9)
            frac[key, c] = float(e[inside].sum() / e.sum())
            curves[f"{key} {c}"] = e
            sec.rows.append([r.name] + r.cols() + [f"{e.sum():.4g}", pct(frac[key, c])])
    plot_dissipation_histogram(png("dissipation"), edges, curves)
    low = min(frac[k, c] for k in ("a05", "ring") for c in CRITERIA)
    high = max(frac["a2", c] for c in CRITERIA)
    sec.claims.append(Claim("low collapses (a05, ring): energy in [-5, 5] deg", f"min {pct(low)}", "almost all (>= 80 %)", low >= 0.8))
    sec.claims.append(Claim("tall cylinder a2 dissipates less near 0 deg", f"a2 max {pct(high)} vs low min {pct(low)}", "less than the low cases", high < low))
    return sec


def shear_bands():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    sec = Section("Shear bands at t = 0.2 s, DP (Fig. I.16)", ["run"] + RUN_COLS + ["t s", "cells 1 (band)", "2 (Lode~0)", "3 (both)", "bands with Lode~0"])
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), layout="constrained")
    cmap = ListedColormap(["white", "tab:blue", "tab:red", "purple"])
    share = {}
    for ax, key in zip(axes, ("a05", "ring", "a2")):
        r = crit_run(key, G(key), "DP")
        t, (xn, zn), f = frame(r, 0.2)
        b = np.rint(f["band_class"]).astype(int)
        n = [int((b == k).sum()) for k in range(4)]
        share[key] = n[3] / max(n[1] + n[3], 1)
        sec.rows.append([r.name] + r.cols() + [f"{t:g}", n[1], n[2], n[3], pct(share[key])])
        m = ax.pcolormesh(xn, zn, b.T, cmap=cmap, vmin=-0.5, vmax=3.5, shading="flat")
        ax.set(aspect="equal", ylim=(0, min(zn[-1], 2.2 * CASES[key][1])), title=f"{key} DP t={t:g} s", xlabel="r [m]", ylabel="z [m]")
    fig.colorbar(m, ax=axes, ticks=[0, 1, 2, 3], label="0 none, 1 ||D||>1/s, 2 |Lode|<=5, 3 both")
    fig.savefig(png("shear_bands"), dpi=120)
    plt.close(fig)
    sec.notes.append("band_class from the VTK field: 1 = shear band (||D|| > 1 1/s), 2 = |Lode| <= 5 deg, 3 = both. "
                     "'bands with Lode~0' = cells 3 / (cells 1 + cells 3).")
    sec.claims.append(Claim("shear bands of the low collapses lie at Lode ~ 0, less so for a = 2",
                            f"a05 {pct(share['a05'])}, ring {pct(share['ring'])}, a2 {pct(share['a2'])}",
                            "a05 and ring > a2 (sec. I.5)", min(share["a05"], share["ring"]) > share["a2"]))
    return sec


def toe_film(r: Run, p, front):
    """Median thickness h [m] of the columns between the FRONT_H front (``front``, m) and the
    runout probe: the deposit's toe, a film where it is flat."""
    x, h = np.asarray(p["x"]), np.asarray(p["h"])
    on = (x > front) & (x <= r.probe["runout"])
    return float(np.median(h[on])) if on.any() else float("nan")


def grid(name, runs, label, h0):
    mm = f"{1000 * FRONT_H:g} mm"
    sec = Section(f"Grid sensitivity: {label}", ["run"] + RUN_COLS + ["runout m", f"front h >= {mm}, m", "toe h mm (cells)",
                                                                       "height m", "max dz/h0 vs finest"])
    prof = [profile(r) for r in runs]
    fronts = [front_at_thickness(p, FRONT_H) for p in prof]
    for r, p, fr in zip(runs, prof, fronts):
        t = toe_film(r, p, fr)
        toe = "" if np.isnan(t) else f"{1000 * t:.2f} ({t / r.case.grid().dx[1]:.1f})"  # no column between: no toe
        sec.rows.append([r.name] + r.cols() + [f3(r.probe["runout"]), f3(fr), toe,
                                               f3(r.probe["height"]), pct(shape_difference(p, prof[-1], h0)[0])])
    sec.notes.append(f"runout: the example's probe, the largest x where alpha > 0.5 at z = 2 mm; front h >= {mm}: the same "
                     f"from the final profile where the deposit is at least {mm} thick (`front_at_thickness`); toe h: the "
                     "median thickness of the columns between the two, in mm and in cells.")
    ch = rel(runs[-2].probe["runout"], runs[-1].probe["runout"])
    sec.claims.append(Claim("runout change between the two finest grids", pct(ch), "< 1 %", ch < 0.01))
    if len(runs) > 3:
        sec.claims.append(Claim("runout change, each grid to the next", ", ".join(
            f"{a.s['cells'][0]}->{b.s['cells'][0]}: {pct(rel(a.probe['runout'], b.probe['runout']))}" for a, b in zip(runs, runs[1:])),
            "report (does the change shrink with dx?)", None))
    fch = rel(fronts[-2], fronts[-1])
    sec.claims.append(Claim(f"front where the deposit is >= {mm} thick, change between the two finest grids",
                            f"{pct(fch)} ({' / '.join(f3(f) for f in fronts)} m)",
                            f"< 1 % (the runout without the toe's film thinner than {mm})", abs(fch) < 0.01))
    sec.claims.append(Claim("front where the deposit is >= h thick, change between the two finest grids, by h", ", ".join(
        f"{1000 * h:g} mm {pct(rel(front_at_thickness(prof[-2], h), front_at_thickness(prof[-1], h)))}" for h in FRONT_HS),
        "report (how thick must the deposit be for its front to converge?)", None))
    half = [k for k, r in enumerate(runs[:-1]) if [2 * n for n in r.s["cells"]] == runs[-1].s["cells"]]
    if half:  # the finest grid against one at half its resolution (C4: the thesis grid 288x112)
        k = half[0]
        sec.claims.append(Claim(f"runout and {mm} front change from {runs[k].s['cells'][0]}x{runs[k].s['cells'][1]} "
                                f"to twice its resolution, {runs[-1].s['cells'][0]}x{runs[-1].s['cells'][1]}",
                                f"{pct(rel(runs[k].probe['runout'], runs[-1].probe['runout']))} / "
                                f"{pct(rel(fronts[k], fronts[-1]))}",
                                "report (a refinement by 2, where the steps before were 1.33-1.5)", None))
    toes = [toe_film(r, p, fr) for r, p, fr in zip(runs[-2:], prof[-2:], fronts[-2:])]
    dz = [r.case.grid().dx[1] for r in runs[-2:]]
    if not np.isnan(toes).any():
        h0 = toes[1] - (toes[0] - toes[1]) / (dz[0] - dz[1]) * dz[1]
        sec.claims.append(Claim("toe film thickness, the two finest grids, extrapolated linearly in dz to dz = 0",
                                f"{1000 * toes[0]:.2f} / {1000 * toes[1]:.2f} mm at dz {1000 * dz[0]:.2f} / {1000 * dz[1]:.2f} mm "
                                f"-> {1000 * h0:.2f} mm (the runout probe's height: 2 mm)",
                                "report (a film as thick as the probe's height makes the probe's front ill-defined)", None))
    plot_profiles(name, [(r.name, p, {}) for r, p in zip(runs, prof)], f"{label}: final profiles")
    return sec


def grid_c4():
    runs = [c4_run(c) for c in G("grid_c4") + G("grid_c4_finer") + G("grid_c4_finest")]
    return grid("grid_c4", runs, "C4 Balmforth & Kerswell (Fig. II.17)", 0.1)


def grid_a05():
    return grid("grid_a05", [crit_run("a05", c) for c in G("grid_a05") + G("grid_a05_finer")], "C2 a = 1/2, DP", 0.1)


def pair_rows(sec, a, b, h0):
    """Rows for two runs A (reference) and B of the same case; returns (runout change, shape diff,
    max dz/h0 where both piles are >= 1.5 cells thick, A's profile, B's profile)."""
    pa, pb = profile(a), profile(b)
    d = shape_difference(pb, pa, h0)
    for r in (a, b):
        sec.rows.append([r.name] + r.cols() + [f3(r.probe["runout"]), f3(r.probe["height"]), f"{r.s['dt']['mean']:.3g}",
                         f3(r.s["cfl"]["max"]), f3(r.s["viscous_cfl"]["max"])])
    sec.rows.append(["second / first", "", "", f"×{b.s['steps'] / a.s['steps']:.2f}", f"×{b.s['wall_time_s'] / a.s['wall_time_s']:.2f}",
                     f"change {pct(rel(b.probe['runout'], a.probe['runout']))}", f"dz/h0 {pct(d[0])}, L1(h) {pct(d[1])}", "", "", ""])
    return rel(b.probe["runout"], a.probe["runout"]), d, film_free_difference(pb, pa, h0, film(a)), pa, pb


PAIR_COLS = RUN_COLS + ["runout m", "height m", "mean dt s", "max CFL", "max viscous CFL"]
PAIR_NOTE = ("Per pair, the third row gives the step and wall-time ratios of the second run to the first, the "
             "runout change and the final shape difference (max |dz| / 0.1 m, L1(h)) against the first. "
             "Shape differences everywhere compare the main piles (longest run of columns with h > 1 % of max h).")


def timestep():
    sec = Section("Time step: CFL 0.5 vs 0.05 (Fig. II.19)", ["run"] + PAIR_COLS, notes=[PAIR_NOTE])
    pairs = [("C4", c4_run(G("coarse_c4")), c4_run(G("coarse_c4"), "cfl0.05", ["time.cfl=0.05"]), 0.1),
             ("a05 DP", crit_run("a05", G("coarse_a05")), crit_run("a05", G("coarse_a05"), "DP", ["time.cfl=0.05"], "_cfl0.05"), 0.1)]
    for label, a, b, h0 in pairs:
        ch, d, ff, _, _ = pair_rows(sec, a, b, h0)
        sec.claims.append(Claim(f"{label}: runout change CFL 0.5 -> 0.05", f"{pct(ch)} (shape {pct(d[0])}; "
                                f"{pct(ff)} where both are >= 1.5 cells thick)", "< 1 %", ch < 0.01))
    plot_profiles("timestep", [(r.name, profile(r), {}) for _, a, b, _ in pairs for r in (a, b)], "CFL 0.5 vs 0.05: final profiles")
    return sec


def tagged_run(case, cells):
    """(tag, overrides) -> that run of C4 ("C4") or C2 a = 1/2 with DP ("a05 DP") at ``cells``;
    tag "base" is the case's own run (for a05 the criteria runs' name, without a suffix)."""
    if case == "C4":
        return lambda t, ex: c4_run(cells, t, ex)
    return lambda t, ex: crit_run("a05", cells, "DP", ex, "" if t == "base" else "_" + t)


def viscosity_passes():
    """The time-step pairs again with the other ``time.viscosity_passes``: 0 takes the granular
    viscosity, wall friction and momentum pressure gradient at the step's start (lagged), N >= 1
    at the N-th predictor step's end velocity and pressure (default 2 since 2026-12-17, 1 before)."""
    sec = Section("Time step and the predicted viscosity (time.viscosity_passes)", ["run"] + PAIR_COLS,
                  notes=[PAIR_NOTE])
    c4, a05 = G("coarse_c4"), G("coarse_a05")
    default = (c4_run(c4), crit_run("a05", a05))
    nd = default[0].case.time.viscosity_passes
    tol = default[0].case.solver.predictor_tol
    sec.notes.append(f"With time.viscosity_passes = N (default {nd}) each step is first taken N times as a "
                     f"predictor (loose tolerance {tol:g}), each from the last one's end, and the granular viscosity "
                     "and wall friction of the final solve come from the last predictor's velocity and pressure; N = 0 "
                     "takes them at the step's start (lagged). With time.predicted_pressure_gradient = true (\"ppg\" "
                     "runs) the final solve's momentum also takes the predictor's pressure gradient and its projection "
                     "corrects from that pressure.")
    other = [n for n in (0, 1, 2) if n != nd]
    name = lambda n: "0 passes (lagged)" if n == 0 else f"{n} pass{'es' if n > 1 else ''}"  # noqa: E731
    cfl = ["time.cfl=0.05"]
    pairs = []  # (label, CFL 0.5 run, CFL 0.05 run, the default's CFL 0.5 run)
    for case, mk, base in (("C4", tagged_run("C4", c4), default[0]), ("a05 DP", tagged_run("a05 DP", a05), default[1])):
        pairs += [(f"{case}, {name(n)}", mk(f"vp{n}", vp(n)), mk(f"vp{n}_cfl0.05", vp(n) + cfl), base) for n in other]
        pairs.append((f"{case}, predicted pressure gradient", mk("ppg", PPG), mk("ppg_cfl0.05", PPG + cfl), base))
    for label, a, b, base in pairs:
        ch, d, ff, _, _ = pair_rows(sec, a, b, 0.1)
        sec.claims.append(Claim(f"{label}: runout change CFL 0.5 -> 0.05", f"{pct(ch)} (shape {pct(d[0])}; "
                                f"{pct(ff)} where both are >= 1.5 cells thick; default ({name(nd)}) at CFL 0.5: runout "
                                f"{f3(base.probe['runout'])} m)", "report (the default's is in the time-step section)", None))
        n, n0 = a.case.time.viscosity_passes, base.case.time.viscosity_passes
        if a.case.time.predicted_pressure_gradient:
            continue  # the same solves as the default
        friction = any(getattr(b, "mu_wall", None) is not None for b in vars(a.case.boundaries).values())
        vit = lambda r: r.s["solver_iterations"]["viscous"]["mean"]  # noqa: E731 -- the final solve's
        solves = lambda k: (k + 1) if k else (2 if friction else 1)  # noqa: E731 -- lagged: the friction Picard pass
        sec.claims.append(Claim(f"{label}: cost at CFL 0.5 against the default",
                                f"solves per step: viscous {solves(n)} / {solves(n0)}, pressure {n + 1} / {n0 + 1} "
                                f"(predictors at tolerance {a.case.solver.predictor_tol:g}, warm-started"
                                f"{'; the lagged run solves twice for its wall friction' if friction and not n else ''}); "
                                f"final viscous solve {vit(a):.1f} / {vit(base):.1f} CG iterations; steps {a.s['steps']} / "
                                f"{base.s['steps']}; time in steps {a.s['step_time_s']:.0f} / {base.s['step_time_s']:.0f} s, "
                                f"not comparable unless both ran on the same quiet host", "report", None))
    # the criteria's shape difference at a = 1/2 moved with dt (criteria_a05): does the predictor move it?
    mn = [(crit_run("a05", a05, "DP", ex, t), crit_run("a05", a05, "MN", ex, t)) for ex, t in ((vp(0), "_vp0"), ([], ""))]
    d = [shape_difference(profile(b), profile(a), 0.1) for a, b in mn]
    sec.claims.append(Claim(f"a05 {a05[0]}x{a05[1]}: shape MN vs DP, lagged / {name(nd)}", f"max dz/h0 {pct(d[0][0])} / "
                            f"{pct(d[1][0])}, L1(h) {pct(d[0][1])} / {pct(d[1][1])}", "report (thesis: < 1 %)", None))
    # against the thesis-style step (viscous CFL 1, dt ~ 1e-5 s; the default passes)
    for label, mk in (("C4", tagged_run("C4", G("thesis_c4"))), ("a05 DP", tagged_run("a05 DP", G("thesis_a05")))):
        ref = mk("vcfl1", ["time.viscous_cfl=1"])
        rows = [(r, shape_difference(profile(r), profile(ref), 0.1))
                for r in [mk(f"vp{n}", vp(n)) for n in other] + [mk("base", []), mk("ppg", PPG)]]
        sec.claims.append(Claim(f"{label} {ref.s['cells'][0]}x{ref.s['cells'][1]}: "
                                + " / ".join(name(n) for n in other) + f" / default ({name(nd)}) / the default with the "
                                "predicted pressure gradient at CFL 0.5 against viscous CFL 1",
                                "runout " + " / ".join(f3(r.probe["runout"]) for r, _ in rows) + f" vs {f3(ref.probe['runout'])} m; "
                                "max dz/h0 " + " / ".join(pct(d[0]) for _, d in rows) + "; L1(h) " +
                                " / ".join(pct(d[1]) for _, d in rows), "report", None))
    plot_profiles("viscosity_passes", [(r.name, profile(r), {}) for label, a, b, _ in pairs if "lagged" in label for r in (a, b)],
                  "lagged viscosity, CFL 0.5 vs 0.05: final profiles")
    return sec


def thesis_mode():
    end, t = ([f"time.end={QUICK_C4_THESIS_END}"], f"_end{QUICK_C4_THESIS_END}") if S["quick"] else ([], "")
    sec = Section("Thesis-style time steps: viscous CFL <= 1 vs convective CFL only", ["run"] + PAIR_COLS, notes=[PAIR_NOTE])
    if S["quick"]:
        sec.notes.append(f"--quick: C4 ends at t = {QUICK_C4_THESIS_END} s in both modes (viscous CFL 1 multiplies the steps).")
    pairs = [("C4", c4_run(G("thesis_c4"), "base" + t, end), c4_run(G("thesis_c4"), "vcfl1" + t, end + ["time.viscous_cfl=1"])),
             ("a05 DP", crit_run("a05", G("thesis_a05")), crit_run("a05", G("thesis_a05"), "DP", ["time.viscous_cfl=1"], "_vcfl1"))]
    profiles = []
    for label, a, b in pairs:
        ch, d, ff, pa, pb = pair_rows(sec, a, b, 0.1)
        profiles.append((pa, pb))
        sec.claims.append(Claim(f"{label}: steps with viscous CFL 1 / default", f"{b.s['steps']} / {a.s['steps']} = {b.s['steps'] / a.s['steps']:.1f}; "
                                f"wall {b.s['wall_time_s']:.0f} / {a.s['wall_time_s']:.0f} s", "report (thesis dt ~ 1e-6-3e-6 s)", None))
        x, z_a, dz = where_largest(pb, pa)
        sec.claims.append(Claim(f"{label}: final pile difference (max dz/h0)", f"{pct(d[0])} (runout {pct(ch)}; "
                                f"{pct(ff)} where both piles are >= 1.5 cells thick; the largest at x = {x:.3f} m, z_s "
                                f"{1000 * z_a:.1f} mm by default, {1000 * (z_a + dz):.1f} mm with viscous CFL 1)",
                                "< 1 %", d[0] < 0.01))
    # is the default's difference a time-step error that shrinks with dt? CFL 0.05 and 0.005 in between
    mids = {"C4": lambda c: c4_run(G("thesis_c4"), f"cfl{c}" + t, end + [f"time.cfl={c}"]),
            "a05 DP": lambda c: crit_run("a05", G("thesis_a05"), "DP", [f"time.cfl={c}"], f"_cfl{c}")}
    for (label, a, b), (pa, pb) in zip(pairs, profiles):
        mid = [mids[label](c) for c in (0.05, 0.005)]
        runs, profs = [a] + mid, [pa] + [profile(m) for m in mid]
        dz = [shape_difference(p, pb, 0.1)[0] for p in profs]
        ff = [film_free_difference(p, pb, 0.1, film(b)) for p in profs]
        sec.claims.append(Claim(f"{label}: CFL 0.5 / 0.05 / 0.005 against viscous CFL 1",
                                "mean dt " + " / ".join(f"{r.s['dt']['mean']:.3g}" for r in runs + [b]) + " s; runout "
                                + " / ".join(f3(r.probe["runout"]) for r in runs + [b]) + " m; max dz/h0 against the "
                                "viscous-CFL-1 pile " + " / ".join(pct(x) for x in dz) + " (" + " / ".join(pct(x) for x in ff)
                                + " where both are >= 1.5 cells thick)", "report (does the difference shrink as dt does?)", None))
    plot_profiles("thesis_mode", [(r.name, p, {}) for (_, a, b), pp in zip(pairs, profiles) for r, p in zip((a, b), pp)],
                  "viscous CFL 1 vs default")
    return sec


def nu_max():
    sec = Section("nu_max of the mu(I) viscosity, C4 (Fig. II.16)", ["run"] + RUN_COLS + ["nu_max m2/s", "runout m", "height m", "profile height m"])
    runs = []
    for x in (1.0, 0.1, 0.01):
        ov = [] if x == 1.0 else [('materials.sand.viscosity={model="mu_I", mu1=0.595, mu2=0.895, I0=0.25, d=1e-3, '
                                   f'rho_s=1430.0, nu_min=1e-4, nu_max={x}}}')]
        r = c4_run(G("coarse_c4"), "base" if x == 1.0 else f"numax{x:g}", ov)
        runs.append(r)
        sec.rows.append([r.name] + r.cols() + [x, f3(r.probe["runout"]), f3(r.probe["height"]), f3(runout_and_height(profile(r))[1])])
    ro, hh = [r.probe["runout"] for r in runs], [r.probe["height"] for r in runs]
    sec.claims.append(Claim("lower nu_max: longer runout", " > ".join(f3(v) for v in ro[::-1]), "runout(0.01) > runout(0.1) > runout(1)", ro[2] > ro[1] > ro[0]))
    sec.claims.append(Claim("lower nu_max: flatter pile", " < ".join(f3(v) for v in hh[::-1]), "height(0.01) < height(0.1) < height(1)", hh[2] < hh[1] < hh[0]))
    plot_profiles("nu_max", [(f"nu_max {x}", profile(r), {}) for x, r in zip((1.0, 0.1, 0.01), runs)], "C4: nu_max")
    return sec


def smooth_base():
    sec = Section("Smooth base mu_wall = 0.317 vs no-slip, C4 (Fig. II.21)", ["run"] + RUN_COLS + ["runout m", "height m"])
    a, b = c4_run(G("coarse_c4")), c4_run(G("coarse_c4"), "noslip", ['boundaries.y_lo={type="no_slip"}'])
    # the thesis puts mu_wall "at smooth surfaces": the back wall of the box is as smooth as its base
    c = c4_run(G("coarse_c4"), "backwall", ['boundaries.x_lo={type="no_slip", mu_wall=0.317}'])
    for r in (a, b, c):
        sec.rows.append([r.name] + r.cols() + [f3(r.probe["runout"]), f3(r.probe["height"])])
    sec.claims.append(Claim("smooth base runs out further", f"{f3(a.probe['runout'])} m vs no-slip {f3(b.probe['runout'])} m "
                            f"({pct(rel(a.probe['runout'], b.probe['runout']))})", "runout longer with mu_wall (sec. II.3.3)", a.probe["runout"] > b.probe["runout"]))
    sec.claims.append(Claim("mu_wall on the back wall (x = 0) as well as on the base",
                            f"runout {f3(c.probe['runout'])} vs {f3(a.probe['runout'])} m ({rel(c.probe['runout'], a.probe['runout']):.1e} relative), "
                            f"height {f3(c.probe['height'])} vs {f3(a.probe['height'])} m, settled after {settle_time(c):.3f} / {settle_time(a):.3f} s",
                            "report (does the friction of the smooth back wall matter?)", None))
    plot_profiles("smooth_base", [("mu_wall 0.317", profile(a), {}), ("no-slip", profile(b), {})], "C4: base friction")
    return sec


DP_MU1 = 'materials.sand.viscosity={model="drucker_prager", mu=0.595, nu_min=1e-4, nu_max=1.0}'
NO_SLIP_BASE = 'boundaries.y_lo={type="no_slip"}'
FACE_VISC_BASE = 'boundaries.y_lo={type="no_slip", mu_wall=0.317, wall_law="face_viscosity"}'


def thick_end(p, h):
    """Largest x (m) where the pile's surface z_s is at least h (m) high."""
    i = np.flatnonzero(np.nan_to_num(p["z_surface"]) >= h)
    return float(p["x"][i.max()]) if i.size else float("nan")


def friction_models():
    """Fig. II.21a: mu(I) or a constant friction mu1 in the bulk, on a rough (no-slip) or a
    smooth (mu_wall) base, the smooth base with either wall law, at the thesis resolution."""
    sec = Section("Bulk and base friction, C4 (Fig. II.21a)", ["run"] + RUN_COLS + ["bulk", "base", "runout m", "height m",
                                                                                   "x where h >= 1 cm", "runout at 0.4 s / final", "settled at s"])
    cells = G("timing_c4")
    runs = {("mu(I)", "no-slip"): c4_run(cells, "noslip", [NO_SLIP_BASE]),
            ("mu(I)", "mu_wall, coulomb"): c4_run(cells),
            ("mu(I)", "mu_wall, face_viscosity"): c4_run(cells, "facevisc", [FACE_VISC_BASE]),
            ("mu1", "no-slip"): c4_run(cells, "DPmu1_noslip", [DP_MU1, NO_SLIP_BASE]),
            ("mu1", "mu_wall, coulomb"): c4_run(cells, "DPmu1", [DP_MU1]),
            ("mu1", "mu_wall, face_viscosity"): c4_run(cells, "DPmu1_facevisc", [DP_MU1, FACE_VISC_BASE])}
    prof = {k: profile(r) for k, r in runs.items()}
    ends = {k: thick_end(p, 0.01) for k, p in prof.items()}
    for (bulk, base), r in runs.items():
        d = series(r, "runout")
        sec.rows.append([r.name] + r.cols() + [bulk, base, f3(r.probe["runout"]), f3(r.probe["height"]), f3(ends[bulk, base]),
                                               f"{np.interp(0.4, d[:, 0], d[:, 1]) / d[-1, 1]:.3f}", f"{settle_time(r):.3f}"])
    sec.notes.append("bulk mu(I): the example's mu(I) (mu1 0.595, mu2 0.895); mu1: Drucker-Prager with the constant mu = mu1 = 0.595. "
                     "The wall laws (boundaries.*.wall_law): `coulomb`, the shear stress mu_wall p_w at any sliding speed; "
                     "`face_viscosity`, the thesis' finite-volume form, the wall face's kinematic viscosity mu_wall p_w / (2 rho ||D||) "
                     "truncated to the slide's [nu_min, nu_max] = [1e-4, 1] m2/s and mixed by volume fraction like the bulk viscosity (I.37), "
                     "so a partly filled wall cell slides on its sand fraction of mu_wall p_w. At nu_min the wall shear is at least "
                     "2 rho nu_min u / dz (160 Pa per m/s at dz = 1.79 mm), which outweighs mu_wall p_w where the slide is fast "
                     "and thin, e.g. 44 Pa under 1 cm of sand.")
    ro = {k: r.probe["runout"] for k, r in runs.items()}
    mi, c = ("mu(I)", "mu1"), ("no-slip", "mu_wall, coulomb", "mu_wall, face_viscosity")
    order = (ro[mi[0], c[0]] < ro[mi[1], c[0]] and all(ro[b, w] > ro[b, c[0]] for b in mi for w in c[1:])
             and all(ro[mi[1], w] > ro[mi[0], w] for w in c[1:]))
    sec.claims.append(Claim("Fig. II.21a order: mu(I) runs out less than mu1, a smooth base further than a rough one",
                            ", ".join(f"{b} {w} {f3(ro[b, w])}" for b in mi for w in c) + " m",
                            "mu(I) rough < mu1 rough; smooth > rough for both bulk laws and both wall laws", order))
    for w in c[1:]:
        dev = rel(ro[mi[0], w], ro[mi[1], c[0]])
        sec.claims.append(Claim(f"mu(I) on the smooth base ({w.split(', ')[1]}) vs mu1 on the rough base", f"{pct(dev)}",
                                "< 2 % (sec. II.3.3: mu(I)'s extra friction 'compensates for the reduced basal friction quite exactly')",
                                abs(dev) < 0.02))
    sec.claims.append(Claim("where the pile is >= 1 cm thick: mu(I) on the smooth base vs mu1 on the rough base",
                            " / ".join(f"{f3(ends[mi[0], w])}" for w in c[1:]) + f" vs {f3(ends[mi[1], c[0]])} m ("
                            + " / ".join(pct(rel(ends[mi[0], w], ends[mi[1], c[0]])) for w in c[1:]) + "; coulomb / face_viscosity)",
                            "report (the bases differ mostly in a sliding tail thinner than 1 cm, see the plot)", None))
    # the face-viscosity law's floor scales with 1/dz: its runout keeps changing as the grid is refined
    grid_runs = [c4_run(g, "facevisc", [FACE_VISC_BASE]) for g in G("grid_c4")[:2]] + [runs["mu(I)", c[2]]]
    base_runs = [c4_run(g) for g in G("grid_c4")[:2]] + [runs["mu(I)", c[1]]]
    sec.claims.append(Claim("runout on the three C4 grids, face_viscosity vs coulomb",
                            " / ".join(f3(r.probe["runout"]) for r in grid_runs) + " m vs " + " / ".join(f3(r.probe["runout"]) for r in base_runs)
                            + f" m (change between the two finest: {pct(rel(grid_runs[2].probe['runout'], grid_runs[1].probe['runout']))} vs "
                            f"{pct(rel(base_runs[2].probe['runout'], base_runs[1].probe['runout']))})",
                            "report (a wall law with a 1/dz floor does not converge with the grid)", None))
    plot_profiles("friction_models", [(f"{b}, {w}", prof[b, w], {"ls": ls, "color": col})
                                      for b, col in zip(mi, ("tab:blue", "tab:red"))
                                      for w, ls in zip(c, ("-", "--", ":"))], "C4: bulk and base friction")
    return sec


def c4_timing():
    sec = Section("Run time and end of the collapse", ["run"] + RUN_COLS + ["compile s", "step s", "mean dt s", "ms / step", "settled at s"])
    c4, a05 = c4_run(G("timing_c4")), crit_run("a05", G("a05"))
    for r in (c4, a05):
        s = r.s
        sec.rows.append([r.name] + r.cols() + [f"{s['compile_time_s']:.1f}", f"{s['step_time_s']:.0f}", f"{s['dt']['mean']:.3g}",
                         f"{1000 * s['step_time_s'] / s['steps']:.1f}", f"{settle_time(r):.3f}"])
    ours = c4.s["wall_time_s"] / 3600 * OUR_CORES
    thesis = THESIS_C4_HOURS * THESIS_C4_CORES
    sec.notes.append(f"{os.cpu_count()} CPUs visible. Core-hours assume {OUR_CORES} cores for our runs"
                     + (" (--quick: C4 is not at the thesis resolution, the ratio is not comparable)." if S["quick"] else "."))
    sec.claims.append(Claim(f"C4 {c4.s['cells'][0]}x{c4.s['cells'][1]}, {c4.s['sim_time_s']:g} s: core-hours thesis / ours",
                            f"{thesis:.1f} / {ours:.3f} = {thesis / ours:.0f}x (wall {c4.s['wall_time_s']:.0f} s, {c4.s['steps']} steps, "
                            f"mean dt {c4.s['dt']['mean']:.3g} s vs ~3e-6 s)", "6.9 h on 8 cores at 288x112", None))
    sec.claims.append(Claim(f"a05 {a05.s['cells'][0]}x{a05.s['cells'][1]}: steps", f"{a05.s['steps']} (mean dt {a05.s['dt']['mean']:.3g} s, "
                            f"wall {a05.s['wall_time_s']:.0f} s)", "thesis dt ~ 1e-6 s, i.e. ~5e5 steps for 0.5 s", None))
    for label, r, target, lo, hi in (("C4", c4, "about 0.4 s", 0.3, 0.5), ("a05", a05, "about 0.35 s", 0.25, 0.45)):
        ts = settle_time(r)
        sec.claims.append(Claim(f"{label}: runout within 1 mm of its final value after", f"{ts:.3f} s", f"{target} ({lo}-{hi} s)", lo <= ts <= hi))
    # the same end without the toe's film: the FRONT_H front in the output frames (every 0.1 s)
    fr = np.array([(t, front_at_thickness(profile(c4, t), FRONT_H)) for t, _ in read_pvd(c4.out / "fields.pvd")])
    late = fr[fr[:, 0] >= 0.4 - 1e-9]
    sec.claims.append(Claim(f"C4: front where the deposit is >= {1000 * FRONT_H:g} mm thick, from t = 0.4 s to the end",
                            " / ".join(f"{f3(x)}" for x in late[:, 1]) + f" m at t = {late[0, 0]:.1f} ... {late[-1, 0]:.1f} s "
                            f"(largest distance from the final {1000 * np.max(np.abs(late[:, 1] - fr[-1, 1])):.1f} mm)",
                            "report (does the pile, without its film, end by 0.4 s?)", None))
    # a second measure of the end: the slide's kinetic energy (same case plus an energy probe)
    energy = with_probe("c4", {"name": "sand_energy", "type": "integral", "component": "sand", "quantity": "kinetic_energy"})
    ke = c4_run(G("timing_c4"), "energy", [energy])
    d = series(ke, "sand_energy")
    peak, t_peak, t_end = energy_end(d)
    at = {t: float(np.interp(t, d[:, 0], d[:, 1])) / peak for t in (0.4, 0.5)}
    same = rel(ke.probe["runout"], c4.probe["runout"])
    sec.claims.append(Claim("C4: slide kinetic energy below 1 % of its peak after",
                            f"{t_end:.3f} s (peak {peak:.3g} J/m at {t_peak:.3f} s; {100 * at[0.4]:.1f} % of it left at 0.4 s, "
                            f"{100 * at[0.5]:.1f} % at 0.5 s; runout of this run vs the one above: {100 * same:.2g} % apart)",
                            "report (a second measure of 'the collapse takes about 0.4 s')", None))
    # the same measure on the rough base and with the thesis' wall law: is the late end the smooth base's?
    ends = {"mu_wall, coulomb": (t_end, at[0.4])}
    for base, tag_, ov in (("no-slip", "noslip_energy", NO_SLIP_BASE), ("mu_wall, face_viscosity", "facevisc_energy", FACE_VISC_BASE)):
        r = c4_run(G("timing_c4"), tag_, [ov, energy])
        e = series(r, "sand_energy")
        pk, _, te = energy_end(e)
        ends[base] = (te, float(np.interp(0.4, e[:, 0], e[:, 1])) / pk)
    sec.claims.append(Claim("C4: slide kinetic energy below 1 % of its peak, by base",
                            "; ".join(f"{b} {te:.3f} s ({100 * left:.1f} % left at 0.4 s)" for b, (te, left) in ends.items()),
                            "report (which base ends the collapse by about 0.4 s?)", None))
    # does the air's motion keep the toe creeping? the same grid with 100x more viscous air
    base_mid, air = c4_run(G("grid_c4")[1]), c4_run(G("grid_c4")[1], "air100", ['materials.air.viscosity={model="newtonian", nu=1.48e-3}'])
    sec.claims.append(Claim(f"C4 {base_mid.s['cells'][0]}x{base_mid.s['cells'][1]}: air nu 1.48e-5 vs 1.48e-3 m2/s",
                            f"runout settled after {settle_time(base_mid):.3f} / {settle_time(air):.3f} s, final runout {f3(base_mid.probe['runout'])} / "
                            f"{f3(air.probe['runout'])} m ({pct(rel(air.probe['runout'], base_mid.probe['runout']))}), largest runout before the end "
                            f"{f3(series(base_mid, 'runout')[:, 1].max())} / {f3(series(air, 'runout')[:, 1].max())} m",
                            "report (is the late settling the air's doing?)", None))
    return sec


def c4_pressure():
    """Fig. II.8 without its experimental line: total pressure (the two-component model's
    effective pressure, II.34), velocity and the surface alpha_s = 0.5 during the collapse, and
    the final pile's pressure against its weight."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = c4_run(G("timing_c4"))
    times = (0.1, 0.2, 0.4, None)
    sec = Section("Total pressure during the collapse, C4 (Fig. II.8)", ["t s", "max p Pa", "max |u| m/s (sand)", "sand cells"])
    rho, g = r.case.materials["sand"].density, abs(r.case.gravity[1])
    fig, axes = plt.subplots(len(times), 1, figsize=(7, 2.0 * len(times)), layout="constrained", sharex=True)
    for ax, t in zip(axes, times):
        tt, (xn, zn), f = frame(r, t)
        xc, zc = 0.5 * (xn[1:] + xn[:-1]), 0.5 * (zn[1:] + zn[:-1])
        sand = f["alpha.sand"] > 0.5
        speed = np.hypot(f["u"][0], f["u"][1])
        sec.rows.append([f"{tt:.2f}", f"{f['p'][sand].max():.0f}", f"{speed[sand].max():.3f}", int(sand.sum())])
        pm = ax.pcolormesh(xn, zn, np.ma.masked_where(~sand, f["p"]).T, cmap="viridis", vmin=0, vmax=rho * g * 0.1, shading="flat")
        ax.contour(xc, zc, f["alpha.sand"].T, levels=[0.5], colors="k", linewidths=1)
        k = max(1, len(xc) // 36)
        X, Z = np.meshgrid(xc[::k], zc[::k], indexing="ij")
        m = sand[::k, ::k]
        ax.quiver(X[m], Z[m], f["u"][0][::k, ::k][m], f["u"][1][::k, ::k][m], scale=8, width=0.002)
        ax.set(ylabel="z [m]", title=f"t = {tt:.2f} s", aspect="equal", xlim=(0, 0.5), ylim=(0, 0.12))
    axes[-1].set_xlabel("x [m]")
    fig.colorbar(pm, ax=axes, label="total pressure p [Pa]", shrink=0.6)
    fig.savefig(png("c4_pressure"), dpi=120)
    plt.close(fig)
    # the pile at rest (the last frame, still in f): the pressure at the first cell centre over the
    # weight of the column above it
    dz = zn[1] - zn[0]
    h = f["alpha.sand"].sum(axis=1) * dz
    cols = h > 0.2 * h.max()  # the pile, not its thin toe
    ratio = f["p"][cols, 0] / (rho * g * (h[cols] - 0.5 * dz))
    sec.notes.append(f"`collapses_c4_pressure.png` ({r.name}): p inside the slide (alpha_s > 0.5) on a 0 ... rho g H = "
                     f"{rho * g * 0.1:.0f} Pa scale, velocity arrows, the surface alpha_s = 0.5. There is no experimental "
                     "pile here to draw beside it (Fig. II.8's dashed line).")
    sec.claims.append(Claim("final pile: base pressure over the weight of the column above (rho g (h - dz/2))",
                            f"median {np.median(ratio):.3f}, {ratio.min():.3f} ... {ratio.max():.3f} over the {int(cols.sum())} columns "
                            f"thicker than 20 % of the peak", "report (1 = lithostatic; a heap at rest carries part of its weight "
                            "by shear between columns)", None))
    return sec


def runout_scaling():
    """C4's column at three aspect ratios (L = 0.2 m, H = 0.05 / 0.1 / 0.2 m, 1 s): the exponents of
    (l_inf - L)/L and H/h_inf in a, against the power laws Balmforth & Kerswell (2005) fitted to
    their experiments. Their constants are material dependent and not public here; the exponents
    are the part of Fig. II.8's experiment this project can compare with."""
    cells = G("scaling_c4")
    sec = Section("Runout scaling over the aspect ratio, C4 material (Balmforth & Kerswell 2005)",
                  ["run"] + RUN_COLS + ["a = H/L", "runout m", "(l - L)/L", f"front h >= {1000 * FRONT_H:g} mm, m", "height m", "H/h"],
                  notes=[f"Domain 0.8 x 0.24 m, {cells[0]}x{cells[1]} cells, the C4 case otherwise (mu(I), mu_wall = 0.317 on the "
                         "base), run to 1 s. Exponents by least squares over the three aspect ratios."])
    L, pts, rough, fronts = 0.2, [], [], []
    for H in SCALING_H:
        ov = ["domain.hi=[0.8,0.24]", f"initial.regions.0.hi=[0.2,{H}]", "time.end=1.0"]
        r = c4_run(cells, f"H{H:g}", ov)
        a, lr, hr = H / L, (r.probe["runout"] - L) / L, H / r.probe["height"]
        pts.append((a, lr, hr))
        fronts.append(front_at_thickness(profile(r), FRONT_H))
        sec.rows.append([r.name] + r.cols() + [f"{a:g}", f3(r.probe["runout"]), f3(lr), f3(fronts[-1]), f3(r.probe["height"]), f3(hr)])
        # the same with a rough (no-slip) base: is the steep exponent the smooth base's sliding?
        q = c4_run(cells, f"H{H:g}_noslip", ov + ['boundaries.y_lo={type="no_slip"}'])
        rough.append((q.probe["runout"] - L) / L)
        sec.rows.append([q.name] + q.cols() + [f"{a:g}", f3(q.probe["runout"]), f3(rough[-1]),
                                                f3(front_at_thickness(profile(q), FRONT_H)), f3(q.probe["height"]),
                                                f3(H / q.probe["height"])])
    la, lr, lh = (np.log(np.array(v)) for v in zip(*pts))
    n, m = np.polyfit(la, lr, 1)[0], np.polyfit(la, lh, 1)[0]
    n_rough = np.polyfit(la, np.log(rough), 1)[0]
    n_front = np.polyfit(la, np.log((np.array(fronts) - L) / L), 1)[0]
    sec.claims.append(Claim(f"runout exponent from the front where the deposit is >= {1000 * FRONT_H:g} mm thick (mu_wall base)",
                            f"{n_front:.2f}", "report (without the toe's film, see the grid study)", None))
    sec.claims.append(Claim("runout exponent with a no-slip base instead of mu_wall = 0.317", f"{n_rough:.2f}",
                            "report (does the smooth base's sliding set the exponent?)", None))
    sec.claims.append(Claim("runout exponent n in (l_inf - L)/L ~ a^n", f"{n:.2f}",
                            "report (B&K: " + ", ".join(f"{k} {v:g} +- {e:g}" for k, (v, e) in BK_RUNOUT.items()) + ")", None))
    sec.claims.append(Claim("height exponent m in H/h_inf ~ a^m", f"{m:.2f}",
                            "report (B&K: " + ", ".join(f"{k} {v:g}" for k, v in BK_HEIGHT.items()) + ")", None))
    sec.notes.append("Caveats: B&K's exponents are fits over their whole range of aspect ratios (the abstract quoted here "
                     "does not give that range) and four materials; below a ~ 0.7 part of the column's top stays in place "
                     f"(H/h = {pts[0][2]:.3f} at a = {pts[0][0]:g} here), so the height exponent over a <= 1 is not comparable "
                     "with theirs. The runout exponent is the comparable one; local exponents between neighbouring aspect "
                     f"ratios here: {np.log(pts[1][1] / pts[0][1]) / np.log(2):.2f} (a = 1/4 to 1/2), "
                     f"{np.log(pts[2][1] / pts[1][1]) / np.log(2):.2f} (1/2 to 1).")
    return sec


def reproducibility():
    """Rerun three small runs with this code and compare them with the runs the report reads
    (reused when their case.toml is unchanged, possibly computed by an earlier version of the
    code whose solvers rounded differently): are the cached numbers still this code's?"""
    sec = Section("Reproducibility: three runs redone with this code", ["run", "reused", "steps then / now", "runout diff m",
                                                                         "height diff m", "max abs d alpha", "max abs d u m/s",
                                                                         "max abs d p / max p"])
    sec.notes.append("Each run is recomputed into `_repro/` and its final state (checkpoint.npz) compared with the run "
                     "the report uses. The solvers are deterministic run to run on one machine; a change of the code "
                     "that only moves round-off shows here as differences near 1e-12, far below the printed digits.")
    worst = 0.0
    for r in (c4_run((48, 20)), crit_run("a05", (60, 24), "DP"), crit_run("a05", (120, 48), "MN")):
        out = S["out"] / "_repro" / r.name
        print(f"  redoing {r.name} ...", flush=True)
        s2 = run_case(r.case, out, progress=False)
        a, b = np.load(r.out / "checkpoint.npz"), np.load(out / "checkpoint.npz")
        du = max(float(np.max(np.abs(a[k] - b[k]))) for k in ("u0", "u1"))
        dp = float(np.max(np.abs(a["p"] - b["p"])) / np.max(np.abs(a["p"])))
        dr = abs(r.s["probes"]["runout"] - s2["probes"]["runout"])
        dh = abs(r.s["probes"]["height"] - s2["probes"]["height"])
        worst = max(worst, dr, dh)
        sec.rows.append([r.name, "yes" if r.cached else "no (both runs from this code)", f"{r.s['steps']} / {s2['steps']}",
                         f"{dr:.1e}", f"{dh:.1e}", f"{float(np.max(np.abs(a['alpha'] - b['alpha']))):.1e}", f"{du:.1e}", f"{dp:.1e}"])
    sec.claims.append(Claim("largest runout or height difference, reused run vs this code", f"{worst:.1e} m",
                            "report (the tables print 4 digits, i.e. 0.1 mm and coarser)", None))
    return sec


def pressure_modes():
    """Sec. II.8.3's pressure oscillations at C4's finest grid: the default step, the predicted
    pressure gradient and the lagged step at CFL 0.5 to the end, and at CFL 0.1 to 0.25 s."""
    fine, finer = G("grid_c4")[-1], G("grid_c4")[-2]
    sec = Section("Pressure oscillations at C4's finest grid (sec. II.8.3)",
                  ["run"] + RUN_COLS + ["cfl", "end s", "runout m", "max dz/h0 vs default", "p noise median (max)",
                                        "slip-line cells, median (max) per frame"])
    vp0, short = vp(0), ["time.end=0.25", "output.every=0.05", "time.cfl=0.1"]
    full = [("default", c4_run(fine)), ("predicted pressure gradient", c4_run(fine, "ppg", PPG)),
            ("lagged", c4_run(fine, "vp0", vp0))]
    small = [("default", c4_run(fine, "cfl0.1_end0.25", short)),
             ("predicted pressure gradient", c4_run(fine, "ppg_cfl0.1_end0.25", PPG + short)),
             ("lagged", c4_run(fine, "vp0_cfl0.1_end0.25", vp0 + short)),
             (f"lagged {finer[0]}x{finer[1]}", c4_run(finer, "vp0_cfl0.1_end0.25", vp0 + short))]
    ref = profile(full[0][1])
    for _, r in full + small:
        d = shape_difference(profile(r), ref, 0.1)[0] if r.s["sim_time_s"] == full[0][1].s["sim_time_s"] else np.nan
        sec.rows.append([r.name] + r.cols() + [f"{r.case.time.cfl:g}", f"{r.s['sim_time_s']:g}", f3(r.probe["runout"]),
                                               "" if np.isnan(d) else pct(d), "%.2f (%.2f)" % r.p_noise,
                                               "%g (%g)" % r.slip_lines])
    sec.notes.append("p noise as in the runs table: the rms of the summed second differences of p inside the slide "
                     "over rho g dz, median (max) over the frames after t = 0. A persistent grid-scale mode shows "
                     "as a diagonal line of cells at negative pressure and nu_min, a slip line the pile then fails along. "
                     "Slip-line cells (`slip_line_cells`): slide cells with ||D|| > 0.1 /s above twice their face "
                     "neighbours' mean, i.e. on lines one cell wide, per output frame after t = 0 (of about 2000 "
                     "moving cells at 288x112).")
    med = full[0][1].p_noise[0]
    sec.claims.append(Claim(f"default step at CFL 0.5, {fine[0]}x{fine[1]}: p noise median", f"{med:.2f}", "< 1",
                            bool(med < 1)))
    for label, r in full[1:]:
        sec.claims.append(Claim(f"{label} at CFL 0.5: p noise median (max), pile against the default",
                                "%.2f (%.2f); " % r.p_noise + f"max dz/h0 {pct(shape_difference(profile(r), ref, 0.1)[0])}, "
                                f"runout {f3(r.probe['runout'])} vs {f3(full[0][1].probe['runout'])} m", "report", None))
    sec.claims.append(Claim("CFL 0.1 to t = 0.25 s: p noise median (max)", "; ".join(
        f"{label} " + "%.2f (%.2f)" % r.p_noise for label, r in small), "report (a mode that only smaller steps "
        "let grow, and only the finer grid)", None))
    m = full[0][1].case.materials["sand"].viscosity
    C = barker_gray_C(np.logspace(-8, 2, 2001), m["mu1"], m["mu2"], m["I0"])
    sec.claims.append(Claim("well-posedness of C4's mu(I) (Barker et al. 2015, C < 0 is well-posed)",
                            f"C >= {C.min():.3f} over I = 1e-8 ... 1e2: ill-posed at every I, so nothing bounds the "
                            "growth of grid-scale modes but the discretisation (the thesis expected them under "
                            "refinement, sec. I.5)", "report", None))
    return sec


CELL_LODE = ['physics.lode_strain_rate="cell"']


def lode_strain_rate():
    """MC and MN with the Lode angle from the filtered strain rate (the default since
    2026-12-17) against the cell's own (before): slip lines one cell wide, pressure roughness
    and the shape difference to DP, on each criteria case's grid."""
    sec = Section("Lode angle from the filtered or the cell strain rate (MC, MN)",
                  ["run"] + RUN_COLS + ["Lode strain rate", "runout m", "max dz/h0 vs DP", "L1(h) vs DP", "p noise median (max)",
                                        "slip-line cells at 0.1 s"])
    sec.notes.append("physics.lode_strain_rate: \"filtered\" smooths the cell strain rate by (1/4, 1/2, 1/4) along each axis "
                     "before its Lode angle sets the MC / MN yield factor (||D|| and p stay the cell's); \"cell\" takes the "
                     "cell's own MAC strain rate. Slip-line cells (`slip_line_cells`): slide cells with ||D|| > 0.1 /s above "
                     "twice the mean of their face neighbours, of all such cells: a line one cell wide. Wall times are "
                     "of separate runs on a shared host (a05_300x120_MC shared its core with a test run); from the same "
                     "state a step costs the same with either (a2 160x120 MC: 93.7 / 93.2 ms cell / filtered, medians "
                     "of 6 interleaved batches, benchmarks/RESULTS.md).")
    for key in ("a05", "a2", "ring"):
        cells, h0 = G(key), CASES[key][1]
        dp = crit_run(key, cells, "DP")
        ref = profile(dp)
        diffs = {}
        for label, r in [("DP", dp)] + [(f"{c} {lsr}", crit_run(key, cells, c, *(([], "") if lsr == "filtered" else (CELL_LODE, "_cell"))))
                                        for c in ("MC", "MN") for lsr in ("cell", "filtered")]:
            d = shape_difference(profile(r), ref, h0, axisymmetric=True)
            _, _, f = frame(r, 0.1)
            n, of = slip_line_cells(f["D_norm"], f["alpha.sand"])
            diffs[label] = d
            sec.rows.append([r.name] + r.cols() + ["" if label == "DP" else label.split()[1], f3(r.probe["runout"]),
                                                   "" if label == "DP" else pct(d[0]), "" if label == "DP" else pct(d[1]),
                                                   "%.2f (%.2f)" % r.p_noise, f"{n} / {of}"])
        sec.claims.append(Claim(f"{key} {cells[0]}x{cells[1]}: shapes MC / MN vs DP (max dz/h0), cell -> filtered",
                                f"MC {pct(diffs['MC cell'][0])} -> {pct(diffs['MC filtered'][0])}, "
                                f"MN {pct(diffs['MN cell'][0])} -> {pct(diffs['MN filtered'][0])}",
                                "report (the criteria sections carry the claims, with the default)", None))
    return sec


PRESSURE_N = ['physics.wall_normal_stress="pressure"']


def grid_changes(runs, front: dict) -> str:
    """"NX->NX': runout change / front change" for each grid to the next; ``front``: run name -> m."""
    return ", ".join(f"{x.s['cells'][0]}->{y.s['cells'][0]}: {pct(rel(x.probe['runout'], y.probe['runout']))} / "
                     f"{pct(rel(front[x.name], front[y.name]))}" for x, y in zip(runs, runs[1:]))


def film_pressure_ratio(r: Run, t=0.4):
    """Median over the toe's film columns (5-10 mm thick, beyond x = 0.25 m) at time t of the wall
    pressure p_w = p + rho g dz/2 of the bottom row over the film's weight rho_sand g h."""
    _, (xn, zn), f = frame(r, t)
    dz, g = zn[1] - zn[0], float(np.linalg.norm(r.case.physics.gravity))
    x = 0.5 * (xn[1:] + xn[:-1])
    h = pile_profile(x, zn, f["alpha.sand"])["h"]
    on = (h >= 0.005) & (h <= 0.010) & (x > 0.25)
    pw = f["p"][:, 0] + f["rho"][:, 0] * g * dz / 2
    return float(np.median(pw[on] / (r.case.materials["sand"].density * g * h[on]))) if on.any() else float("nan")


def wall_normal_stress():
    """C4's Coulomb base with the normal traction (p - 2 eta D_nn, the default since 2026-12-17)
    against the wall pressure p alone (before), on the grid-study grids: runout, 5 mm front, end."""
    sec = Section("Coulomb base: normal traction vs pressure (C4)",
                  ["run"] + RUN_COLS + ["normal stress", "runout m", f"front h >= {1000 * FRONT_H:g} mm, m", "height m",
                                        "settled at s", "max dz/h0 vs pressure", "film p_w / (rho g h) at 0.4 s"])
    mu = load_case(examples_dir() / f"{CASES['c4'][0]}.toml").boundaries.y_lo.mu_wall
    sec.notes.append(
        "The Coulomb wall law takes tau = mu_wall sigma_n. With physics.wall_normal_stress = \"pressure\" sigma_n was the "
        "wall pressure p_w; \"traction\" takes the normal traction p_w - 2 eta D_nn (D_nn: the wall cell's strain rate "
        "normal to the wall). They differ where the slide stretches as it slides: a yielding film in extension has "
        "2 eta |D_nn| = mu p, so p = rho g (h - z) / (1 + mu) and, with mu(I)'s mu ~ 0.6, the base felt about 0.63 of "
        f"the film's weight. The \"pressure\" runs are those made before the option existed (renamed *_pressure). mu_wall = {mu}.")
    grids = G("grid_c4") + G("grid_c4_finer")
    pairs = [(c4_run(c, "pressure", PRESSURE_N), c4_run(c)) for c in grids]
    prof = {r.name: profile(r) for pr in pairs for r in pr}
    front = {n: front_at_thickness(p, FRONT_H) for n, p in prof.items()}
    ratio = {r.name: film_pressure_ratio(r) for pr in pairs for r in pr}
    for a, b in pairs:
        for label, r in (("pressure", a), ("traction", b)):
            sec.rows.append([r.name] + r.cols() + [label, f3(r.probe["runout"]), f3(front[r.name]),
                                                   f3(r.probe["height"]), f"{settle_time(r):.3f}",
                                                   "" if r is a else pct(shape_difference(prof[r.name], prof[a.name], 0.1)[0]),
                                                   f"{ratio[r.name]:.3f}"])
    sec.claims.append(Claim("film wall pressure over its weight at 0.4 s, \"pressure\" runs", " / ".join(
        f"{ratio[a.name]:.3f}" for a, _ in pairs) + f" (1 / (1 + mu) = {1 / 1.6:.3f} for mu = 0.6)",
        "report (the friction the toe's film slid on, as a share of mu_wall rho g h)", None))
    for label, k in (("pressure", 0), ("traction", 1)):
        runs = [pr[k] for pr in pairs]
        sec.claims.append(Claim(f"{label}: runout / {1000 * FRONT_H:g} mm front, change each grid to the next; settled at",
                                grid_changes(runs, front) + "; " + " / ".join(f"{settle_time(r):.3f}" for r in runs) + " s",
            "report (the grid claims are in the grid study, with the default)", None))
    return sec


# the smallest round mu_inf for which C4's mu(I) (Table II.1) has a well-posed window at all
# (the threshold is mu_inf = 0.2175); it adds 0.03 to mu at I = 0.3, C4's largest inertial numbers
BG_MU_INF = 0.3


def regularised_override():
    """C4's sand as Barker & Gray's (2017) partially regularised mu(I): the example's mu1, mu2,
    I0, d, rho_s and truncation, plus mu_inf = BG_MU_INF and their alpha = 1.9 (the default)."""
    m = dict(load_case(examples_dir() / f"{CASES['c4'][0]}.toml").materials["sand"].viscosity)
    m.update(model="mu_I_regularised", mu_inf=BG_MU_INF)
    return [f"materials.sand.viscosity={_inline(m)}"]


def regularised_mu_i():
    """Sec. I.5 expected mesh-dependent instabilities under refinement and named the remedy:
    Barker & Gray's (2017) regularised friction. C4 on the grid-study grids (and the finer one)
    and at CFL 0.1 with mu(I) and with the regularised mu(I): slip lines one cell wide, pressure
    roughness, runout and the 5 mm front."""
    bg = regularised_override()
    case = load_case(examples_dir() / f"{CASES['c4'][0]}.toml", bg)
    fr = make_viscosity(dict(case.materials["sand"].viscosity), "materials.sand.viscosity").friction
    sec = Section("Regularised mu(I) (Barker & Gray 2017), C4: slip lines and grid convergence (sec. I.5)",
                  ["run"] + RUN_COLS + ["friction", "cfl", "end s", "runout m", f"front h >= {1000 * FRONT_H:g} mm, m",
                                        "height m", "max dz/h0 vs mu(I)", "p noise median (max)",
                                        "slip-line cells, median (max) per frame"])
    Is = (1e-4, 1e-3, 1e-2, 0.1, 0.3)
    m = dict(case.materials["sand"].viscosity)
    grid_I = np.logspace(-8, 2, 4001)
    upper = grid_I[barker_gray_C(grid_I, m["mu1"], m["mu2"], m["I0"], BG_MU_INF) < 0].max()
    sec.notes.append(
        f"C4's mu(I) (mu1 {m['mu1']}, mu2 {m['mu2']}, I0 {m['I0']}) is ill-posed at every I (pressure_modes), so Barker & "
        f"Gray's regularisation has no well-posed window to keep unless their high-I term mu_inf I^2 / (I0 + I) is added: "
        f"from mu_inf = {barker_gray_min_mu_inf(m['mu1'], m['mu2'], m['I0']):.4f} on; here mu_inf = {BG_MU_INF}, which gives "
        f"I_1^N = {fr.I1N:.4f} (well-posed up to I = {upper:.3g}). "
        f"Below I_1^N the friction is their low-I branch sqrt(alpha / ln(A_- / I)), alpha = {fr.alpha}, well-posed and lower "
        "than mu(I): mu at I = " + ", ".join(f"{I:g}" for I in Is) + ": regularised "
        + " / ".join(f"{float(fr(*_I_args(I, fr))):.3f}" for I in Is) + ", mu(I) "
        + " / ".join(f"{float(mu_I(I, m['mu1'], m['mu2'], m['I0'])):.3f}" for I in Is)
        + ". So the regularised sand is a weaker material at the small I of a slow pile (where nu_max = 1 m2/s "
        "often caps the viscosity anyway); its parameters are not refitted here. Slip-line cells and p noise as in "
        "pressure_modes.")
    grids = G("grid_c4") + G("grid_c4_finer")
    pairs = [(c4_run(c), c4_run(c, "bg", bg)) for c in grids]
    fine = G("grid_c4")[-1]
    short = ["time.end=0.25", "output.every=0.05", "time.cfl=0.1"]
    pairs.append((c4_run(fine, "cfl0.1_end0.25", short), c4_run(fine, "bg_cfl0.1_end0.25", bg + short)))
    prof = {r.name: profile(r) for pr in pairs for r in pr}
    fronts = {n: front_at_thickness(p, FRONT_H) for n, p in prof.items()}
    for a, b in pairs:
        for label, r in (("mu(I)", a), ("regularised", b)):
            d = "" if r is a else pct(shape_difference(prof[r.name], prof[a.name], 0.1)[0])
            sec.rows.append([r.name] + r.cols() + [label, f"{r.case.time.cfl:g}", f"{r.s['sim_time_s']:g}", f3(r.probe["runout"]),
                                                   f3(fronts[r.name]), f3(r.probe["height"]), d, "%.2f (%.2f)" % r.p_noise,
                                                   "%g (%g)" % r.slip_lines])
    full = pairs[:-1]
    sec.claims.append(Claim("slip-line cells per frame, median (max), mu(I) -> regularised, CFL 0.5",
                            "; ".join(f"{a.s['cells'][0]}x{a.s['cells'][1]} " + "%g (%g)" % a.slip_lines + " -> "
                                      + "%g (%g)" % b.slip_lines for a, b in full), "report", None))
    worst = max(b.slip_lines[0] for _, b in pairs)
    sec.claims.append(Claim("regularised mu(I): slip-line cells per frame, largest median over all grids and both CFL",
                            f"{worst:g} (largest in any frame: {max(b.slip_lines[1] for _, b in pairs):g}; mu(I): "
                            f"{max(a.slip_lines[0] for a, _ in pairs):g} ({max(a.slip_lines[1] for a, _ in pairs):g}))",
                            "0 (sec. I.5: the regularised relation is the remedy for mesh-dependent instabilities)",
                            worst == 0))
    its = "; ".join(f"{a.s['cells'][0]}x{a.s['cells'][1]}{'' if a.case.time.cfl == 0.5 else ' CFL 0.1'} "
                    f"{a.s['solver_iterations']['viscous']['mean']:.1f} -> {b.s['solver_iterations']['viscous']['mean']:.1f} "
                    f"({a.s['step_time_s']:.0f} -> {b.s['step_time_s']:.0f} s in steps)" for a, b in pairs)
    sec.claims.append(Claim("final viscous CG iterations per step, mu(I) -> regularised", its,
                            "report (separate runs on a shared host, not a timing of record)", None))
    a, b = pairs[-1]
    sec.claims.append(Claim(f"CFL 0.1 to t = 0.25 s, {fine[0]}x{fine[1]}: p noise median (max), mu(I) -> regularised",
                            "%.2f (%.2f)" % a.p_noise + " -> " + "%.2f (%.2f)" % b.p_noise,
                            "< 1 with the regularised mu(I) (no persistent grid-scale pressure mode)", bool(b.p_noise[0] < 1)))
    for label, k in (("mu(I)", 0), ("regularised", 1)):
        x, y = full[-2][k], full[-1][k]
        (za, _), (zb, _) = on_ref_columns(prof[x.name], prof[y.name])
        keep = (za >= FRONT_H) & (zb >= FRONT_H)
        d = np.abs(za - zb)[keep]
        sec.claims.append(Claim(f"{label}: final surfaces of the two finest grids where both are >= {1000 * FRONT_H:g} mm thick, "
                                "max |dz| / h0 (median)", f"{pct(d.max() / 0.1)} ({1000 * np.median(d):.2f} mm); L1(h) "
                                f"{pct(shape_difference(prof[x.name], prof[y.name], 0.1)[1])}",
                                "< 1 % (the issue's grid criterion, on the pile without its toe film)", bool(d.max() / 0.1 < 0.01)))
    for label, k in (("mu(I)", 0), ("regularised", 1)):
        runs = [pr[k] for pr in full]
        sec.claims.append(Claim(f"{label}: runout / {1000 * FRONT_H:g} mm front, change each grid to the next",
                                grid_changes(runs, fronts),
            "report (does a well-posed friction make the runout converge?)", None))
    plot_profiles("regularised", [(r.name, prof[r.name], {"ls": "-" if r is a_ else "--"}) for a_, b_ in full for r in (a_, b_)],
                  "C4: mu(I) and regularised mu(I)")
    return sec


def _I_args(I, fr):
    """(S_norm, p) that give the inertial number I for friction law fr (at p = 1000 Pa)."""
    p = 1000.0
    return I / (2.0 * fr.d) * np.sqrt(p / fr.rho_s), p


ARITH = ['physics.edge_viscosity="arithmetic"']


def edge_means():
    """C4 with the default "layered" shear-edge means against the arithmetic ones they replaced
    (2026-12-17): the viscous solver's cost and the piles, on the coarse grid and the grid-study
    grids. The arithmetic runs are those made while "auto" meant arithmetic (renamed *_arith)."""
    sec = Section("Shear-edge viscosity: layered vs arithmetic means (C4)",
                  ["run"] + RUN_COLS + ["viscous CG mean (max)", "in steps s", "runout m", "height m",
                                        "max dz/h0 vs arithmetic"])
    sec.notes.append("Arithmetic edge means make the edge at each convex corner of a staircase surface stiff "
                     "while two of its faces lie between air cells; those two can move at zero shear on it, a "
                     "mode held only by air's mass, which the component-wise multigrid smoother cannot reach "
                     "(tests/test_solvers.py: Jacobi-scaled smallest eigenvalue 6.8e-4 against 5.4e-2). Layered "
                     "means (two layers in series, the stiffer orientation) equal the arithmetic mean on a flat "
                     "interface and are weak where only one corner is stiff.")
    grids = ([] if S["quick"] else [[48, 20]]) + G("grid_c4")  # 48x20: the thesis-mode grid
    cost = []
    for c in grids:
        a, b = c4_run(c, "arith", ARITH), c4_run(c)
        d = shape_difference(profile(b), profile(a), 0.1)[0]
        for r in (a, b):
            it = r.s["solver_iterations"]["viscous"]
            sec.rows.append([r.name] + r.cols() + [f"{it['mean']:.1f} ({it['max']})", f"{r.s['step_time_s']:.0f}",
                                                   f3(r.probe["runout"]), f3(r.probe["height"]),
                                                   "" if r is a else pct(d)])
        cost.append((c, a, b))
        sec.claims.append(Claim(f"{c[0]}x{c[1]}: runout layered vs arithmetic",
                                f"{f3(b.probe['runout'])} vs {f3(a.probe['runout'])} m "
                                f"({pct(rel(b.probe['runout'], a.probe['runout']))}), max dz/h0 {pct(d)}", "report", None))
    c, a, b = cost[-1]
    others = [("predicted pressure gradient", c4_run(c, "ppg", PPG)), ("lagged", c4_run(c, "vp0", vp(0)))]
    sec.claims.append(Claim(f"{c[0]}x{c[1]}, CFL 0.5: p noise median (max), layered edges",
                            "; ".join(f"{label} " + "%.2f (%.2f)" % r.p_noise + f", runout {f3(r.probe['runout'])} m"
                                      for label, r in [("default", b)] + others)
                            + "; arithmetic default " + "%.2f (%.2f)" % a.p_noise,
                            "report (a median of 1 or more is a grid-scale pressure mode that persists, sec. II.8.3; "
                            "the pressure_modes experiment has the CFL 0.1 runs)", None))
    ia, ib = (r.s["solver_iterations"]["viscous"]["mean"] for r in (a, b))
    sec.claims.append(Claim(f"{c[0]}x{c[1]}: final viscous CG iterations per step, layered vs arithmetic",
                            f"{ib:.1f} vs {ia:.1f} (x{ia / ib:.1f}); time in steps {b.s['step_time_s']:.0f} vs "
                            f"{a.s['step_time_s']:.0f} s", "report (separate runs on a shared host: see "
                            "benchmarks/RESULTS.md for timings of record)", None))
    return sec


EXPERIMENTS = {f.__name__: f for f in (edge_means, criteria_a05, criteria_a2, criteria_ring, shape_measures, dissipation, shear_bands, grid_c4, grid_a05,
                                      timestep, viscosity_passes, thesis_mode, pressure_modes, nu_max, smooth_base, friction_models, c4_timing, c4_pressure,
                                      runout_scaling, lode_strain_rate, regularised_mu_i, wall_normal_stress, shape_noise_a05,
                                      shape_noise_ring, reproducibility)}


def shown(path):
    try:
        return Path(path).resolve().relative_to(HERE.resolve().parent)
    except ValueError:
        return path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="coarse grids, same logic")
    ap.add_argument("--only", default="", help="comma-separated experiments: " + ", ".join(EXPERIMENTS))
    ap.add_argument("--out", type=Path, default=S["out"], help="folder of the run folders")
    ap.add_argument("--force", action="store_true", help="re-run even where a completed run exists")
    ap.add_argument("--md", type=Path, default=HERE / "collapses.md", help="the report to write (rewritten after "
                    "each experiment, so a long run that is stopped keeps the sections done)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="extra",
                    help="an override for every run, as slidewave run's --set (repeatable); give such runs their "
                         "own --out and --md")
    args = ap.parse_args(argv)
    names = [n for n in args.only.split(",") if n] or list(EXPERIMENTS)
    bad = [n for n in names if n not in EXPERIMENTS]
    if bad:
        ap.error(f"unknown experiment(s) {bad}; choose from {list(EXPERIMENTS)}")
    S.update(quick=args.quick, out=args.out, force=args.force, extra=list(args.extra),
             png=args.md.with_suffix("") if args.extra else HERE / "collapses")
    t0 = time.perf_counter()
    sections = []
    for n in names:
        print(f"== {n}", flush=True)
        try:
            sec = EXPERIMENTS[n]()
        except Exception as e:  # noqa: BLE001 -- one failed experiment must not hide the others
            traceback.print_exc()
            sec = Section(n, [], claims=[Claim(f"{n} ran", f"{type(e).__name__}: {' '.join(str(e).split())}", "completes", False)])
        sections.append(sec)
        print("\n".join(sec.lines()), flush=True)
        write_report(args, names, sections, t0)


def write_report(args, names, sections, t0):
    claims = [c for s in sections for c in s.claims]
    count = {v: sum(c.passed is k for c in claims) for v, k in (("PASS", True), ("FAIL", False), ("INFO", None))}
    done = [n for n, _ in zip(names, sections)]
    pending = names[len(sections):]
    phys = Physics()
    lines = ["# Granular collapses: yield criteria (Paper I) and C4 sensitivity (Paper II)", "",
             (f"Generated by `validation/collapses.py{' --quick' if args.quick else ''}"
             f"{' --only ' + ','.join(names) if args.only else ''}"
             f"{''.join(f' --set {x}' for x in args.extra)}` in {time.perf_counter() - t0:.0f} s "
             f"({'coarse --quick grids: numbers are not the thesis resolution' if args.quick else 'full resolution'}). "
             f"Runs in `{shown(args.out)}`, with physics.basal_pressure = \"{phys.basal_pressure}\" and "
             f"physics.edge_viscosity = \"{phys.edge_viscosity}\" ({edge_mean(phys.edge_viscosity, True)} shear "
             f"edges in these granular cases), physics.wall_normal_stress = \"{phys.wall_normal_stress}\" (C4's Coulomb "
             f"base), time.viscosity_passes = "
             f"{Time.model_fields['viscosity_passes'].default}, time.predicted_pressure_gradient = "
             f"{str(Time.model_fields['predicted_pressure_gradient'].default).lower()} (the defaults)"
             f"{'; on top of them every run has ' + ', '.join(args.extra) if args.extra else ''}. Claims: {count['PASS']} PASS, "
             f"{count['FAIL']} FAIL, {count['INFO']} INFO."), ""]
    if pending:
        lines += [f"**Partial report**: {len(done)} of {len(names)} experiments done ({', '.join(done)}); "
                  f"not yet run with this code: {', '.join(pending)}.", ""]
    for s in sections:
        lines += s.lines()
    lines += ["## Runs", "", "p noise: the grid-scale pressure roughness inside the slide "
              "(`slidewave.analysis.granular.pressure_roughness`: rms of the summed second differences of p over "
              "rho g dz), median (max) over the frames after t = 0. Collapses with a smooth pressure keep a median "
              "of 0.1-0.6 (single frames of the fast first 0.1 s reach about 3); a median of 1 and more is a "
              "pressure mode at the grid scale that persists: the thesis' pressure oscillations (sec. II.8.3). "
              "Slip lines: cells on slip lines one cell wide (`slidewave.analysis.granular.slip_line_cells`), median "
              "(max) over the same frames.", "",
              "| run | " + " | ".join(RUN_COLS) + " | compile s | step s | mean dt s | p noise | slip lines | status | reused |",
              "|---" * 12 + "|"]
    for r in RUNS.values():
        lines.append(f"| {r.name} | " + " | ".join(r.cols()) + f" | {r.s['compile_time_s']:.1f} | {r.s['step_time_s']:.0f} | "
                     f"{r.s['dt']['mean']:.3g} | {r.p_noise[0]:.2f} ({r.p_noise[1]:.2f}) | " + "%g (%g)" % r.slip_lines
                     + f" | {r.s['status']} | {'yes' if r.cached else 'no'} |")
    atomic_write_text(args.md, "\n".join(lines) + "\n")  # a reader never sees half a report
    print(f"wrote {args.md}: {count['PASS']} PASS, {count['FAIL']} FAIL, {count['INFO']} INFO"
          + (f" ({len(pending)} experiments pending)" if pending else ""), flush=True)


if __name__ == "__main__":
    main()
