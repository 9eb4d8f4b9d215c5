"""The command line: bad cases exit 2 with one line on stderr, no traceback."""
from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from slidewave import __version__, examples_dir
from slidewave.cli import app

CASES = Path(__file__).parent / "cases"
runner = CliRunner()


def test_version():
    r = runner.invoke(app, ["--version"])
    assert r.exit_code == 0
    assert r.stdout.strip() == f"slidewave {__version__}"


def test_check_valid_case():
    r = runner.invoke(app, ["check", str(CASES / "dam_break.toml"), "--set", "domain.cells=[256,128]"])
    assert r.exit_code == 0, r.stderr
    assert "dam_break" in r.stdout and "256" in r.stdout
    assert "friction_walls" not in r.stdout


def test_check_names_the_friction_walls_and_their_law():
    c4 = str(examples_dir() / "balmforth_kerswell.toml")
    r = runner.invoke(app, ["check", c4])
    assert r.exit_code == 0, r.stderr
    assert "y_lo: mu_wall 0.317 (coulomb)" in r.stdout
    assert "wall_normal_stress" in r.stdout and "traction" in r.stdout
    r = runner.invoke(app, ["check", c4, "--set", 'boundaries.y_lo={type="no_slip", mu_wall=0.3, wall_law="face_viscosity"}'])
    assert r.exit_code == 0, r.stderr
    assert "y_lo: mu_wall 0.3 (face_viscosity)" in r.stdout
    assert "wall_normal_stress" not in r.stdout  # the option changes the Coulomb law only


def check_output(example, overrides):
    """stdout of `slidewave check` on an example with --set overrides (exit code 0 asserted)."""
    args = ["check", str(examples_dir() / example)] + [x for o in overrides for x in ("--set", o)]
    r = runner.invoke(app, args, env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.stderr
    return r.stdout


def check_shows(example, overrides, shown):
    assert shown in check_output(example, overrides)


@pytest.mark.parametrize("example, overrides, shown", [
    ("balmforth_kerswell.toml", [], "layered (auto)"),  # granular
    ("balmforth_kerswell.toml", ['physics.edge_viscosity="arithmetic"'], "arithmetic (arithmetic)"),
    ("dam_break.toml", [], "harmonic (auto)"),  # Newtonian only
    ("balmforth_kerswell.toml", ['physics.edge_viscosity="harmonic"'], "harmonic (harmonic)"),
])
def test_check_names_the_edge_viscosity_in_use(example, overrides, shown):
    check_shows(example, overrides, shown)


@pytest.mark.parametrize("example, overrides, shown", [
    ("dam_break.toml", [], "layered (auto)"),  # Newtonian, gravity along y
    ("dam_break.toml", ['physics.gravity_density="momentum"'], "momentum (momentum)"),
    ("dam_break.toml", ["physics.gravity=[1.0,-9.81]"], "momentum (auto)"),  # tilted: no stacking axis
    ("balmforth_kerswell.toml", [], "momentum (auto)"),  # granular: as validated
    ("balmforth_kerswell.toml", ['physics.gravity_density="layered"'], "layered (layered)"),
])
def test_check_names_the_gravity_density_in_use(example, overrides, shown):
    """physics.gravity_density "auto" (the default) resolves per case; `slidewave check` prints
    what it resolved to on the gravity_density row."""
    row = [ln for ln in check_output(example, overrides).splitlines() if "gravity_density" in ln]
    assert len(row) == 1 and shown in row[0], row


MC = 'materials.sand.viscosity={model="mohr_coulomb", phi=36.5, nu_min=1e-5, nu_max=1.0}'


@pytest.mark.parametrize("example, overrides, shown, absent", [
    ("lube_cylinder_a05.toml", [MC], "filtered (the Lode angle of the MC / MN yield factor)", False),
    ("lube_cylinder_a05.toml", [MC, 'physics.lode_strain_rate="cell"'], "cell (the Lode angle", False),
    ("lube_cylinder_a05.toml", [], "lode_strain_rate", True),  # Drucker-Prager: no Lode factor
    ("balmforth_kerswell.toml", [], "lode_strain_rate", True),  # mu(I) on the DP surface
])
def test_check_names_the_lode_strain_rate_where_it_matters(example, overrides, shown, absent):
    assert (shown not in check_output(example, overrides)) if absent else (shown in check_output(example, overrides))


@pytest.mark.parametrize("example, overrides, shown", [
    ("balmforth_kerswell.toml", [], "2 (predicted granular viscosity; predictor CG tolerance 0.0001)"),
    ("balmforth_kerswell.toml", ["time.viscosity_passes=1", "solver.predictor_tol=1e-6"],
     "1 (predicted granular viscosity; predictor CG tolerance 1e-06)"),
    ("balmforth_kerswell.toml", ["time.predicted_pressure_gradient=true"],
     "2 (predicted granular viscosity; predicted pressure gradient; predictor CG tolerance 0.0001)"),
    ("balmforth_kerswell.toml", ["time.viscosity_passes=0"], "0 (lagged granular viscosity)"),
    ("dam_break.toml", [], "2 (no granular material: not used)"),
    ("dam_break.toml", ["time.viscosity_passes=0"], "0"),
])
def test_check_names_the_viscosity_passes(example, overrides, shown):
    check_shows(example, overrides, shown)


@pytest.mark.parametrize("args, start", [
    (["--set", "domain.cells=[128,62]"], "error: domain.cells: must be divisible by 4"),
    (["-s", "domain.cell=[128,64]"], "error: domain.cell: unknown key 'cell'"),
    (["--set", "time.end"], "error: --set: expected key=value"),
    # geometry checks that need the cut cells (slidewave check embeds the solids)
    (["--set", 'solids=[{shape="box",lo=[0,0],hi=[0.584,0.35]}]'], "error: solids: the solids cover the whole domain"),
    (["--set", 'solids=[{shape="box",lo=[0,0],hi=[0.2,0.3]}]'],
     "error: initial.regions.0: the water region lies wholly inside the solids"),
])
def test_check_bad_case_exits_2(args, start):
    r = runner.invoke(app, ["check", str(CASES / "dam_break.toml"), *args])
    assert r.exit_code == 2
    assert r.stderr.startswith(start)
    assert r.stderr.count("\n") == 1 and r.stdout == ""
    assert "Traceback" not in r.stderr + r.stdout


def test_check_names_probes_that_sample_only_solid_cells():
    """A probe wholly inside the solids would report nothing for the whole run: `check` names it
    (here the point probe 'base' at (0.1, 0.01) under an added box), and only it."""
    r = runner.invoke(app, ["check", str(CASES / "dam_break.toml")])
    assert r.exit_code == 0 and "probes_in_solids" not in r.stdout
    ramp = '{shape="polygon",points=[[0.3,0.0],[0.5,0.0],[0.5,0.115]]}'
    r = runner.invoke(app, ["check", str(CASES / "dam_break.toml"), "--set",
                            f'solids=[{ramp},{{shape="box",lo=[0.05,0.0],hi=[0.15,0.05]}}]'], terminal_width=200)
    assert r.exit_code == 0, r.stderr
    text = " ".join(r.stdout.replace("│", " ").split())  # the table may wrap the line
    line = text[text.index("probes_in_solids"):]
    assert line.startswith("probes_in_solids base (point) samples only cells inside the solids")
    assert not any(f"{n} (" in line for n in ("front", "P1", "section"))


def test_check_names_the_pressure_level_of_a_closed_granular_case():
    """Without an open side the pressure's level is free, and a granular rheology reads it as
    stress: `check` says so for a closed case with a granular material, names the reference
    point when one is set, and says nothing for an open or a Newtonian case."""
    sand = 'materials.sand={density=1500.0,viscosity={model="drucker_prager",phi=30.0,nu_min=1e-4,nu_max=1.0}}'
    closed = "boundaries.y_hi={type='no_slip'}"
    r = runner.invoke(app, ["check", str(CASES / "dam_break.toml"), "--set", sand], terminal_width=200)
    assert r.exit_code == 0 and "pressure_level" not in r.stdout, r.stderr
    r = runner.invoke(app, ["check", str(CASES / "dam_break.toml"), "--set", closed], terminal_width=200)
    assert r.exit_code == 0 and "pressure_level" not in r.stdout, r.stderr
    r = runner.invoke(app, ["check", str(CASES / "dam_break.toml"), "--set", sand, "--set", closed],
                      terminal_width=200)
    assert r.exit_code == 0, r.stderr
    text = " ".join(r.stdout.replace("│", " ").split())  # the table may wrap the line
    assert "pressure_level no open side: the pressure's level is the solver's zero mean" in text
    r = runner.invoke(app, ["check", str(CASES / "dam_break.toml"), "--set", sand, "--set", closed, "--set",
                            "physics.pressure_reference=[0.5,0.3]"], terminal_width=200)
    text = " ".join(r.stdout.replace("│", " ").split())
    assert r.exit_code == 0 and "pressure_level p = 0 at [0.5, 0.3] (physics.pressure_reference)" in text


def test_check_says_how_much_of_an_inlet_the_solids_close():
    """An inlet delivers speed x its open window only: `check` names an inlet whose window a solid
    partly closes (here a box over the lower half of x_lo's 0 ... 0.1 m window)."""
    ramp = '{shape="polygon",points=[[0.3,0.0],[0.5,0.0],[0.5,0.115]]}'
    inlet = 'boundaries.x_lo={type="inlet",component="water",velocity=0.5,t_start=0.0,t_end=0.1,range=[0.0,0.1]}'
    r = runner.invoke(app, ["check", str(CASES / "dam_break.toml"), "--set", inlet, "--set", f"solids=[{ramp}]"],
                      terminal_width=200)
    assert r.exit_code == 0 and "inlets_in_solids" not in r.stdout, r.stderr
    r = runner.invoke(app, ["check", str(CASES / "dam_break.toml"), "--set", inlet, "--set",
                            f'solids=[{ramp},{{shape="box",lo=[0.0,0.0],hi=[0.05,0.05]}}]'], terminal_width=200)
    assert r.exit_code == 0, r.stderr
    text = " ".join(r.stdout.replace("│", " ").split())  # the table may wrap the line
    assert "inlets_in_solids x_lo: 50 % of the inlet's window is open, the rest lies inside the solids" in text


def test_check_unreadable_and_broken_files(tmp_path):
    r = runner.invoke(app, ["check", str(tmp_path / "missing.toml")])
    assert r.exit_code == 2 and r.stderr.count("\n") == 1 and "cannot read the case file" in r.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    r = runner.invoke(app, ["check", str(bad)])
    assert r.exit_code == 2 and r.stderr.startswith(f"error: {bad}:1:") and "TOML syntax error" in r.stderr
    assert "Traceback" not in r.stderr + r.stdout


def test_plot_missing_folder_exits_2(tmp_path):
    r = runner.invoke(app, ["plot", str(tmp_path / "nothing")])
    assert r.exit_code == 2 and r.stderr.startswith("error: ") and r.stderr.count("\n") == 1


class _FakeRunner:
    """Stand-in for slidewave.runner with the agreed interface."""

    class SimulationError(Exception):
        pass

    def __init__(self, fail: bool):
        self.fail = fail
        self.calls = []

    def run_case(self, case, out_dir, restart, progress):
        self.calls.append((case.name, out_dir, restart, progress))
        if self.fail:
            raise self.SimulationError("t = 0.0123 s, step 42: pressure solve diverged (CG residual 3e+02) in project")
        return {"steps": 10, "wall_s": 1.5}

    def describe_case(self, case):
        return {"cells": list(case.grid().shape), "memory_mb": 12.5, "first_dt": 1e-4,
                "components": list(case.component_names)}


def test_run_passes_the_case_to_the_runner_and_maps_failures(monkeypatch, tmp_path):
    import sys

    ok = _FakeRunner(fail=False)
    monkeypatch.setitem(sys.modules, "slidewave.runner", ok)
    r = runner.invoke(app, ["run", str(CASES / "dam_break.toml"), "--out", str(tmp_path / "o"), "--restart", "-q",
                            "--set", "time.end=0.1"])
    assert r.exit_code == 0, r.stderr
    assert ok.calls == [("dam_break", tmp_path / "o", True, False)]
    assert f"outputs in {tmp_path / 'o'}" in r.stdout

    r = runner.invoke(app, ["check", str(CASES / "dam_break.toml")])
    assert r.exit_code == 0 and "memory_mb" in r.stdout

    monkeypatch.setitem(sys.modules, "slidewave.runner", _FakeRunner(fail=True))
    r = runner.invoke(app, ["run", str(CASES / "dam_break.toml"), "--out", str(tmp_path / "o"), "-q"])
    assert r.exit_code == 1
    assert r.stderr.startswith("error: t = 0.0123 s, step 42: pressure solve diverged")
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


def test_run_warns_of_a_free_pressure_level(monkeypatch, tmp_path):
    """`run` of a closed case with a granular material and no pressure_reference warns on stderr
    (one line naming physics.pressure_reference) and runs all the same; open, Newtonian or
    referenced cases get no warning."""
    import sys

    from slidewave import runner as real

    class _Runner(_FakeRunner):
        pressure_level_warning = staticmethod(real.pressure_level_warning)

    ok = _Runner(fail=False)
    monkeypatch.setitem(sys.modules, "slidewave.runner", ok)
    sand = 'materials.sand={density=1500.0,viscosity={model="drucker_prager",phi=30.0,nu_min=1e-4,nu_max=1.0}}'
    closed = "boundaries.y_hi={type='no_slip'}"
    base = ["run", str(CASES / "dam_break.toml"), "--out", str(tmp_path / "o"), "-q"]
    for extra, warned in (([sand], False), ([closed], False), ([sand, closed], True),
                          ([sand, closed, "physics.pressure_reference=[0.5,0.3]"], False)):
        r = runner.invoke(app, base + [x for e in extra for x in ("--set", e)])
        assert r.exit_code == 0, r.stderr
        if warned:
            assert r.stderr.startswith("warning: physics.pressure_reference: no open side:")
            assert r.stderr.count("\n") == 1
        else:
            assert "warning" not in r.stderr
    assert len(ok.calls) == 4  # every case ran


def test_run_output_folder_problems_give_one_line(monkeypatch, tmp_path):
    """--out naming an existing file exits 2 before any work; a write failing during the run
    (here: a full disk) exits 1; both with one line and no traceback."""
    import sys

    ok = _FakeRunner(fail=False)
    monkeypatch.setitem(sys.modules, "slidewave.runner", ok)
    (tmp_path / "afile").write_text("x")
    r = runner.invoke(app, ["run", str(CASES / "dam_break.toml"), "--out", str(tmp_path / "afile"), "-q"])
    assert r.exit_code == 2 and ok.calls == []
    assert r.stderr.startswith("error: --out: cannot use") and "afile" in r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr + r.stdout

    class _DiskFull(_FakeRunner):
        def run_case(self, case, out_dir, restart, progress):
            raise OSError(28, "No space left on device", str(out_dir / "fields_000003.vtr"))

    monkeypatch.setitem(sys.modules, "slidewave.runner", _DiskFull(fail=False))
    r = runner.invoke(app, ["run", str(CASES / "dam_break.toml"), "--out", str(tmp_path / "o"), "-q"])
    assert r.exit_code == 1
    assert r.stderr.startswith("error: writing the outputs failed:") and "No space left on device" in r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr + r.stdout


@pytest.mark.parametrize("args, start", [
    (["--cells", "64x32"], "error: --cells needs --case"),
    (["--case", "CASE", "--quick"], "error: --quick picks"),
    (["--case", "CASE", "--cells", "64"], "error: --cells: expected positive counts"),
    (["--case", "CASE", "--cells", "64x0"], "error: --cells: expected positive counts"),
    (["--case", "CASE", "--cells", "64x30"], "error: domain.cells: must be divisible by 4"),
    (["--case", "MISSING"], "error: "),
    (["--case", "CASE", "--warm-time", "-1"], "error: --warm-time: must be >= 0"),
])
def test_bench_bad_options_exit_2(args, start, tmp_path):
    args = [str(CASES / "dam_break.toml") if a == "CASE" else str(tmp_path / "no.toml") if a == "MISSING" else a
            for a in args]
    r = runner.invoke(app, ["bench", *args])
    assert r.exit_code == 2, r.stdout + r.stderr
    assert r.stderr.startswith(start) and r.stderr.count("\n") == 1
    assert "Traceback" not in r.stderr + r.stdout


def test_steal_fraction_from_proc_stat(tmp_path):
    """The steal share between two /proc/stat readings: 25 of 100 ticks stolen here."""
    from slidewave.bench import cpu_times, steal_fraction

    stat = tmp_path / "stat"
    stat.write_text("cpu  100 0 50 800 0 0 0 50 0 0\ncpu0 1 2 3\n")
    a = cpu_times(stat)
    stat.write_text("cpu  140 0 60 825 0 0 0 75 0 0\ncpu0 1 2 3\n")
    b = cpu_times(stat)
    assert a == (100, 0, 50, 800, 0, 0, 0, 50)
    assert steal_fraction(a, b) == pytest.approx(0.25, abs=1e-15)
    assert cpu_times(tmp_path / "missing") is None and steal_fraction(None, b) is None


def test_bench_case_reports_the_contract_keys():
    """`slidewave bench` figures for one small grid: the JSON keys scripts read, the best batch
    no slower than the median, cell-steps/s consistent with the step time, iterations counted."""
    from slidewave import examples_dir
    from slidewave.bench import bench_case

    r = bench_case((64, 32), examples_dir() / "dam_break.toml", warm_time=0.01, repeats=3, batch=2)
    for key in ("cells", "ncells", "compile_s", "step_s", "cell_steps_per_s", "step_best_s",
                "cell_steps_per_s_best", "advect_s", "predictor_s", "viscous_s", "pressure_s", "pressure_iterations",
                "viscous_iterations", "predictor_pressure_iterations", "predictor_viscous_iterations", "dt_s",
                "warm_steps", "host_steal_fraction"):
        assert key in r
    # Newtonian: no predictor steps
    assert r["predictor_s"] == 0.0 and r["predictor_pressure_iterations"] == r["predictor_viscous_iterations"] == 0
    assert r["host_steal_fraction"] is None or 0.0 <= r["host_steal_fraction"] <= 1.0
    assert r["ncells"] == 64 * 32 and r["warm_steps"] > 0
    assert 0 < r["step_best_s"] <= r["step_s"]
    assert abs(r["cell_steps_per_s"] * r["step_s"] - r["ncells"]) < 1e-6 * r["ncells"]
    assert r["pressure_iterations"] > 0 and r["viscous_iterations"] > 0
    # a granular case at the cells its own file and overrides give (cells=None adds no cell
    # override; the overrides given replace the dam break's domain): the predictor is timed as a
    # phase of its own and its CG iterations counted
    c4 = bench_case(None, examples_dir() / "balmforth_kerswell.toml", warm_time=0.01, repeats=1, batch=1,
                    overrides=("domain.cells=[48,20]",))
    assert c4["cells"] == [48, 20] and c4["ncells"] == 48 * 20
    assert c4["predictor_s"] > 0 and c4["predictor_pressure_iterations"] > 0 and c4["predictor_viscous_iterations"] > 0


def _leaf_keys(d, pre=""):
    """Dotted keys of every value in a parsed case file (list entries of tables by index)."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaf_keys(v, f"{pre}{k}.")
    elif isinstance(d, list) and d and isinstance(d[0], dict):
        for i, v in enumerate(d):
            yield from _leaf_keys(v, f"{pre}{i}.")
    else:
        yield pre[:-1]


@pytest.mark.parametrize("example", sorted(p.name for p in examples_dir().glob("*.toml")))
def test_any_wrong_value_on_any_key_is_one_line_or_accepted(example):
    """`check` with a wrong value (a string, a negative number, an empty list, a table, NaN) on
    every key of an example: exit 0 (the value is allowed there) or exit 2 with one line, never
    a traceback or another exit code."""
    import tomllib

    path = examples_dir() / example
    bad = []
    for key in _leaf_keys(tomllib.loads(path.read_text())):
        for value in ('"x"', "-1", "[]", "{a=1}", "nan"):
            r = runner.invoke(app, ["check", str(path), "--set", f"{key}={value}"])
            lines = r.output.strip().splitlines()
            if r.exit_code not in (0, 2) or "Traceback" in r.output or (r.exit_code == 2 and len(lines) != 1):
                bad.append(f"{key}={value}: exit {r.exit_code}: {r.output.strip()[:200]!r}")
    assert not bad, "\n".join(bad)


def test_check_shows_the_open_sides_pressure():
    """The overfall's open end carries the air's weight, rho_a g (H - z) at its faces' centres
    (1.435 Pa at z = 3.75 mm, H = 0.15 m); its open top and a "zero" side p = 0."""
    check_shows("overfall.toml", [], "x_hi: p = 0.03679 ... 1.435 Pa (the background's hydrostatic pressure)")
    check_shows("overfall.toml", [], "y_hi: p = 0 (the background's hydrostatic pressure)")
    check_shows("dam_break.toml", ['boundaries.x_hi={type="open",static_pressure="zero"}'], "x_hi: p = 0 along it")


def test_check_shows_moving_walls_and_inlets():
    check_shows("lid_driven_cavity.toml", [], "y_hi: [1.0, 0.0] m/s")
    inlet = "boundaries.x_lo={type='inlet', component='water', velocity=0.3, t_end=0.2, tangential_velocity=[-0.1]}"
    check_shows("dam_break.toml", [inlet], "x_lo: water at 0.3 m/s normal, tangential [-0.1] m/s, 0 s to 0.2 s")
