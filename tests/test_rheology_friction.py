"""Friction laws: mu(I) (II.29-II.30), mu(J) (II.31-II.33), Barker & Gray regularised mu(I)."""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from slidewave.rheology.friction import (barker_gray_C, barker_gray_I1N, barker_gray_min_mu_inf, inertial_number,
                                         mu_I, mu_I_extended, mu_I_regularised, mu_J,
                                         stokes_number, viscous_number)
from slidewave.rheology.registry import RheologyError, make_viscosity

T1 = dict(mu1=0.595, mu2=0.895, I0=0.25)                 # Table II.1
T2 = dict(mu1=0.34, mu2=0.74, J0=0.005, phi_m=0.585)     # Table II.2
BG = dict(mu1=0.342, mu2=0.557, I0=0.069)                # Barker & Gray (2017) example


def test_dimensionless_numbers_by_hand():
    # ||S|| = 10 1/s, d = 1 mm, rho_g = 2600, p_s = 1000 Pa
    assert float(inertial_number(10.0, 1000.0, 1e-3, 2600.0)) == pytest.approx(
        2 * 1e-3 * 10 * math.sqrt(2.6), rel=1e-14)
    # Table II.2 fluid, ||S|| = 1 1/s, p_s = 100 Pa: J = 2.4e-4
    assert float(viscous_number(1.0, 100.0, 1.2e-5, 1000.0)) == pytest.approx(2.4e-4, rel=1e-13)
    # Paper II: St of order 1e3 for the subaerial case (||S|| = 10, air)
    st = float(stokes_number(10.0, 1e-3, 2600.0, 1.48e-5, 1.0))
    assert 1e2 < st < 1e4
    assert float(inertial_number(1.0, 0.0, 1e-3, 2600.0)) == math.inf


def test_mu_I_limits():
    assert float(mu_I(1e-14, **T1)) == pytest.approx(T1["mu1"], abs=1e-13)
    assert float(mu_I(0.0, **T1)) == T1["mu1"]
    assert float(mu_I(1e14, **T1)) == pytest.approx(T1["mu2"], abs=1e-13)
    assert float(mu_I(jnp.inf, **T1)) == T1["mu2"]
    assert float(mu_I(T1["I0"], **T1)) == pytest.approx((T1["mu1"] + T1["mu2"]) / 2, rel=1e-15)
    I = np.logspace(-8, 8, 50)
    assert np.all(np.diff(np.asarray(mu_I(I, **T1))) > 0)


def test_mu_J_limits():
    assert float(mu_J(0.0, **T2)) == T2["mu1"]
    assert float(mu_J(1e-16, **T2)) == pytest.approx(T2["mu1"], abs=1e-7)
    for J in (1e2, 1e4, 1e6):  # mu - (J + 5/2 phi_m sqrt J) -> mu2
        extra = J + 2.5 * T2["phi_m"] * math.sqrt(J)
        assert float(mu_J(J, **T2)) - extra == pytest.approx(
            T2["mu2"] - (T2["mu2"] - T2["mu1"]) * T2["J0"] / (T2["J0"] + J), rel=1e-9)
    J = 1e8
    assert float(mu_J(J, **T2)) - J - 2.5 * T2["phi_m"] * 1e4 == pytest.approx(T2["mu2"],
                                                                               abs=1e-6)


def test_barker_gray_C_matches_finite_differences():
    I = np.logspace(-4, 1, 40)
    h = 1e-6
    mu = lambda I: BG["mu1"] + (BG["mu2"] - BG["mu1"]) * I / (BG["I0"] + I)  # noqa: E731
    nu = I * (mu(I * (1 + h)) - mu(I * (1 - h))) / (2 * h * I) / mu(I)
    C_fd = 4 * nu ** 2 - 4 * nu + mu(I) ** 2 * (1 - nu / 2) ** 2
    np.testing.assert_allclose(barker_gray_C(I, **BG), C_fd, rtol=1e-7, atol=1e-9)
    # constant friction (Drucker-Prager) is ill-posed: C = mu^2 > 0
    assert barker_gray_C(0.1, 0.5, 0.5, 0.3) == pytest.approx(0.25)


def test_barker_gray_regularisation():
    I1N = barker_gray_I1N(**BG)
    assert 1e-4 < I1N < 1e-1
    assert barker_gray_C(I1N, **BG) == pytest.approx(0.0, abs=1e-9)
    assert barker_gray_C(1.01 * I1N, **BG) < 0 < barker_gray_C(0.99 * I1N, **BG)
    alpha = 1.9
    A = I1N * math.exp(alpha / float(mu_I(I1N, **BG)) ** 2)
    reg_j = jax.jit(lambda I: mu_I_regularised(I, **BG, alpha=alpha, I1N=I1N, A_minus=A))
    reg = lambda I: np.asarray(reg_j(jnp.asarray(I, dtype=float)))  # noqa: E731
    # continuous at I1N, the standard curve above, well-posed (C < 0) below
    assert reg(I1N * (1 - 1e-9)) == pytest.approx(float(mu_I(I1N, **BG)), rel=1e-8)
    I_hi = np.logspace(math.log10(I1N), 1, 30)
    np.testing.assert_allclose(reg(I_hi), mu_I(I_hi, **BG), rtol=1e-14)
    I_lo = np.logspace(-12, math.log10(I1N) - 1e-6, 30)
    mu_lo = reg(I_lo)
    nu_lo = mu_lo ** 2 / (2 * alpha)  # I mu'/mu of sqrt(alpha / ln(A/I))
    C_lo = 4 * nu_lo ** 2 - 4 * nu_lo + mu_lo ** 2 * (1 - nu_lo / 2) ** 2
    assert np.all(C_lo < 0)
    assert np.all(np.diff(mu_lo) > 0) and mu_lo[0] < 0.25
    assert reg(np.zeros(30))[0] == 0.0


def test_table_II1_mu_I_has_no_well_posed_range():
    """Beyond the thesis: with Table II.1 (mu1 0.595, mu2 0.895, I0 0.25) C > 0 everywhere,
    so the Barker & Gray construction does not exist and the registry says so."""
    I = np.logspace(-10, 4, 2000)
    assert np.all(barker_gray_C(I, **T1) > 0)
    assert barker_gray_I1N(**T1) is None
    with pytest.raises(RheologyError, match=r"nowhere well-posed.*mu_inf > 0\.218"):
        make_viscosity({"model": "mu_I_regularised", **T1, "d": 1e-3, "rho_s": 2600,
                        "nu_min": 1e-4, "nu_max": 1.0})


def test_smallest_mu_inf_opens_a_well_posed_range():
    """The high-I term mu_inf I^2 / (I0 + I) opens a well-posed window for Table II.1 from
    mu_inf = 0.2175 on: just below it C > 0 everywhere, just above there is an I_1^N."""
    m = barker_gray_min_mu_inf(**T1)
    assert 0.2 < m < 0.23
    assert barker_gray_I1N(**T1, mu_inf=m - 1e-4) is None
    assert barker_gray_I1N(**T1, mu_inf=m + 1e-4) is not None
    assert barker_gray_min_mu_inf(**BG) == 0.0  # Barker & Gray's own curve needs no mu_inf
    fr = make_viscosity({"model": "mu_I_regularised", **T1, "mu_inf": 0.3, "d": 1e-3, "rho_s": 1430,
                         "nu_min": 1e-4, "nu_max": 1.0}).friction
    assert np.all(barker_gray_C(np.logspace(np.log10(fr.I1N) + 1e-6, 0, 50), **T1, mu_inf=0.3) < 0)


def test_mu_inf_extension():
    assert float(mu_I_extended(2.0, **BG, mu_inf=0.0)) == pytest.approx(float(mu_I(2.0, **BG)))
    assert float(mu_I_extended(2.0, **BG, mu_inf=0.05)) == pytest.approx(
        (BG["mu1"] * BG["I0"] + BG["mu2"] * 2.0 + 0.05 * 4.0) / (BG["I0"] + 2.0), rel=1e-14)
