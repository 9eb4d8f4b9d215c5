"""Strain-rate kinematics (I.4-I.12): invariants, norm, Lode angle, 2D planar and axisymmetric."""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp

from slidewave.rheology.kinematics import (invariants, lode_angle, lode_sin3, norm,
                                           principal_strain_rates, strain_rate,
                                           velocity_gradient_axisymmetric,
                                           velocity_gradient_planar)

DEG = math.pi / 180

# jitted once per shape: eager JAX dispatch would dominate the test time
lode_j = jax.jit(lode_angle)
norm_j = jax.jit(norm)
inv_j = jax.jit(invariants)
grad_lode = jax.jit(jax.grad(lode_angle))
grad_norm = jax.jit(jax.grad(norm))
grad_sin3 = jax.jit(jax.grad(lode_sin3))


def rotation(a, b, c):
    ca, sa, cb, sb, cc, sc = (math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c),
                              math.sin(c))
    Rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    Rx = np.array([[1, 0, 0], [0, cc, -sc], [0, sc, cc]])
    return Rz @ Ry @ Rx


def test_strain_rate_and_planar_assembly():
    L = velocity_gradient_planar(1.0, 2.0, 3.0, -1.0)
    np.testing.assert_allclose(L, [[1, 2, 0], [3, -1, 0], [0, 0, 0]])
    np.testing.assert_allclose(strain_rate(L), [[1, 2.5, 0], [2.5, -1, 0], [0, 0, 0]])


def test_norm_is_half_trace_not_frobenius():
    gamma = 3.0  # simple shear du_x/dy = gamma: ||D|| = gamma / 2
    D = strain_rate(jnp.array([[0, gamma, 0], [0, 0, 0], [0, 0, 0]]))
    assert float(norm(D)) == pytest.approx(gamma / 2, rel=1e-15)


@settings(max_examples=50, deadline=None)
# entries below 1e-100 set to 0: the reference, numpy's eigvalsh, is what fails there (an entry
# of 5e-162 beside 0.75 gave eigenvalues whose I2 was -0.142857 for the exact -0.140625,
# found by hypothesis on 2026-12-22; the invariants themselves were exact)
@given(hnp.arrays(np.float64, (3, 3), elements=st.floats(-10, 10).map(lambda x: 0.0 if abs(x) < 1e-100 else x)))
def test_invariants_match_eigenvalues(A):
    S = 0.5 * (A + A.T)
    w = np.linalg.eigvalsh(S)
    I1, I2, I3 = (float(v) for v in inv_j(jnp.asarray(S)))
    scale = 1 + np.max(np.abs(w)) ** 3
    assert I1 == pytest.approx(w.sum(), abs=1e-12 * scale)
    assert I2 == pytest.approx(w[0] * w[1] + w[1] * w[2] + w[0] * w[2], abs=1e-12 * scale)
    assert I3 == pytest.approx(np.prod(w), abs=1e-12 * scale)
    Dd = S - np.trace(S) / 3 * np.eye(3)  # I2(D) = -||D||^2 for a traceless tensor (I.9)
    assert float(inv_j(Dd)[1]) == pytest.approx(-float(norm_j(Dd)) ** 2, abs=1e-12 * scale)


@pytest.mark.parametrize("d, theta", [((-2, 1, 1), -30), ((-1, 0, 1), 0), ((2, -1, -1), 30),
                                      ((-1.155, 0.577, 0.577), -30)])
def test_lode_angle_of_table_I1_strains(d, theta):
    assert float(lode_j(jnp.diag(jnp.array(d, float)))) / DEG == pytest.approx(theta, abs=0.02)


def test_lode_angle_exactly_30_deg_and_gradients_finite():
    for sign in (1.0, -1.0):
        for scale in (1.0, 1 + 1e-16, 3.7, 1e-9):
            D = sign * scale * jnp.diag(jnp.array([2.0, -1.0, -1.0])) / math.sqrt(3)
            assert float(lode_j(D)) == pytest.approx(sign * math.pi / 6, abs=1e-7)
            assert bool(jnp.all(jnp.isfinite(grad_lode(D))))
    zero = jnp.zeros((3, 3))
    assert float(lode_j(zero)) == 0.0 and float(norm_j(zero)) == 0.0
    for g in (grad_lode, grad_norm, grad_sin3):
        assert bool(jnp.all(jnp.isfinite(g(zero))))


@settings(max_examples=40, deadline=None)
@given(st.floats(-30, 30), st.floats(-3, 3), st.floats(0, 6.3), st.floats(0, 6.3),
       st.floats(0, 6.3))
def test_lode_angle_and_norm_rotation_invariant(theta, log_scale, a, b, c):
    s = 10.0 ** log_scale
    d = -(2 / math.sqrt(3)) * s * np.sin(theta * DEG + np.array([2, 0, -2]) * math.pi / 3)
    R = rotation(a, b, c)
    D = jnp.asarray(R @ np.diag(d) @ R.T)
    assert float(norm_j(D)) == pytest.approx(s, rel=1e-12)
    assert float(lode_j(D)) / DEG == pytest.approx(theta, abs=1e-5)


@settings(max_examples=30, deadline=None)
@given(hnp.arrays(np.float64, (3,), elements=st.floats(-5, 5)))
def test_planar_incompressible_fields_are_isochoric_shear(g):
    L = np.array([[g[0], g[1], 0], [g[2], -g[0], 0], [0, 0, 0]])  # planar, div u = 0
    D = 0.5 * (L + L.T)
    assert float(lode_j(D)) == pytest.approx(0.0, abs=1e-12)


def test_axisymmetric_hoop_component():
    # radial spreading u_r = r, vertical compression u_z = -2 z: D = diag(1, -2, 1) with the
    # hoop rate u_r / r = 1: one negative, two positive principal rates -> -30 deg (TXC).
    L = velocity_gradient_axisymmetric(1.0, 0.0, 0.0, -2.0, 1.0)
    D = strain_rate(L)
    np.testing.assert_allclose(np.diag(D), [1.0, -2.0, 1.0])
    assert float(lode_angle(D)) / DEG == pytest.approx(-30.0, abs=1e-6)
    # converging flow u_r = -r/2 (hoop -1/2), vertical stretching: +30 deg (TXE)
    L = velocity_gradient_axisymmetric(-0.5, 0.0, 0.0, 1.0, -0.5)
    assert float(lode_angle(strain_rate(L))) / DEG == pytest.approx(30.0, abs=1e-6)


def test_fields_are_vectorised():
    @jax.jit
    def fields(a):
        L = velocity_gradient_axisymmetric(a, 0.0, 0.0, -2 * a, a)
        D = strain_rate(L)
        return L, lode_angle(D), norm(D)

    L, th, n = fields(jnp.linspace(0.5, 1.0, 20).reshape(4, 5))
    assert L.shape == (4, 5, 3, 3) and th.shape == (4, 5) and n.shape == (4, 5)
    np.testing.assert_allclose(th, -math.pi / 6, atol=1e-14)


def test_principal_strain_rates_helper():
    d = np.asarray(principal_strain_rates(np.radians([-30.0, 0.0, 17.0]), 2.0))
    np.testing.assert_allclose(d[0], 2 * np.array([-2, 1, 1]) / math.sqrt(3), atol=1e-15)
    np.testing.assert_allclose(d[1], 2 * np.array([-1, 0, 1]), atol=1e-15)
    assert float(lode_j(jnp.diag(d[2]))) / DEG == pytest.approx(17.0, abs=1e-9)
    assert float(norm_j(jnp.diag(d[2]))) == pytest.approx(2.0, rel=1e-14)
