"""Granular slide in the two-component model: a registered rheology (mu(I)) in the solver."""
from pathlib import Path

import numpy as np
import pytest

from slidewave import examples_dir
from slidewave.io.case import load_case
from slidewave.runner import run_case


# the predictor solves tight: at the default 1e-4 the 2D and 3D multigrid-preconditioned CGs stop
# at different inexact iterates, and the 3D run below is compared with the 2D one to 1e-9 m
C4_03 = ["time.end=0.3", "output.every=0.3", "solver.predictor_tol=1e-7"]


@pytest.fixture(scope="module")
def c4_coarse_2d(tmp_path_factory):
    out = tmp_path_factory.mktemp("c4_2d")
    case = load_case(examples_dir() / "balmforth_kerswell.toml", ["domain.cells=[48,20]"] + C4_03)
    return out, run_case(case, out, progress=False)


def test_granular_collapse_mu_I_coarse(c4_coarse_2d):
    """C4 on a coarse grid for 0.3 s: stable at convective steps (hundreds of times the viscous
    limit of nu_max = 1 m^2/s), sand volume to 1e-10, the viscosity truncated to [nu_min, nu_max]
    with the resting core at nu_max and the flowing front below it, and the front moving out."""
    tmp_path, s = c4_coarse_2d
    assert s["status"] == "completed"
    v = s["volumes"]["sand"]
    assert abs(v["final"] - v["initial"]) / v["initial"] < 1e-10
    assert s["viscous_cfl"]["mean"] > 50
    assert s["probes"]["runout"] > 0.25  # started at 0.2 m
    from slidewave.io.vtk import read_pvd, read_vtr

    last = read_pvd(tmp_path / "fields.pvd")[-1][1]
    _, f = read_vtr(last)
    sand = f["alpha.sand"] > 0.99
    nu = f["nu"][sand]
    assert nu.max() <= 1.0 + 1e-12 and nu.min() >= 1e-4 - 1e-12
    assert np.isclose(nu.max(), 1.0) and nu.min() < 0.5


def test_c4_in_3d_is_the_2d_collapse(c4_coarse_2d, tmp_path):
    """C4 extruded in y between free-slip side walls (48x4x20, mu(I), mu_wall on the floor): the
    3D viscous operator, strain-rate invariants and wall friction reduce to the 2D ones, so the
    runout and height equal the 2D run's to 1e-9 m (measured 6e-12 m at 0.8 s) in the same
    number of steps, and the sand volume is conserved to 1e-10."""
    _, s2 = c4_coarse_2d
    case = load_case(examples_dir() / "balmforth_kerswell.toml", C4_03 + [
        "domain.lo=[0.0,0.0,0.0]", "domain.hi=[0.5,0.05,0.2]", "domain.cells=[48,4,20]",
        "initial.regions.0.lo=[0.0,0.0,0.0]", "initial.regions.0.hi=[0.2,0.05,0.1]",
        'boundaries.y_lo={type="free_slip"}', 'boundaries.y_hi={type="free_slip"}',
        'boundaries.z_lo={type="no_slip",mu_wall=0.317}', 'boundaries.z_hi={type="open"}',
        "physics.gravity=[0.0,0.0,-9.81]", "probes.0.at=[0.025,0.002]"])
    s3 = run_case(case, tmp_path, progress=False)
    assert s3["status"] == "completed" and s3["steps"] == s2["steps"]
    for k in ("runout", "height"):
        assert abs(s3["probes"][k] - s2["probes"][k]) < 1e-9, (k, s3["probes"][k], s2["probes"][k])
    v = s3["volumes"]["sand"]
    assert abs(v["final"] - v["initial"]) / v["initial"] < 1e-10
    assert s2["probes"]["runout"] > 0.25  # it did collapse


C4_COARSE = ["domain.cells=[48,20]", "time.end=0.5", "output.every=0.5"]
C4_VARIANTS = {
    "smooth base": [],  # the example as shipped: mu_wall = 0.317 on the base
    "no-slip base": ['boundaries.y_lo={type="no_slip"}'],
    "face_viscosity base": ['boundaries.y_lo={type="no_slip", mu_wall=0.317, wall_law="face_viscosity"}'],
    "nu_max 0.01": ['materials.sand.viscosity={model="mu_I", mu1=0.595, mu2=0.895, I0=0.25, d=1e-3, '
                    'rho_s=1430.0, nu_min=1e-4, nu_max=0.01}'],
}


@pytest.fixture(scope="module")
def c4_coarse(tmp_path_factory):
    """run(extra overrides) -> summary of C4_COARSE + extra; each case runs once per module (the
    example as shipped is both the smooth-base and the predicted CFL 0.5 run below)."""
    done = {}

    def run(extra):
        key = tuple(extra)
        if key not in done:
            out = tmp_path_factory.mktemp("c4_coarse")
            done[key] = run_case(load_case(examples_dir() / "balmforth_kerswell.toml", C4_COARSE + list(extra)), out,
                                 progress=False)
        return done[key]

    return run


def test_c4_smooth_base_and_nu_max_coarse(c4_coarse):
    """C4 at 48x20 for 0.5 s, the coarse version of two validation claims (validation/collapses.py
    runs them at 96x40): the smooth base (mu_wall = 0.317, sec. II.3.3, Fig. II.21) lets the pile
    run out further than a no-slip base (measured +5.1 % here with the Coulomb wall on the normal
    traction, the default since 2026-12-17; +18.8 % on the wall pressure alone; asserted > 3 %),
    with either wall law (face_viscosity +22.7 % here, where its nu_min floor does not bind yet:
    mixing the wall viscosity by volume fraction (I.37) scales the friction of a partly filled toe
    cell by its sand fraction, which mu_wall x sigma_n does not), and
    a viscosity ceiling nu_max = 0.01 m^2/s instead of 1 turns the pile visco-plastic (Fig. II.16):
    it creeps on to the end wall (0.5 m) and ends flatter (asserted: 0.1 m further, 20 % lower)."""
    s = {}
    for name, extra in C4_VARIANTS.items():
        s[name] = c4_coarse(extra)
        assert s[name]["status"] == "completed"
    run = {k: (v["probes"]["runout"], v["probes"]["height"]) for k, v in s.items()}
    print("C4 48x20, 0.5 s (runout m, height m):", run)
    assert run["smooth base"][0] > 1.03 * run["no-slip base"][0]
    assert run["face_viscosity base"][0] > 1.03 * run["no-slip base"][0]
    assert run["nu_max 0.01"][0] > run["smooth base"][0] + 0.1
    assert run["nu_max 0.01"][1] < 0.8 * run["smooth base"][1]


def test_c4_predicted_viscosity_takes_the_time_step_error_out_coarse(c4_coarse):
    """C4 48x20 for 0.5 s: with the granular viscosity and wall friction of the step's start
    (``time.viscosity_passes = 0``, lagged) the runout at CFL 0.5 is 0.3223 m against 0.3147 m at
    CFL 0.05 (2.4 %; validation/collapses.md has 96x40); most of that is the lag of the
    rheology's pressure. With the default ``time.viscosity_passes = 2`` (viscosity and wall
    friction of the second predictor step's end) it is 0.3152 vs 0.3147 m (0.18 %). With the
    Coulomb base on the wall pressure alone (before 2026-12-17) the same three were 0.3639,
    0.3560 and 0.3553 m (2.4 %, 0.19 %). Asserted: < 0.5 % with
    the predictor, and the lagged CFL 0.5 run > 1 % away from the same reference (so the
    predictor is what closes the gap)."""
    runs = {}
    for name, extra in (("lagged cfl 0.5", ["time.viscosity_passes=0"]), ("predicted cfl 0.5", []),
                        ("predicted cfl 0.05", ["time.cfl=0.05"])):
        s = c4_coarse(extra)
        assert s["status"] == "completed"
        runs[name] = s["probes"]["runout"]
        pred = s["solver_iterations"]["predictor"]
        # the predictor's solves are counted apart from the final ones; lagged, the friction
        # wall's Picard pass still predicts the sliding speed with one viscous solve per step
        assert pred["viscous"]["mean"] > 1.0
        assert (pred["pressure"]["mean"] > 1.0) if "lagged" not in name else (pred["pressure"]["max"] == 0)
    print("C4 48x20, 0.5 s, runout m:", runs)
    ref = runs["predicted cfl 0.05"]
    assert abs(runs["predicted cfl 0.5"] / ref - 1.0) < 0.005
    assert abs(runs["lagged cfl 0.5"] / ref - 1.0) > 0.01


@pytest.fixture(scope="module")
def c4_time_steps(tmp_path_factory):
    """C4 48x20 to 0.8 s (the example's end): runout (m) at CFL 0.5 by default, with the predicted
    pressure gradient and lagged, and at CFL 0.005 (12630 steps, ~2 min), converged in time
    (the viscous-CFL-1 step gives 0.3161 m too, validation/collapses.py; README "Status")."""
    runout = {}
    for name, extra in (("cfl 0.5", []), ("cfl 0.005", ["time.cfl=0.005"]),
                        ("gradient cfl 0.5", ["time.predicted_pressure_gradient=true"]),
                        ("lagged cfl 0.5", ["time.viscosity_passes=0"])):
        case = load_case(examples_dir() / "balmforth_kerswell.toml", ["domain.cells=[48,20]"] + extra)
        s = run_case(case, tmp_path_factory.mktemp(name.replace(" ", "_")), progress=False)
        assert s["status"] == "completed"
        runout[name] = s["probes"]["runout"]
    print("C4 48x20, 0.8 s, runout m:", runout)
    return runout


@pytest.mark.validation
def test_c4_predictor_at_cfl_half_matches_the_converged_time_step(c4_time_steps):
    """C4 48x20, CFL 0.5 against CFL 0.005. Measured with the Coulomb base on the normal traction
    (the same cases in validation/runs/collapses, c4_48x20_*): the default (viscosity and friction
    of the second predictor pass, the step's starting pressure gradient) 0.3171 m against 0.3161 m
    (0.30 %); lagged (0 passes) 0.3231 m (2.2 %). Asserted: < 1 % by default and the lagged step
    > 0.5 % away. (On the wall pressure alone, before 2026-12-17: 0.3562 / 0.3552 m, lagged
    0.3638 m; one pass with the arithmetic edges used before that: 0.3592 / 0.3620 m.)"""
    runout = c4_time_steps
    ref = runout["cfl 0.005"]
    assert abs(runout["cfl 0.5"] / ref - 1.0) < 0.01
    assert abs(runout["lagged cfl 0.5"] / ref - 1.0) > 0.005


@pytest.mark.validation
def test_c4_predicted_pressure_gradient_within_0_3_percent_of_the_converged_step(c4_time_steps):
    """With ``time.predicted_pressure_gradient = true`` and arithmetic shear edges (one pass) CFL
    0.5 ran out 0.3614 m against 0.3620 m (0.15 %), the reason the option exists. With layered
    edges and one pass it was 0.3569 against 0.3552 m (0.49 %, a strict xfail then); with the
    default two passes 0.3561 against 0.3552 m (0.26 %). On the normal-traction base (2026-12-17;
    c4_48x20_ppg in validation/runs/collapses) 0.3167 against 0.3161 m (0.19 %), the default
    itself 0.30 %. Asserted: < 0.3 %."""
    runout = c4_time_steps
    assert abs(runout["gradient cfl 0.5"] / runout["cfl 0.005"] - 1.0) < 0.003


def bagnold_profile(z, h, tan_theta, g_normal, mu1, mu2, I0, d):
    """Steady mu(I) velocity down an incline (m/s): tau/p = tan(theta) = mu(I) at every depth
    fixes I = I0 (tan - mu1) / (mu2 - tan); with p = rho g cos(theta) (h - z) and
    gamma_dot = I sqrt(p / rho) / d (I = 2 d ||D|| sqrt(rho/p), II.29, ||D|| = gamma_dot / 2)
    the shear rate integrates to (2/3) (I / d) sqrt(g cos) (h^1.5 - (h - z)^1.5)."""
    I = I0 * (tan_theta - mu1) / (mu2 - tan_theta)
    return (2.0 / 3.0) * (I / d) * np.sqrt(g_normal) * (h ** 1.5 - (h - z) ** 1.5)


def test_incline_bagnold_matches_analytic_mu_I_profile():
    """examples/incline_bagnold.toml as shipped (40 cells across the 20 mm depth, 4 along the
    slope, 10 s from rest): the steady velocity profile is the analytic mu(I) (Bagnold) profile
    within 1 % of the surface speed at every cell, and it is steady (the surface speed changed
    < 0.1 % over the last 0.7 s)."""
    _check_incline_bagnold(load_case(examples_dir() / "incline_bagnold.toml"))


@pytest.mark.validation
def test_incline_bagnold_resolved_along_the_slope():
    """The same with 40 cells along the slope too (dx = dz = 0.5 mm; 26100 steps, about 4 min):
    uniform along the slope to the solvers' tolerance, |w| < 1e-8 of the surface speed. Until
    2026-12-22 the open top's normal velocity was not advected, and this layer grew a travelling
    wave (mode 3, e-folding at about 13 1/s; |w| 3.8e-3 m/s, the surface 6.3 % slow at 10 s);
    measured since: 0.73 % (the 4-cell run: 0.74 %), along-slope spread 1.2e-9 m/s."""
    import tomllib

    from slidewave.io.case import parse_case

    raw = tomllib.loads((examples_dir() / "incline_bagnold.toml").read_text())
    raw["domain"]["cells"] = [40, 40]
    _check_incline_bagnold(parse_case(raw))


def _check_incline_bagnold(case):
    from helpers import simulate

    model, geom, state, infos = simulate(case)
    g = model.grid
    gx, gz = case.gravity
    ux = np.asarray(state.u[0])[:-1].mean(axis=0)  # uniform along the slope; drop the periodic copy
    # uniform along the slope to the linear solvers' tolerance (1e-9 relative)
    assert np.ptp(np.asarray(state.u[0]), axis=0).max() < 1e-8 * ux.max()
    z = g.centers(1)
    mat = case.materials["sand"].viscosity
    exact = bagnold_profile(z, g.hi[1], gx / -gz, -gz, mat["mu1"], mat["mu2"], mat["I0"], mat["d"])
    err = np.max(np.abs(ux - exact)) / exact.max()
    print(f"Bagnold, {list(case.domain.cells)} cells: max error {100 * err:.3f} % of the surface speed "
          f"{exact.max():.4f} m/s, {len(infos)} steps")
    assert err < 0.01
    # steadiness: the last ~200 steps (0.7 s) no longer change the profile
    assert abs(infos[-1].umax - infos[-200].umax) / infos[-1].umax < 1e-3
    assert np.max(np.abs(np.asarray(state.u[1]))) < 1e-8 * ux.max()


def test_bagnold_profile_over_an_embedded_floor_inside_a_cell_row():
    """examples/incline_bagnold.toml with its no-slip base an embedded solid whose top lies
    0.37 h above a grid line (4 x 48 cells of 0.5 mm on 24 mm, the layer 19.8 mm deep, 10 s
    from rest): the profile is the analytic mu(I) one within 1 % of the surface speed at every
    open cell (the cut cells at the centroids of their open parts). Measured -0.44 %. The cut
    cells' strain rate sees the wall (``embedded_wall_gradient``); before it did (2026-12-22)
    their plain differences took u = 0 on the faces in the solid at the grid spacing, the
    granular viscosity eta = mu p / (2 ||D||) came out stiff at the wall and the surface ran
    14.3 % slow (8.1 % with the floor on a grid line)."""
    import tomllib

    from helpers import simulate

    from slidewave.io.case import parse_case

    raw = tomllib.loads((examples_dir() / "incline_bagnold.toml").read_text())
    H, ny = 0.024, 48
    dy = H / ny
    b = 0.004 + 0.37 * dy
    raw["domain"].update(hi=[0.02, H], cells=[4, ny])
    raw["solids"] = [{"shape": "box", "lo": [-0.01, -0.01], "hi": [0.03, b]}]
    raw["probes"] = []
    case = parse_case(raw)
    model, geom, state, infos = simulate(case)
    gx, gz = case.gravity
    ux = np.asarray(state.u[0])[:-1].mean(axis=0)
    of = np.asarray(geom.open_frac)[0]
    z = model.grid.centers(1)
    zc = np.where(of < 1, b + 0.5 * (z + 0.5 * dy - b), z)  # centroid of the cut cells' open part
    mat = case.materials["sand"].viscosity
    exact = bagnold_profile(zc - b, H - b, gx / -gz, -gz, mat["mu1"], mat["mu2"], mat["I0"], mat["d"])
    sel = of > 0
    err = np.max(np.abs(ux - exact)[sel]) / exact.max()
    print(f"Bagnold over an embedded floor: max error {100 * err:.3f} % of {exact.max():.4f} m/s, "
          f"surface {100 * (ux[-1] / exact[-1] - 1):+.2f} %, {len(infos)} steps")
    assert err < 0.01
    assert abs(infos[-1].umax - infos[-200].umax) / infos[-1].umax < 1e-3
    assert np.all(ux[~sel] == 0.0)


def test_regularised_bagnold_layer_on_an_oblique_cut_cell_wall():
    """examples/oblique_bagnold.toml (a 20 mm regularised mu(I) layer on an embedded wall at 35 deg
    to the grid, doubly periodic, air above) at 80 x 56, 16 cells across the layer, from its
    analytic profile for 1.5 s: the coarse version of validation/oblique_bagnold.py, which starts
    the same way for 3 s (and from rest on 40 x 28 to the same numbers). The steady flow rate is
    within 2.5 % of the analytic one (-1.67 % measured, 3 s), the speed in every full sand cell
    within 2.5 % of the surface speed (2.05 %) and the mid-depth pressure within 1.5 % of the
    lithostatic (1.00 %); the flow rate changes < 3e-4 over the last 0.3 s (it relaxes with a
    time constant of about 0.25 s: 1.7e-4 at 1.5 s, 1.6e-6 over the last 0.5 s of 3 s). The
    profile error, a speed deficit at the wall's cut cells, falls at about first order (4.38 /
    2.05 / 1.25 % on 40 x 28 / 80 x 56 / 160 x 112; 5.98 / 2.59 / 1.36 % while the cut cells'
    bulk viscosity, not only their wall drag, took the pressure extrapolated to the wall).
    Plain mu(I) with Table II.1's parameters, ill-posed, does not converge on this wall: its
    mid-depth pressure is off by up to 5.8 / 16.9 % on 40 x 28 / 80 x 56 (see the validation
    page for 160 x 112)."""
    import sys

    sys.path.insert(0, str(Path(__file__).parents[1] / "validation"))
    import oblique_bagnold

    r = oblique_bagnold.run("mu_I_regularised", 80, "analytic", 1.5, save=False, late=0.3)
    print(f"oblique Bagnold 80x56: flow rate {100 * r['flux_err']:+.2f} %, profile {100 * r['profile_err']:.2f} %, "
          f"p mid-depth {100 * r['p_dev_max']:.2f} %, steady {r['steady']:.1e}, {r['steps']} steps")
    assert r["failed"] is None and r["v_ok"] and r["p_ok"]
    assert abs(r["flux_err"]) < 0.025
    assert r["profile_err"] < 0.025
    assert r["p_dev_max"] < 0.015
    assert r["steady"] < 3e-4
    assert -1e-12 < r["alpha_range"][0] and r["alpha_range"][1] < 1 + 1e-12


def test_effective_pressure_total_minus_hydrostatic_is_buoyant_weight():
    """II.35-36: a sand layer under 0.25 m of water at rest. With p_s = p_tot - rho_w g (z0 - z)
    the effective pressure in the sand is its buoyant weight (rho_s - rho_w) g (z_top - z) plus
    the weight of the 0.125 m of air above the water (p = 0 is at the top of the domain) to 1e-8,
    and just that air weight in the water; p_s = p_tot (II.34) would carry the water column."""
    from helpers import make_case

    from slidewave.runner import build

    sand = {"density": 1430.0, "viscosity": {"model": "drucker_prager", "phi": 36.5, "nu_min": 1e-4,
                                             "nu_max": 1.0}}
    case = make_case(
        materials={**make_case().to_dict()["materials"], "sand": sand},
        initial={"background": "air", "regions": [
            {"component": "water", "shape": "below", "level": 0.375},
            {"component": "sand", "shape": "below", "level": 0.125}]},
        physics={"effective_pressure": "total_minus_hydrostatic", "pore_fluid": "water",
                 "free_surface": [0.0, 0.375]},
        boundaries={"y_hi": {"type": "open"}})
    model, geom, state, comps = build(case)
    z = model.grid.centers(1)
    ps = np.asarray(model.effective_pressure(state.p))
    g = 9.81
    in_sand = z < 0.125
    air = 1.0 * g * 0.125
    exact = (1430.0 - 1000.0) * g * (0.125 - z[in_sand]) + air
    assert np.max(np.abs(ps[:, in_sand] - exact)) < 1e-8 * exact.max()
    water = (z > 0.125) & (z < 0.375)
    assert np.max(np.abs(ps[:, water] - air)) < 1e-8 * exact.max()
    total = np.asarray(state.p)[:, in_sand]
    assert np.all(total - ps[:, in_sand] > 1000.0 * g * 0.25 * (1 - 1e-9))


def _slide_lode_range(out, t_min=0.0, field="lode_angle"):
    """(min, max) Lode angle (deg) over the output times >= t_min, in flowing slide cells
    (``field``: "lode_angle" of the cell strain rate, or "lode_angle_slide")."""
    from slidewave.io.vtk import read_pvd, read_vtr

    lo, hi = np.inf, -np.inf
    for t, path in read_pvd(out / "fields.pvd"):
        if t < t_min:
            continue
        _, f = read_vtr(path)
        m = (f["alpha.sand"] > 0.5) & (f["D_norm"] > 0.1)
        if m.any():
            lo, hi = min(lo, f[field][m].min()), max(hi, f[field][m].max())
    return lo, hi


CRITERIA = {"DP": "drucker_prager", "MC": "mohr_coulomb", "MN": "matsuoka_nakai"}
CYLINDERS = {"a05": ("lube_cylinder_a05", [60, 24]), "a2": ("lube_cylinder_a2", [48, 36])}  # dx 8.3 mm


@pytest.fixture(scope="module")
def cylinder_runs(tmp_path_factory):
    """C2 at dx = 8.3 mm, a = 1/2 and 2, with each yield criterion (phi = 36.5 deg): out dir and
    summary per (case, criterion); test_cylinder_collapse_a05_coarse checks the a = 1/2 DP run."""
    runs = {}
    for key, (example, cells) in CYLINDERS.items():
        for c, model in CRITERIA.items():
            out = tmp_path_factory.mktemp(f"{key}_{c}")
            ov = [f"domain.cells=[{cells[0]},{cells[1]}]"]
            if c != "DP":
                ov.append(f'materials.sand.viscosity={{model="{model}", phi=36.5, nu_min=1e-5, nu_max=1.0}}')
            runs[key, c] = out, run_case(load_case(examples_dir() / f"{example}.toml", ov), out, progress=False)
    return runs


def test_yield_criteria_shapes_coarse(cylinder_runs):
    """The coarse version of the C2 shape claims (Figs. I.6, I.9; validation/collapses.py runs
    them at 1.67-2.5 mm): the tall column's final piles differ between the criteria by several
    per cent (thesis: about 5 %; measured 5.6 / 5.9 % by the volume between the surfaces here with
    the filtered Lode strain rate, 4.9 / 5.1 % with the cell one; asserted within 2.5-10 %),
    Mohr-Coulomb and Matsuoka-Nakai overlap while Drucker-Prager differs (MC-MN 0.32 %; cell
    0.26 %), and the low column's difference is a fraction of the tall one's (0.88 / 0.97 %;
    cell 0.94 / 1.08 %; the thesis' < 1 % by max dz/h0 is a validation claim)."""
    from slidewave.analysis.profile import read_profile_csv, shape_difference

    prof = {k: read_profile_csv(out / "analysis" / "pile_profile.csv") for k, (out, s) in cylinder_runs.items()}
    for (out, s) in cylinder_runs.values():
        assert s["status"] == "completed"
    vol = {(key, c): shape_difference(prof[key, c], prof[key, "DP"], h0, axisymmetric=True)[2]
           for key, h0 in (("a05", 0.1), ("a2", 0.2)) for c in ("MC", "MN")}
    mc_mn = shape_difference(prof["a2", "MC"], prof["a2", "MN"], 0.2, axisymmetric=True)[2]
    print("C2 coarse, volume between the surfaces vs DP:", vol, "a2 MC vs MN:", mc_mn)
    assert all(0.025 < vol["a2", c] < 0.10 for c in ("MC", "MN"))
    assert mc_mn < 0.25 * min(vol["a2", "MC"], vol["a2", "MN"])
    assert max(vol["a05", "MC"], vol["a05", "MN"]) < 0.5 * min(vol["a2", "MC"], vol["a2", "MN"])


def test_cylinder_collapse_a05_coarse(cylinder_runs):
    """C2 (a = 1/2, Drucker-Prager) at dx = 8.3 mm with the granular analysis on: volume to
    1e-10; a cylinder shows only negative Lode angles (sec. I.4.2) reaching triaxial compression;
    the stress ratios reach the element-test values of Table I.1 in the compressive zones
    (MC/DP 1.44, MN/DP 1.28; asserted > 1.35 and > 1.2, and never above them); most energy is
    dissipated within [-5, 5] deg (Fig. I.17); runout r_inf / r0 = 1 + 1.24 a of Lube et al.
    (2004) within 10 %."""
    out, s = cylinder_runs["a05", "DP"]
    assert s["status"] == "completed"
    v = s["volumes"]["sand"]
    assert abs(v["final"] - v["initial"]) / v["initial"] < 1e-10
    lo, hi = _slide_lode_range(out)
    print(f"C2 a=1/2 coarse: Lode {lo:.1f}..{hi:.1f} deg, runout {s['probes']['runout']:.4f} m, "
          f"height {s['probes']['height']:.4f} m, ratios {s['analysis']['stress_ratio_mc_dp']}, "
          f"{s['analysis']['stress_ratio_mn_dp']}")
    assert lo < -25.0 and hi < 5.0
    a = s["analysis"]
    assert 1.35 < a["stress_ratio_mc_dp"]["max"] <= 1.4403 + 1e-6
    assert 1.2 < a["stress_ratio_mn_dp"]["max"] <= 1.2771 + 1e-6
    e = np.asarray(a["dissipation_by_lode"]["energy_J"])
    edges = np.asarray(a["dissipation_by_lode"]["edges_deg"])
    central = (edges[:-1] >= -5.0) & (edges[1:] <= 5.0)
    assert e[central].sum() / e.sum() > 0.7
    r_lube = 0.2 * (1.0 + 1.24 * 0.5)
    assert abs(s["probes"]["runout"] - r_lube) / r_lube < 0.10
    assert (out / "analysis" / "pile_profile.csv").exists()


def test_tall_cylinder_shows_only_negative_lode_angles_from_the_slide_side(cylinder_runs):
    """Thesis sec. I.4.1: cylinder collapses show solely negative Lode angles. C2 a = 2 at
    48 x 36, all output frames, flowing sand cells: from the slide-side strain rate
    (``lode_angle_slide``) measured -30.0 ... -1.5 / -1.6 / -1.6 deg (DP / MC / MN); from the cell
    strain rate -30.0 ... -1.5 / -1.4 / +0.5 deg, the positive one in a surface cell (at 160 x 120
    up to 11.2 deg, all in cells with an air neighbour: validation/collapses.md). Asserted: the
    slide-side minimum below -25 deg and maximum <= 0 for every criterion."""
    for c in CRITERIA:
        out, _ = cylinder_runs["a2", c]
        lo, hi = _slide_lode_range(out, field="lode_angle_slide")
        lo_c, hi_c = _slide_lode_range(out)
        print(f"C2 a=2 {c} 48x36: Lode slide-side {lo:.1f} .. {hi:.1f}, cell {lo_c:.1f} .. {hi_c:.1f} deg")
        assert lo < -25.0 and hi <= 0.0


def test_plot_draws_the_granular_analysis(cylinder_runs):
    """`slidewave plot` of a run with output.analysis: besides the snapshots, one analysis map
    per snapshot (Lode angle, ||D||, stress ratios, shear bands), the final pile profile and the
    dissipation over the Lode angle (Fig. I.17), as PNGs, without a matplotlib warning."""
    import warnings

    from slidewave.io.plots import plot_run

    out, _ = cylinder_runs["a05", "DP"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        paths = plot_run(out, max_snapshots=2)
    names = {p.name for p in paths}
    snaps = sorted(n for n in names if n.startswith("fields_"))
    assert len(snaps) == 2 and {f"analysis_{n}" for n in snaps} <= names
    assert {"pile_profile.png", "dissipation_by_lode.png"} <= names
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


@pytest.fixture(scope="module")
def ring_coarse(tmp_path_factory):
    """C3 for the full 0.5 s at dx = 8.3 mm, outputs every 0.05 s (default basal_pressure "wall")."""
    out = tmp_path_factory.mktemp("ring")
    case = load_case(examples_dir() / "ring_collapse.toml", ["domain.cells=[72,24]", "output.every=0.05"])
    return out, run_case(case, out, progress=False)


def test_ring_does_not_collide_at_the_centre(ring_coarse):
    """The thesis (sec. I.4.2) says that this ring (r_i = 2.5 h0) does not collide at the centre.
    With basal_pressure = "cell" the inner front's last one-cell layer creeps into the axis
    (0 m at 0.5 s at 72 x 24 and at 144 x 48, with harmonic edge viscosities); with the default
    "wall" it stops (measured 0.125 m at 72 x 24; 0.130 m with the arithmetic shear edges used
    before 2026-12-17). Asserted: the inner front stays beyond 0.05 m,
    volume to 1e-10."""
    out, s = ring_coarse
    assert s["status"] == "completed"
    v = s["volumes"]["sand"]
    assert abs(v["final"] - v["initial"]) / v["initial"] < 1e-10
    print(f"C3 coarse: inner front {s['probes']['inner_front']:.4f} m")
    assert s["probes"]["inner_front"] > 0.05


def test_ring_collapse_shows_both_signs_of_the_lode_angle(ring_coarse):
    """Unlike a cylinder (only negative angles, max -1.0 deg at 60 x 24), the ring shows
    triaxial extension where its inner front converges and compression outside. Measured at
    72 x 24 with outputs every 0.05 s: -17.4 ... 28.0 deg (flowing cells, ||D|| > 0.1 1/s; -19.5 ...
    29.3 deg with the arithmetic shear edges used before 2026-12-17).
    Asserted: below -10 and above +15 deg. The thesis' full -30 ... 30 is the xfail below."""
    lo, hi = _slide_lode_range(ring_coarse[0])
    print(f"C3 coarse: Lode {lo:.1f}..{hi:.1f} deg")
    assert lo < -10.0 and hi > 15.0


@pytest.mark.xfail(strict=True, reason="C3 must-show not met: the compressive side stays short of -25 deg "
                   "(72 x 24, outputs every 0.05 s: -17.4 ... 28.0 deg)")
def test_ring_collapse_spans_the_full_lode_range(ring_coarse):
    """Thesis sec. I.4.2: the ring shows the full range -30 ... 30 deg (asserted: <= -25, >= 25)."""
    lo, hi = _slide_lode_range(ring_coarse[0])
    assert lo <= -25.0 and hi >= 25.0


@pytest.mark.parametrize("edge", ["auto", "arithmetic", "harmonic"])
def test_slope_below_the_friction_angle_creeps_at_nu_max(tmp_path, edge):
    """A 4 cm Drucker-Prager layer (phi = 36.5 deg) on a 20 deg cut-cell ramp is below yield
    everywhere (tan 20 deg = 0.36 < sin phi = 0.595): a Newtonian film at nu_max = 1 m2/s, whose
    velocity along the slope at a distance n from the ramp is g sin(theta) (h n - n^2 / 2) / nu_max
    (2.68 mm/s at the top). Mid-slope, away from the end walls, with the default edge viscosity
    ("layered" in granular runs) and with arithmetic edges the profile matches it: measured
    surface speed -1.3 % (asserted 2 %), and within 2.8 % from n = 10 mm up (asserted 4 %; the
    first cells above the cut cells are first order). Before the ramp took the no-slip of
    every velocity component (2026-12-22, ``grid.embedded.wall_shear_cells``): +0.7 % (-1.6 % at
    128x64) and within 2.7 %. The cut cells at the
    ramp hold sand in their whole open part; when they held their share of the whole cell, part
    air, the film slid on that air 11 % too fast and the layer was 2.6 % short of its area. With harmonic edge means the partly
    filled surface cells, whose centres see almost no pressure, switch off their neighbours'
    shear and the surface slides off: the check that this test can tell them apart. The whole
    layer's kinetic energy is printed against the endless film's: the end walls hold the ends
    (0.703 on 2026-12-22, before and after the cut cells' strain rate saw the ramp; 0.738 and
    0.716 at 128x64 in an earlier version)."""
    case = load_case(Path(__file__).parent / "cases" / "creep_ramp.toml", [f'physics.edge_viscosity="{edge}"'])
    s = run_case(case, tmp_path, progress=False)
    h, theta = 0.04, np.radians(20.0)
    endless = 1430.0 * (9.81 * np.sin(theta) / 1.0) ** 2 * h ** 5 * (0.4 / np.cos(theta)) / 15.0
    d = np.loadtxt(tmp_path / "probes" / "profile.csv", delimiter=",", skiprows=1)
    d = d[d[:, 0] == d[-1, 0]]  # the last sample time
    n, u_t = d[:, 1], d[:, 2] * np.cos(theta) - d[:, 3] * np.sin(theta)  # along the slope, downwards
    film = 9.81 * np.sin(theta) * (h * n - n ** 2 / 2) / 1.0
    upper = n >= 0.01 - 1e-9
    ratio = u_t[upper] / film[upper]
    print(f"creep on a 20 deg ramp, edge viscosity {edge}: mid-slope u / film u at n = "
          + " ".join(f"{r:.3f}" for r in ratio) + f"; KE / endless film KE = {s['probes']['ke'] / endless:.3f}")
    v = s["volumes"]["sand"]
    assert abs(v["initial"] - 0.01702682) / 0.01702682 < 1e-12  # the polygon's area: the cut cells hold sand
    assert abs(v["final"] - v["initial"]) / v["initial"] < 1e-10
    assert abs(s["probes"]["sand_volume"] - v["final"]) / v["final"] < 1e-12  # the probe weighs cut cells
    from slidewave.io.vtk import read_vtr

    _, frame = read_vtr(sorted((tmp_path / "fields").glob("*.vtr"))[-1])
    assert frame["open_frac"].min() == 0.0 and frame["open_frac"].max() == 1.0  # the solid, for ParaView and plots
    closed = frame["open_frac"] == 0.0
    assert np.all(frame["alpha.air"][closed] == 0.0) and np.all(frame["alpha.sand"][closed] == 0.0)
    assert s["edge_viscosity"] == ("layered" if edge == "auto" else edge)  # the mean the run used
    if edge == "harmonic":
        assert ratio[-1] > 10.0
    else:
        assert abs(ratio[-1] - 1.0) < 0.02 and np.all(np.abs(ratio - 1.0) < 0.04)


def test_submerged_slope_creeps_on_its_buoyant_weight(tmp_path):
    """The creeping layer under water: gravity and the water's pressure gradient drive it with
    (rho_s - rho_w) g sin(theta), its viscosity is rho_s nu_max, so its surface moves at
    (rho_s - rho_w) g sin(theta) h^2 / (2 rho_s nu_max) = 1.31 mm/s mid-slope. Measured -1.1 %
    (+0.9 % before the ramp's no-slip shear of 2026-12-22)
    with the case's effective pressure II.35-36 (total minus the water's hydrostatic pressure,
    which lets the top cells yield a little), -1.2 % with the total pressure: below yield the
    effective pressure hardly enters, so this checks the buoyant drive and the cut cells under
    water (asserted 2 %, as the creep in air). With the cut cells under the sand filled by their
    share of the whole cell (water, before 2026-12-18) it crept 11.6 % too fast and was 2.6 %
    short of its area."""
    case = load_case(Path(__file__).parent / "cases" / "creep_ramp_submerged.toml")
    s = run_case(case, tmp_path, progress=False)
    h, theta, rho_s, rho_w = 0.04, np.radians(20.0), 1950.0, 1000.0
    d = np.loadtxt(tmp_path / "probes" / "profile.csv", delimiter=",", skiprows=1)
    d = d[d[:, 0] == d[-1, 0]]
    u_top = d[-1, 2] * np.cos(theta) - d[-1, 3] * np.sin(theta)
    film = (rho_s - rho_w) * 9.81 * np.sin(theta) * h ** 2 / (2 * rho_s * 1.0)
    print(f"submerged creep: mid-slope surface u / buoyant film u = {u_top / film:.4f}")
    assert abs(s["volumes"]["sand"]["initial"] - 0.01702682) / 0.01702682 < 1e-12
    assert abs(u_top / film - 1.0) < 0.02


def test_filtered_lode_strain_rate_removes_one_cell_slip_lines(tmp_path):
    """C2 a = 2 with Mohr-Coulomb at 96x72 to t = 0.1 s: with the cell's own strain rate for the
    Lode angle (physics.lode_strain_rate = "cell") slip lines one cell wide grow along the grid
    diagonal (25 cells at 0.1 s measured, asserted >= 10), with the filtered one (the default)
    none; the fronts agree (0.1 s runout within 2 %). validation/collapses.md, section "Lode angle
    from the filtered or the cell strain rate", has the full-resolution runs."""
    from slidewave.analysis.granular import slip_line_cells
    from slidewave.io.vtk import read_pvd, read_vtr

    lines, runout = {}, {}
    for lsr in ("cell", "filtered"):
        ov = ["domain.cells=[96,72]", "time.end=0.1", "output.every=0.1", f'physics.lode_strain_rate="{lsr}"',
              'materials.sand.viscosity={model="mohr_coulomb", phi=36.5, nu_min=1e-5, nu_max=1.0}']
        out = tmp_path / lsr
        s = run_case(load_case(examples_dir() / "lube_cylinder_a2.toml", ov), out, progress=False)
        assert s["status"] == "completed"
        _, f = read_vtr(read_pvd(out / "fields.pvd")[-1][1])
        lines[lsr], runout[lsr] = slip_line_cells(f["D_norm"], f["alpha.sand"]), s["probes"]["runout"]
    print("a2 96x72 MC at 0.1 s, slip-line cells (of moving):", lines, "runout:", runout)
    assert lines["cell"][0] >= 10
    assert lines["filtered"][0] == 0 and lines["filtered"][1] > 500
    assert abs(runout["filtered"] - runout["cell"]) / runout["cell"] < 0.02


def test_regularised_mu_i_has_no_slip_lines(tmp_path):
    """C4 at 192x80 to t = 0.2 s with the Table II.1 mu(I), ill-posed at every I, and with Barker
    & Gray's regularised mu(I) (mu_inf = 0.3 opens its well-posed window): mu(I) grows slip lines
    one cell wide by 0.2 s (0, 5 cells at 0.1, 0.2 s; 4 at 0.3 s when this test ran on to 0.3 s;
    asserted >= 3 in one frame), the regularised law none, as sec. I.5 expected; the fronts stay
    close (the regularised sand is weaker at small I; 0.2 s runout 0.2912 / 0.2927 m, 0.3 s
    0.3427 / 0.3444 m; asserted within 5 %). At 96x40 neither
    grows any since the Coulomb base takes the normal traction (2026-12-17; with the wall
    pressure alone mu(I) had 5 there). validation/collapses.md, section "Regularised mu(I)", has
    the grid-study runs."""
    from slidewave.analysis.granular import slip_line_cells
    from slidewave.io.vtk import read_pvd, read_vtr

    reg = ('materials.sand.viscosity={model="mu_I_regularised", mu1=0.595, mu2=0.895, I0=0.25, d=1e-3, '
           'rho_s=1430.0, mu_inf=0.3, nu_min=1e-4, nu_max=1.0}')
    lines, runout = {}, {}
    for label, extra in (("mu_I", []), ("regularised", [reg])):
        ov = ["domain.cells=[192,80]", "time.end=0.2", "output.every=0.1"] + extra
        out = tmp_path / label
        s = run_case(load_case(examples_dir() / "balmforth_kerswell.toml", ov), out, progress=False)
        assert s["status"] == "completed"
        lines[label] = [slip_line_cells(f["D_norm"], f["alpha.sand"])[0]
                        for f in (read_vtr(p)[1] for _, p in read_pvd(out / "fields.pvd")[1:])]
        runout[label] = s["probes"]["runout"]
    print("C4 192x80 slip-line cells at 0.1, 0.2 s:", lines, "runout:", runout)
    assert max(lines["mu_I"]) >= 3
    assert max(lines["regularised"]) == 0
    assert abs(runout["regularised"] - runout["mu_I"]) / runout["mu_I"] < 0.05


@pytest.mark.parametrize("nu, sigma_exact", [(2.5e-3, 0.52923), (4.0e-3, -0.43867)])
def test_a_film_wave_grows_or_decays_at_the_orr_sommerfeld_rate(nu, sigma_exact):
    """examples/roll_waves.toml with a Newtonian film (h0 = 20 mm, 35 deg, periodic over 20 h0,
    air above), its depth perturbed by 2 % in the longest wave (k h0 = 0.314), 200 x 32 cells,
    1.5 s: the wave's amplitude grows (R = U_s h / nu = 3.60) or decays (R = 1.41) at the exact
    linear rate (the Orr-Sommerfeld surface mode, ``analysis.film_stability``; the long-wave first
    term would say +2.15 and -0.28 1/s) and travels at its speed. The coarse version of
    validation/roll_waves.py (3 s; sigma - exact = +0.018 / +0.016 1/s, 3.4 % / 3.7 % of it, at
    200 x 32 and +0.003 / +0.010 1/s at 400 x 64; the speed 0.2 - 0.3 % fast)."""
    import sys

    sys.path.insert(0, str(Path(__file__).parents[1] / "validation"))
    import roll_waves

    from slidewave.analysis.film_stability import film_wave

    r = roll_waves.run("newtonian", nu, 1, t_end=1.5, save=False)
    sigma, c = film_wave(2 * np.pi / 0.4, 0.02, nu, 9.81, np.arctan(0.7))
    assert sigma == pytest.approx(sigma_exact, rel=1e-4)
    print(f"film wave nu {nu}: sigma {r['sigma']:+.4f} (exact {sigma:+.4f}), c {r['c']:.4f} (exact {c:.4f}) m/s")
    assert r["failed"] is None and r["v_ok"] and r["p_ok"]
    assert abs(r["sigma"] - sigma) < 0.05 * abs(sigma)
    assert abs(r["c"] / c - 1) < 0.01
    assert abs(r["volume_change"]) < 1e-12
