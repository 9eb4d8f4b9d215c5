"""Whole runs through the runner: dam break (conservation, front vs experiment, 3D vs 2D),
the viscous slump at convective-CFL steps, restart identity, failure handling."""
import json
from pathlib import Path

import numpy as np
import pytest

from slidewave import examples_dir
from slidewave.io.case import CaseError, load_case
from slidewave.runner import SimulationError, check_restart_case, run_case

A = 0.05715  # Martin & Moyce column width (m)
MM = np.loadtxt(Path(__file__).parents[1] / "validation" / "data" / "martin_moyce_1952.csv",
                delimiter=",", comments="#", skiprows=4)


def _front(out):
    d = np.loadtxt(out / "probes" / "front.csv", delimiter=",", skiprows=1)
    return d[:, 0] * np.sqrt(2 * 9.81 / A), d[:, 1] / A


@pytest.fixture(scope="module")
def dam_break_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("db")
    case = load_case(examples_dir() / "dam_break.toml", ["domain.cells=[64,24]", "time.end=0.25"])
    summary = run_case(case, out, progress=False)
    return out, summary


def test_dam_break_conserves_each_component(dam_break_run):
    out, s = dam_break_run
    assert s["status"] == "completed"
    for comp, v in s["volumes"].items():
        assert abs(v["final"] - v["initial"]) / v["initial"] < 1e-10, comp
    on_disk = json.loads((out / "summary.json").read_text())
    for key in ("slidewave_version", "case", "cells", "steps", "sim_time_s", "wall_time_s", "compile_time_s",
                "dt", "volumes", "probes"):
        assert key in on_disk
    assert on_disk["edge_viscosity"] == "harmonic"  # "auto" in a Newtonian-only case
    assert on_disk["gravity_density"] == "layered"  # "auto" with gravity along y and no granular material
    assert (out / "fields.pvd").exists() and (out / "probes" / "front.csv").exists()


def test_dam_break_front_runs_ahead_of_experiment_by_a_bounded_amount(dam_break_run):
    """What the coarse run shows today: the front is 5-20 % ahead of Martin & Moyce (see
    validation/dam_break.md); the 5 % target is the strict xfail below."""
    out, _ = dam_break_run
    T, Z = _front(out)
    sel = MM[:, 0] < T.max()
    err = np.interp(MM[sel, 0], T, Z) / MM[sel, 1] - 1
    assert np.all(err > -0.05) and np.all(err < 0.25), err


def test_dam_break_kinetic_energy_matches_the_released_potential_energy(dam_break_run):
    """Before the front reaches the wall the collapse is nearly inviscid: the water's kinetic
    energy equals the potential energy it has released (both integral probes, every step) to
    1 % from t = 0.1 s on. The air's share (density 1 against 1000) is below 0.2 %; the
    potential energy uses cell-centre heights, good to a few 1e-3 J of the 1.6-3 J released."""
    out, s = dam_break_run
    ke = np.loadtxt(out / "probes" / "water_kinetic_energy.csv", delimiter=",", skiprows=1)
    pe = np.loadtxt(out / "probes" / "water_potential_energy.csv", delimiter=",", skiprows=1)
    assert np.array_equal(ke[:, 0], pe[:, 0])
    assert s["probes"]["water_kinetic_energy"] == pytest.approx(ke[-1, 1], rel=1e-12)
    late = ke[:, 0] >= 0.1
    ratio = ke[late, 1] / (pe[0, 1] - pe[late, 1])
    assert late.sum() >= 50 and np.all(np.abs(ratio - 1) < 0.01), (ratio.min(), ratio.max())


@pytest.mark.xfail(strict=True, reason="front 10-18 % ahead of Martin & Moyce at every resolution tried "
                                       "(validation/dam_break.md); the 5 % target is not met yet")
def test_dam_break_front_within_5_percent_of_experiment(dam_break_run):
    out, _ = dam_break_run
    T, Z = _front(out)
    sel = (MM[:, 0] < T.max()) & (MM[:, 1] < 6.5)  # until the front reaches the wall at x = 7a
    err = np.abs(np.interp(MM[sel, 0], T, Z) / MM[sel, 1] - 1)
    assert err.max() < 0.05


def test_fresh_run_clears_the_previous_runs_summary_and_checkpoint(tmp_path, monkeypatch):
    """A fresh run into a used folder removes the old summary.json, checkpoint and analysis CSVs
    before it writes its case.toml: a run killed before its first checkpoint must not sit next to
    the old run's "completed" summary (a script would take it for this run's), and --restart
    must not continue the old run's checkpoint. The kill is simulated by a failure right after
    case.toml is written."""
    import slidewave.runner as runner_mod

    (tmp_path / "analysis").mkdir()
    for name in runner_mod.STALE_OUTPUTS:
        (tmp_path / name).write_text('{"status": "completed"}')
    keep = tmp_path / "notes.txt"
    keep.write_text("mine")

    def killed(*a, **k):
        raise KeyboardInterrupt

    import slidewave.probes

    monkeypatch.setattr(slidewave.probes, "make_probe", killed)  # run_case imports it when it runs
    case = load_case(examples_dir() / "dam_break.toml", ["domain.cells=[32,12]", "time.end=0.02"])
    with pytest.raises(KeyboardInterrupt):
        run_case(case, tmp_path, progress=False)
    assert (tmp_path / "case.toml").read_text() == case.to_toml()
    assert not any((tmp_path / name).exists() for name in runner_mod.STALE_OUTPUTS)
    assert keep.read_text() == "mine"


def test_restart_is_bitwise_identical(tmp_path):
    base = ["domain.cells=[32,12]", "output.every=0.02"]
    case_2t = load_case(examples_dir() / "dam_break.toml", base + ["time.end=0.08"])
    case_t = load_case(examples_dir() / "dam_break.toml", base + ["time.end=0.04"])
    run_case(case_2t, tmp_path / "straight", progress=False)
    run_case(case_t, tmp_path / "restarted", progress=False)
    # a restart continues the same case: any other change is refused, naming the field
    for change, field in (("materials.water.density=500", "materials.water.density"),
                          ("domain.cells=[64,24]", "domain.cells"), ("time.cfl=0.25", "time.cfl")):
        other = load_case(examples_dir() / "dam_break.toml", base + ["time.end=0.08", change])
        with pytest.raises(CaseError) as e:
            run_case(other, tmp_path / "restarted", restart=True, progress=False)
        assert str(e.value).startswith(f"{field}: differs from the run being continued"), str(e.value)
    run_case(case_2t, tmp_path / "restarted", restart=True, progress=False)
    a = np.load(tmp_path / "straight" / "checkpoint.npz")
    b = np.load(tmp_path / "restarted" / "checkpoint.npz")
    for key in ("alpha", "p", "u0", "u1", "t", "step"):
        assert np.array_equal(a[key], b[key]), key
    fa = (tmp_path / "straight" / "probes" / "front.csv").read_text()
    fb = (tmp_path / "restarted" / "probes" / "front.csv").read_text()
    assert fa == fb


def test_inlet_delivers_over_exactly_its_window(tmp_path):
    """Steps end on an inlet's opening and closing times (here not output times), so it delivers
    U x width x (t_end - t_start) to round-off; a step straddling t_end used to deliver for the
    whole step."""
    inlet = "boundaries.x_lo={type='inlet', component='water', velocity=0.3, t_start=0.0133, t_end=0.0477, range=[0.12, 0.14]}"
    case = load_case(examples_dir() / "dam_break.toml",
                     ["domain.cells=[32,12]", "output.every=0.06", "time.end=0.06", inlet])
    summary = run_case(case, tmp_path, progress=False)
    water = summary["volumes"]["water"]
    delivered = 0.3 * 0.02 * (0.0477 - 0.0133)
    assert abs(water["final"] - water["initial"] - delivered) < 1e-9 * delivered


def test_restart_keeps_the_runs_default_output_interval():
    """Without output.every the interval is time.end / 20; extending time.end on a restart keeps
    the run's interval (the series goes on as it was) instead of refusing or doubling it."""
    base = ["domain.cells=[32,12]", "output={}"]
    first = load_case(examples_dir() / "dam_break.toml", base + ["time.end=0.04"])
    longer = load_case(examples_dir() / "dam_break.toml", base + ["time.end=0.08"])
    assert (first.output.every, longer.output.every) == (0.002, 0.004)
    kept = check_restart_case(longer, first.to_toml())
    assert kept.output.every == 0.002 and kept.time.end == 0.08
    explicit = load_case(examples_dir() / "dam_break.toml", base + ["time.end=0.08", "output.every=0.01"])
    with pytest.raises(CaseError, match=r"^output\.every: differs from the run being continued"):
        check_restart_case(explicit, first.to_toml())


def test_viscous_slump_stable_at_convective_cfl(tmp_path):
    """nu = 1 m^2/s in air: dt from the convective CFL only, hundreds of times the explicit
    viscous limit (summary viscous_cfl = dt / dt_explicit)."""
    case = load_case(examples_dir() / "viscous_slump.toml", ["domain.cells=[64,24]", "time.end=0.2"])
    s = run_case(case, tmp_path, progress=False)
    assert s["status"] == "completed"
    assert s["viscous_cfl"]["mean"] > 100
    v = s["volumes"]["slide"]
    assert abs(v["final"] - v["initial"]) / v["initial"] < 1e-10
    # the block spreads: front beyond its initial 0.2 m, height below 0.1 m, but not by much
    assert 0.2 < s["probes"]["runout"] < 0.3
    assert 0.07 < s["probes"]["height"] < 0.1


def test_failure_names_time_step_and_cause(tmp_path):
    # an impossible solver budget: one CG iteration cannot reach 1e-12
    case = load_case(examples_dir() / "dam_break.toml",
                     ["domain.cells=[32,12]", "time.end=0.05", "solver.max_iter=1", "solver.tol=1e-12"])
    with pytest.raises(SimulationError) as e:
        run_case(case, tmp_path, progress=False)
    msg = str(e.value)
    assert "\n" not in msg and "t = " in msg and "step" in msg and "did not converge" in msg
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "failed" and (tmp_path / "checkpoint.npz").exists()


def test_3d_matches_2d_on_the_mid_plane(tmp_path):
    """The dam break extruded in y between free-slip walls is the 2D flow: water fraction on the
    mid plane and the front within 2 % of the 2D run; each component's volume to 1e-10."""
    common = ["time.end=0.1", "output.every=0.05"]
    c2 = load_case(examples_dir() / "dam_break.toml", common + ["domain.cells=[32,12]"])
    c3 = load_case(examples_dir() / "dam_break.toml", common + [
        "domain.lo=[0.0,0.0,0.0]", "domain.hi=[0.4,0.05,0.15]", "domain.cells=[32,4,12]",
        "initial.regions.0.lo=[0.0,0.0,0.0]", "initial.regions.0.hi=[0.05715,0.05,0.1143]",
        'boundaries.y_lo={type="free_slip"}', 'boundaries.y_hi={type="free_slip"}',
        'boundaries.z_lo={type="no_slip"}', 'boundaries.z_hi={type="open"}',
        "physics.gravity=[0.0,0.0,-9.81]", "probes.1.at=[0.025,0.005]"])
    s2 = run_case(c2, tmp_path / "2d", progress=False)
    s3 = run_case(c3, tmp_path / "3d", progress=False)
    for comp, v in s3["volumes"].items():
        assert abs(v["final"] - v["initial"]) / v["initial"] < 1e-10, comp
    a2 = np.load(tmp_path / "2d" / "checkpoint.npz")["alpha"][0]
    a3 = np.load(tmp_path / "3d" / "checkpoint.npz")["alpha"][0]
    mid = a3[:, a3.shape[1] // 2, :]
    assert np.abs(mid - a2).sum() / a2.sum() < 0.02
    assert abs(s3["probes"]["front"] / s2["probes"]["front"] - 1) < 0.02
