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
