"""Particle pressure (II.37, II.40, II.43-II.44) with Table II.1 / II.2 parameters."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from slidewave.rheology.particle_pressure import (CriticalStateLine, PackingDensityError,
                                                  PhiIPressure, PhiJPressure, phi_hat_m)
from slidewave.rheology.registry import RheologyError, make_particle_pressure

CSL = dict(a=130.0, phi_rlp=0.53, phi_rcp=0.63)
PHI_I = PhiIPressure(**CSL, rho_g=2600.0, d=1e-3, dphi=0.1, phi_bar=0.6)           # Table II.1
PHI_J = PhiJPressure(**CSL, nu_c=1.2e-5, rho_c=1000.0, phi_m=0.585, S0=5.0)       # Table II.2
LINE = CriticalStateLine(**CSL)


def test_critical_state_line_by_hand():
    # phi = 0.60: 130 * 0.07 / 0.03 = 303.33 Pa; phi = (rlp + rcp)/2: p = a
    assert float(LINE.p_s(0.60)) == pytest.approx(130 * 0.07 / 0.03, rel=1e-12)
    assert float(LINE.p_s(0.58)) == pytest.approx(130.0, rel=1e-12)
    assert float(LINE.p_s(0.53)) == 0.0


def test_superposed_relations_equal_critical_state_at_rest():
    phi = jnp.linspace(0.0, 0.629, 64)
    np.testing.assert_allclose(PHI_I.p_s(phi, 0.0), LINE.p_s(phi), rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(PHI_J.p_s(phi, 0.0), LINE.p_s(phi), rtol=1e-14, atol=1e-12)


def test_phi_I_by_hand():
    # phi = 0.6, ||S|| = 10 1/s: 303.33 + 2600 (0.6/0.6) (2 * 10 * 1e-3 * 0.1 / 0.03)^2
    expected = 130 * 0.07 / 0.03 + 2600 * (2 * 10 * 1e-3 * 0.1 / 0.03) ** 2
    assert expected == pytest.approx(314.8889, abs=1e-4)
    assert float(PHI_I.p_s(0.6, 10.0)) == pytest.approx(expected, rel=1e-12)
    # the dynamic part vanishes at phi_g = 0 (factor phi_g / phi_bar)
    assert float(PHI_I.p_s(0.0, 100.0)) == pytest.approx(float(LINE.p_s(0.0)), rel=1e-14)


def test_phi_J_by_hand():
    # creeping: ||S|| = 1 < S0: phi_hat_m = 0.585 + 0.045 * 4 = 0.765, phi = 0.55
    ph = 0.585 + 0.045 * (5.0 - 1.0)
    creep = 130 * 0.02 / 0.08 + 2 * 1.2e-5 * 1000 * 1.0 / (ph / 0.55 - 1) ** 2
    assert creep == pytest.approx(32.65706, abs=1e-5)
    assert float(PHI_J.p_s(0.55, 1.0)) == pytest.approx(creep, rel=1e-12)
    # flowing: ||S|| = 10 >= S0: phi_hat_m = phi_m = 0.585
    flow = 130 * 0.02 / 0.08 + 2 * 1.2e-5 * 1000 * 10.0 / (0.585 / 0.55 - 1) ** 2
    assert flow == pytest.approx(91.7653, abs=1e-4)
    assert float(PHI_J.p_s(0.55, 10.0)) == pytest.approx(flow, rel=1e-12)


def test_phi_hat_m_continuous_at_S0():
    eps = 1e-10
    lo = float(phi_hat_m(5.0 - eps, 0.585, 0.63, 5.0))
    assert lo == pytest.approx(0.585, abs=1e-10)
    assert float(phi_hat_m(5.0, 0.585, 0.63, 5.0)) == 0.585
    assert float(PHI_J.p_s(0.55, 5.0 - eps)) == pytest.approx(float(PHI_J.p_s(0.55, 5.0)),
                                                               rel=1e-8)


def test_invalid_states_are_flagged_and_stop():
    assert float(LINE.p_s(0.63)) == np.inf and float(PHI_I.p_s(0.64, 1.0)) == np.inf
    assert bool(PHI_J.invalid(0.59, 10.0)) and not bool(PHI_J.invalid(0.59, 1.0))
    assert float(PHI_J.p_s(0.59, 10.0)) == np.inf  # ||S|| >= S0 and phi_g >= phi_m
    phi = jnp.array([[0.55, 0.60], [0.631, 0.62]])
    with pytest.raises(PackingDensityError, match=r"phi_g = 0.631 at index \(1, 0\)"):
        PHI_I.check(phi, 1.0)
    PHI_I.check(jnp.array([0.55, 0.62]), 1.0)  # valid: no error
    assert np.asarray(jax.jit(PHI_I.invalid)(phi, jnp.zeros(()))).tolist() == [[False, False],
                                                                               [True, False]]


def test_gradients_finite_in_valid_range():
    phi = jnp.linspace(0.0, 0.62, 32)
    for model in (LINE, PHI_I, PHI_J):
        g = jax.jit(jax.grad(lambda ph: jnp.sum(model.p_s(ph, 2.0))))(phi)
        assert bool(jnp.all(jnp.isfinite(g))) and bool(jnp.all(g > 0))


def test_critical_packing_inverts_pressure():
    p = jnp.array([10.0, 130.0, 1000.0])
    for model, S in ((LINE, 0.0), (PHI_I, 10.0), (PHI_J, 10.0), (PHI_J, 1.0)):
        phi = model.critical_packing(p, S)
        np.testing.assert_allclose(model.p_s(phi, S), p, rtol=1e-9)
    assert float(LINE.critical_packing(130.0)) == pytest.approx(0.58, abs=1e-12)


def test_registry():
    m = make_particle_pressure({"model": "phi_J", **CSL, "nu_c": 1.2e-5, "rho_c": 1000.0,
                                "phi_m": 0.585, "S0": 5.0})
    assert m == PHI_J and hash(m) == hash(PHI_J)
    with pytest.raises(RheologyError) as e:
        make_particle_pressure({"model": "critical_state", "a": 130, "phi_rlp": 0.63,
                                "phi_rcp": 0.53})
    assert str(e.value) == ("particle_pressure.phi_rcp: value 0.53 is not allowed "
                            "(must be > phi_rlp (0.63))")
    with pytest.raises(RheologyError, match="particle_pressure.model"):
        make_particle_pressure({"model": "kinetic_theory"})
