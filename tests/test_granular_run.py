"""Granular slide in the two-component model: a registered rheology (mu(I)) in the solver."""
import numpy as np

from slidewave import examples_dir
from slidewave.io.case import load_case
from slidewave.runner import run_case


def test_granular_collapse_mu_I_coarse(tmp_path):
    """C4 on a coarse grid for 0.3 s: stable at convective steps (hundreds of times the viscous
    limit of nu_max = 1 m^2/s), sand volume to 1e-10, the viscosity truncated to [nu_min, nu_max]
    with the resting core at nu_max and the flowing front below it, and the front moving out."""
    case = load_case(examples_dir() / "balmforth_kerswell.toml",
                     ["domain.cells=[48,20]", "time.end=0.3", "output.every=0.3"])
    s = run_case(case, tmp_path, progress=False)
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


def bagnold_profile(z, h, tan_theta, g_normal, mu1, mu2, I0, d):
    """Steady mu(I) velocity down an incline (m/s): tau/p = tan(theta) = mu(I) at every depth
    fixes I = I0 (tan - mu1) / (mu2 - tan); with p = rho g cos(theta) (h - z) and
    gamma_dot = I sqrt(p / rho) / d (I = 2 d ||D|| sqrt(rho/p), II.29, ||D|| = gamma_dot / 2)
    the shear rate integrates to (2/3) (I / d) sqrt(g cos) (h^1.5 - (h - z)^1.5)."""
    I = I0 * (tan_theta - mu1) / (mu2 - tan_theta)
    return (2.0 / 3.0) * (I / d) * np.sqrt(g_normal) * (h ** 1.5 - (h - z) ** 1.5)


def test_incline_bagnold_matches_analytic_mu_I_profile():
    """examples/incline_bagnold.toml as shipped (40 cells across the 20 mm depth, 10 s from rest):
    the steady velocity profile is the analytic mu(I) (Bagnold) profile within 1 % of the surface
    speed at every cell, and it is steady (the surface speed changed < 0.1 % over the last 0.7 s)."""
    from helpers import simulate

    case = load_case(examples_dir() / "incline_bagnold.toml")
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
    print(f"Bagnold, 40 cells: max error {100 * err:.3f} % of the surface speed {exact.max():.4f} m/s, "
          f"{len(infos)} steps")
    assert err < 0.01
    # steadiness: the last ~200 steps (0.7 s) no longer change the profile
    assert abs(infos[-1].umax - infos[-200].umax) / infos[-1].umax < 1e-3
    assert np.max(np.abs(np.asarray(state.u[1]))) < 1e-8 * ux.max()
