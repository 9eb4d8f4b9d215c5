"""Barodesy (I.17-I.19), associated flow rule (I.20) and alignment (Fig. I.2)."""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from slidewave.rheology.reference_stress import (alignment_direction,
                                                 associated_flow_direction_mn, barodesy_alpha,
                                                 barodesy_strain_direction, barodesy_stress)
from slidewave.rheology.yield_surfaces import f_matsuoka_nakai, k_mn

MU = math.sin(math.radians(36.5))
K = k_mn(MU)
TXC = jnp.diag(jnp.array([-2.0, 1.0, 1.0])) / math.sqrt(3)
TXE = -TXC
SHR = jnp.diag(jnp.array([-1.0, 0.0, 1.0]))


def test_k_mn_and_alpha_by_hand():
    assert K == pytest.approx((9 - 3 * MU ** 2) / (1 - MU ** 2), rel=1e-15)
    assert K == pytest.approx(12.28525, abs=1e-5)
    r = math.sqrt((K - 1) * (K - 9))
    assert float(barodesy_alpha(K)) == pytest.approx(
        math.sqrt(2 / 3) * math.log((K - 1 - r) / (K - 1 + r)), rel=1e-14)
    assert float(barodesy_alpha(K)) == pytest.approx(-0.98554, abs=1e-5)


@pytest.mark.parametrize("phi", [20.0, 36.5, 45.0])
def test_barodesy_meets_matsuoka_nakai_in_triaxial_states(phi):
    k = k_mn(math.sin(math.radians(phi)))
    a = barodesy_alpha(k)
    for D in (TXC, 3.0 * TXE):
        T = barodesy_stress(D, 250.0, a)
        assert float(-jnp.trace(T) / 3) == pytest.approx(250.0, rel=1e-13)  # p kept
        assert float(f_matsuoka_nakai(T, k)) == pytest.approx(0.0, abs=1e-10)
    # in shear Barodesy's critical stress lies close to, not on, the MN surface
    assert 0 < abs(float(f_matsuoka_nakai(barodesy_stress(SHR, 1.0, a), k))) < 0.05


def test_barodesy_round_trip():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(5, 3, 3))
    D = jnp.asarray(A + np.swapaxes(A, 1, 2))
    D = D - jnp.trace(D, axis1=1, axis2=2)[:, None, None] / 3 * jnp.eye(3)
    T = barodesy_stress(D, 1.0, barodesy_alpha(K))
    Dh = barodesy_strain_direction(T)
    n = jnp.sqrt(0.5 * jnp.sum(D * D, axis=(1, 2)))
    np.testing.assert_allclose(Dh, D / n[:, None, None], atol=1e-12)


def test_flow_rules_agree_in_triaxial_states_differ_in_shear():
    """Fig. I.2: all three coincide for TXC / TXE; in shear alignment is closer to Barodesy
    than the associated flow rule is."""
    def on_mn(D):  # stress on the MN surface under alignment
        from slidewave.rheology.yield_surfaces import lode_factor_mn
        x = MU / 2 * float(lode_factor_mn(D, MU))
        return -jnp.eye(3) + 2 * x * D / math.sqrt(0.5 * float(jnp.sum(D * D)))

    def angle(A, B):
        return math.degrees(math.acos(min(1.0, float(0.5 * jnp.sum(A * B)))))

    directions = jax.jit(lambda T: (alignment_direction(T), associated_flow_direction_mn(T, K),
                                    barodesy_strain_direction(T)))
    for D in (TXC, TXE):
        al, af, ba = directions(on_mn(D))
        assert angle(al, af) < 1e-5 and angle(al, ba) < 1e-5
    al, af, ba = directions(on_mn(SHR))
    assert angle(al, af) > 5.0
    assert angle(al, ba) < angle(af, ba)
