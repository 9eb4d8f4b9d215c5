"""Model registry: names, parameters, one-line field-named errors, frozen hashable models."""
import math

import jax
import jax.numpy as jnp
import pytest

from slidewave.rheology.registry import VISCOSITY_MODELS, RheologyError, make_viscosity

TRUNC = {"nu_min": 1e-5, "nu_max": 1.0}
MU_I = {"mu1": 0.595, "mu2": 0.95, "I0": 0.3, "d": 5e-4, "rho_s": 2500}
VALID = {
    "newtonian": {"nu": 1e-6},
    "drucker_prager": {"phi": 36.5, **TRUNC},
    "mohr_coulomb": {"mu": 0.5, **TRUNC},
    "matsuoka_nakai": {"phi": 36.5, **TRUNC},
    "mu_I": {**MU_I, **TRUNC},
    "mu_I_mohr_coulomb": {**MU_I, **TRUNC},
    "mu_I_matsuoka_nakai": {**MU_I, **TRUNC},
    "mu_J": {"mu1": 0.34, "mu2": 0.74, "J0": 0.005, "phi_m": 0.585, "nu_c": 1.2e-5,
             "rho_c": 1000, **TRUNC},
    "mu_I_regularised": {"mu1": 0.342, "mu2": 0.557, "I0": 0.069, "d": 5e-4, "rho_s": 2500,
                         "alpha": 1.9, "mu_inf": 0.0, **TRUNC},
}


def error(spec, **kw):
    with pytest.raises(RheologyError) as e:
        make_viscosity(spec, **kw)
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def test_all_names_registered_and_constructible():
    assert set(VALID) == set(VISCOSITY_MODELS)
    for name, spec in VALID.items():
        m = make_viscosity({"model": name, **spec})
        assert hash(m) == hash(make_viscosity({"model": name, **spec}))
        assert m.is_newtonian == (name == "newtonian")
        assert m.is_newtonian or (m.nu_min, m.nu_max) == (1e-5, 1.0)


def test_models_are_static_jit_arguments():
    f = jax.jit(lambda m, D, p: m.nu(D, p, 1430.0), static_argnums=0)
    D = jnp.diag(jnp.array([1.0, -1.0, 0.0]))
    m = make_viscosity({"model": "mu_I", **MU_I, **TRUNC})
    assert float(f(m, D, 100.0)) == pytest.approx(float(m.nu(D, 100.0, 1430.0)))


def test_example_spec_of_the_issue():
    m = make_viscosity({"model": "mu_I", "mu1": 0.595, "mu2": 0.95, "I0": 0.3, "d": 5e-4,
                        "rho_s": 2500, "nu_min": 1e-5, "nu_max": 1.0})
    assert m.friction.mu1 == 0.595 and m.nu_min == 1e-5 and m.surface == "DP"
    assert make_viscosity({"model": "mohr_coulomb", "phi": 30, **TRUNC}).friction.mu == \
        pytest.approx(0.5)


def test_error_messages():
    assert error({"model": "mu_I", **MU_I, **TRUNC, "mu1": -0.3}) == \
        "viscosity.mu1: value -0.3 is not allowed (must be > 0)"
    msg = error({"model": "mu_X"})
    assert msg.startswith("viscosity.model: value 'mu_X' is not allowed (one of: newtonian, ")
    assert all(name in msg for name in VISCOSITY_MODELS)
    assert error({"model": "mu_I", **MU_I, **TRUNC, "I_0": 0.3}).startswith(
        "viscosity.I_0: value 0.3 is not allowed (unknown parameter for model 'mu_I'; known: ")
    assert error({"model": "mu_I", **{k: v for k, v in MU_I.items() if k != "d"}, **TRUNC}) == \
        "viscosity.d: value <missing> is not allowed (required; must be > 0)"
    assert error({"model": "mu_I", **MU_I, "nu_min": 1.0, "nu_max": 0.1}) == \
        "viscosity.nu_max: value 0.1 is not allowed (must be > nu_min (1.0))"
    assert error({"model": "mu_I", **MU_I, **TRUNC, "mu2": 0.5}) == \
        "viscosity.mu2: value 0.5 is not allowed (must be >= mu1 (0.595))"
    assert "must be < 1" in error({"model": "mu_I_matsuoka_nakai", **MU_I, **TRUNC, "mu2": 1.2})
    assert error({"model": "drucker_prager", "phi": 95, **TRUNC}) == \
        "viscosity.phi: value 95.0 is not allowed (must be > 0 and < 90)"
    assert "exactly one of phi or mu" in error({"model": "drucker_prager", "phi": 30, "mu": 0.5,
                                                **TRUNC})
    assert error({"model": "drucker_prager", "phi": "36.5", **TRUNC}) == \
        "viscosity.phi: value '36.5' is not allowed (must be a finite number)"
    assert error({"model": "drucker_prager", "phi": True, **TRUNC}).startswith("viscosity.phi:")
    assert error({"model": "drucker_prager", "phi": math.nan, **TRUNC}).startswith(
        "viscosity.phi: value nan")
    assert error({"model": "mu_J"}, section="phases.slide.viscosity").startswith(
        "phases.slide.viscosity.mu1: value <missing>")
    assert error(["mu_I"]).startswith("viscosity: value ['mu_I'] is not allowed")
    e = RheologyError("viscosity.mu1", -0.3, "must be > 0")
    assert (e.field, e.value, e.allowed) == ("viscosity.mu1", -0.3, "must be > 0")
    assert isinstance(e, ValueError)


def test_newtonian_nu_or_mu():
    m = make_viscosity({"model": "newtonian", "nu": 1.48e-5})
    assert m.nu_const == 1.48e-5
    assert float(m.nu(jnp.eye(3), 0.0, 1.0)) == 1.48e-5
    w = make_viscosity({"model": "newtonian", "mu": 1e-3})
    assert w.nu_const is None
    assert float(w.nu(jnp.eye(3), 0.0, 1000.0)) == pytest.approx(1e-6)
    assert make_viscosity({"model": "newtonian", "mu": 1e-3, "rho": 1000}).nu_const == \
        pytest.approx(1e-6)
    assert "exactly one of nu or mu" in error({"model": "newtonian", "nu": 1e-6, "mu": 1e-3})
    assert error({"model": "newtonian"}).startswith("viscosity.nu: value <missing>")
    assert error({"model": "newtonian", "nu": 1e-6, "nu_max": 1}).startswith("viscosity.nu_max")
