"""Table I.1 (element test, phi = 36.5 deg) and the Matsuoka-Nakai closed form (I.29-I.34)."""
import math

import jax
import numpy as np
import pytest

from slidewave.rheology.element_test import THESIS_TABLE_I1, element_strain, element_test
from slidewave.rheology.kinematics import principal_strain_rates
from slidewave.rheology.yield_surfaces import (k_mn, lode_factor_mn, matsuoka_nakai_x_direct,
                                               matsuoka_nakai_x_printed)

COLUMNS = ("eta_D_over_p", "Tdev_over_p", "Tdev_rel", "T_over_p", "T_rel")

# The one cell where the thesis contradicts itself: MN at -30 deg prints ||T_dev||/p = 0.756
# (relative 1.27) next to eta||D||/p = 0.380 (so ||T_dev||/p = 2 x 0.380 = 0.760) and
# ||T||/p = 0.862 = sqrt(0.760^2 + 1/6). 0.756 is within 0.005 of our 0.7596, but its
# relative value 1.27 = 0.756/0.595 is not within 0.005 of ours (1.277).
MISPRINT = ((-30, "MN"), "Tdev_rel")


@pytest.fixture(scope="module")
def rows():
    return element_test(36.5)


def test_table_I1_has_nine_rows(rows):
    assert [(r["lode_deg"], r["model"]) for r in rows] == list(THESIS_TABLE_I1)


def test_table_I1_reproduced_within_0p005(rows):
    for r in rows:
        key = (r["lode_deg"], r["model"])
        for col, expected in zip(COLUMNS, THESIS_TABLE_I1[key]):
            if (key, col) == MISPRINT:
                continue
            assert abs(r[col] - expected) <= 0.005, (key, col, r[col], expected)


def test_table_I1_misprint_is_the_thesis_not_us(rows):
    r = next(r for r in rows if (r["lode_deg"], r["model"]) == MISPRINT[0])
    x, tdev, rel, t, _ = THESIS_TABLE_I1[MISPRINT[0]]
    # the thesis' own columns: 2 eta||D||/p = 0.760 and ||T||/p = 0.862 fits our 0.7596,
    # while 0.756 would have printed ||T||/p = 0.859
    assert abs(2 * x - r["Tdev_over_p"]) < 0.001
    assert round(math.sqrt(r["Tdev_over_p"] ** 2 + 1 / 6), 3) == t == 0.862
    assert round(math.sqrt(tdev ** 2 + 1 / 6), 3) == 0.859
    assert r["Tdev_rel"] == pytest.approx(1.2771, abs=1e-4)
    assert abs(r["Tdev_rel"] - 0.760 / 0.595) < 0.001
    assert abs(r["Tdev_rel"] - rel) > 0.005


def test_specific_values(rows):
    get = {(r["lode_deg"], r["model"]): r for r in rows}
    mu = math.sin(math.radians(36.5))
    assert get[(0, "DP")]["eta_D_over_p"] == pytest.approx(mu / 2, rel=1e-14)
    # Mohr-Coulomb (I.28) at -30 deg by hand
    assert get[(-30, "MC")]["eta_D_over_p"] == pytest.approx(
        mu / 2 * math.sqrt(3) / (1.5 - 0.5 * mu), rel=1e-13)
    assert get[(-30, "MN")]["eta_D_over_p"] == pytest.approx(0.37982, abs=1e-5)
    assert get[(30, "MN")]["eta_D_over_p"] == pytest.approx(0.26402, abs=1e-5)


def test_T_over_p_is_norm_of_Tdev_minus_p_over_3(rows):
    """The thesis' ||T||/p = ||T_dev - (p/3) I|| / p, not ||T|| of T = T_dev - p I (I.8)."""
    for r in rows:
        D = np.asarray(element_strain(r["lode_deg"]))
        Tdev = 2 * r["eta_D_over_p"] * D
        n = lambda A: math.sqrt(0.5 * np.trace(A @ A))  # noqa: E731
        assert r["T_over_p"] == pytest.approx(n(Tdev - np.eye(3) / 3), rel=1e-12)
        assert n(Tdev - np.eye(3)) > 1.3


@pytest.mark.parametrize("phi_deg", [15.0, 36.5, 50.0])
def test_mn_closed_form_equals_direct_solve_all_lode_angles(phi_deg):
    mu = math.sin(math.radians(phi_deg))
    k = k_mn(mu)
    thetas = np.radians(np.linspace(-30.0, 30.0, 121))
    d = np.asarray(principal_strain_rates(thetas))
    D = np.einsum("ni,ij->nij", d, np.eye(3))
    closed = mu / 2 * np.asarray(jax.jit(lode_factor_mn)(D, mu))
    direct = np.array([matsuoka_nakai_x_direct(Di, k) for Di in D])
    np.testing.assert_allclose(closed, direct, rtol=1e-11, atol=0)


def _cubic_residual(k, theta_deg, x):
    d = np.asarray(principal_strain_rates(np.radians(theta_deg)))
    return 8 * k * np.prod(d) * x ** 3 + 4 * (k - 3) * x ** 2 - (k - 9)


def test_mn_printed_closed_form_fails_except_near_plus_30():
    """(I.30-I.33) as printed agree with (I.29) only for theta >~ 21.4 deg: at -30 deg they
    give 0.275 (not a root; the physical root is 0.380), for -21.3 < theta < 0 a negative root,
    for 0 < theta < 21.4 deg no root at all."""
    k = k_mn(math.sin(math.radians(36.5)))

    def printed(theta_deg):
        return matsuoka_nakai_x_printed(np.diag(principal_strain_rates(np.radians(theta_deg))), k)

    def direct(theta_deg):
        return matsuoka_nakai_x_direct(np.diag(principal_strain_rates(np.radians(theta_deg))), k)

    for th in (21.5, 25.0, 29.9, 30.0):
        assert printed(th) == pytest.approx(direct(th), rel=1e-10)
    assert printed(30.0) == pytest.approx(0.26402, abs=1e-5)
    assert direct(-30.0) == pytest.approx(0.37982, abs=1e-5)
    assert printed(-30.0) == pytest.approx(0.27473, abs=1e-5)
    assert abs(_cubic_residual(k, -30.0, printed(-30.0))) > 1.0
    for th in (-21.0, -10.0, -1.0):
        assert printed(th) < 0 and abs(_cubic_residual(k, th, printed(th))) < 1e-10
    assert abs(_cubic_residual(k, 10.0, printed(10.0))) > 1.0


def test_text_claims_of_section_I3(rows):
    """I.3: MC exceeds DP by 44 % in triaxial compression; DP would need phi = 59 deg."""
    mc = next(r for r in rows if (r["lode_deg"], r["model"]) == (-30, "MC"))
    assert round(mc["Tdev_rel"] - 1, 2) == 0.44
    assert math.degrees(math.asin(mc["Tdev_over_p"])) == pytest.approx(59.0, abs=0.1)
