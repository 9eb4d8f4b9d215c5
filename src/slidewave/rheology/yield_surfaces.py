"""Yield surfaces turned into scalar viscosities under alignment T_dev = 2 eta D (I.16).

Every surface gives eta = mu p / (2 ||D||) * g(theta, mu), with mu = sin(phi) (or mu(I),
mu(J): "sin(phi) = mu(I)", Paper I, sec. I.6) and a Lode-angle factor g:

- Drucker-Prager   g = 1                                               (I.23-I.25)
- Mohr-Coulomb     g = sqrt(3) / (sqrt(3) cos(theta) + sin(theta) mu)  (I.26-I.28)
- Matsuoka-Nakai   g = (sqrt(3)/2) / cos(arccos(kappa sin(3 theta)) / 3),
                   kappa = mu (3 - mu^2) / 2, with k_MN from (I.34)       (I.29-I.34)

All three agree at theta = 0 (isochoric shear, all planar flows).

Matsuoka-Nakai. With T = -p I + 2 eta D and x = eta ||D|| / p, (I.29) becomes the cubic
8 k J3 x^3 + 4 (k - 3) x^2 - (k - 9) = 0, J3 = I3(D)/||D||^3 = 2 sin(3 theta) / 3^(3/2).
The physical root is the smallest positive one (the convex branch of the surface nearest the
hydrostatic axis). In u = 1/x the cubic is depressed, e u^3 - 4 c u - 8 k J3 = 0 (c = k - 3,
e = k - 9), always has three real roots for |sin 3 theta| <= 1, and the wanted root is the
largest u, given branch-free by the trigonometric formula above. With (I.34), c = 6/(1-mu^2),
e = 6 mu^2/(1-mu^2), which gives the compact g. It is smooth in D (it depends on sin 3 theta,
a polynomial of D/||D||) and reduces to g = 1 at theta = 0.

The closed form (I.30-I.33) as printed in the thesis is kept as
``matsuoka_nakai_x_printed`` for reference only. Its arctan loses the quadrant (the
denominator -2 a^3 - 27 b changes sign near |theta| = 21.3 deg) and its case split by the
sign of theta then picks the wrong expression: for phi = 36.5 deg it is right only for
theta >~ 21.4 deg; for theta < -21.3 deg it is not a root of (I.29) at all (0.275 at -30 deg,
where the physical root is 0.380), for -21.3 < theta < 0 it is a negative root, and for
0 < theta < 21.4 deg again not a root.
``matsuoka_nakai_x_direct`` solves (I.29) with NumPy as the test reference.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .kinematics import deviator, invariants, lode_angle, lode_sin3, norm

__all__ = [
    "k_mn", "lode_factor", "lode_factor_dp", "lode_factor_mc", "lode_factor_mn",
    "matsuoka_nakai_x_direct", "matsuoka_nakai_x_printed",
    "f_drucker_prager", "f_mohr_coulomb", "f_mohr_coulomb_invariants", "f_matsuoka_nakai",
    "SURFACES",
]

SURFACES = ("DP", "MC", "MN")

_SQRT3 = 3.0 ** 0.5


def k_mn(mu):
    """k_MN = (9 - 3 sin^2 phi) / (1 - sin^2 phi) (I.34): Matsuoka-Nakai fitted to DP/MC at
    isochoric shear; mu = sin(phi) < 1. phi = 36.5 deg gives k_MN = 12.285."""
    m2 = mu * mu
    return (9.0 - 3.0 * m2) / (1.0 - m2)


def lode_factor_dp(D, mu):
    """Drucker-Prager Lode factor g = 1 (I.24)."""
    return jnp.ones(jnp.broadcast_shapes(jnp.shape(D)[:-2], jnp.shape(mu)))


def lode_factor_mc(D, mu):
    """Mohr-Coulomb factor g = sqrt(3) / (sqrt(3) cos(theta) + sin(theta) mu) (I.28).

    The surface has corners at theta = +-30 deg: the factor is continuous there but not
    differentiable in D; the gradient returned there is finite (a one-sided value). Requires
    mu < 3 (physically mu = sin(phi) < 1).
    """
    th = lode_angle(D)
    return _SQRT3 / (_SQRT3 * jnp.cos(th) + jnp.sin(th) * mu)


def lode_factor_mn(D, mu):
    """Matsuoka-Nakai factor g = (sqrt(3)/2) / cos(arccos(kappa sin 3 theta) / 3), kappa =
    mu (3 - mu^2) / 2 (closed form of I.29 with I.34; see the module docstring). mu < 1."""
    kappa = 0.5 * mu * (3.0 - mu * mu)
    arg = jnp.clip(kappa * lode_sin3(D), -1.0, 1.0)
    return (0.5 * _SQRT3) / jnp.cos(jnp.arccos(arg) / 3.0)


def lode_factor(surface: str, D, mu):
    """Lode factor g of surface "DP", "MC" or "MN" (Python-level choice, not traced)."""
    if surface == "DP":
        return lode_factor_dp(D, mu)
    if surface == "MC":
        return lode_factor_mc(D, mu)
    if surface == "MN":
        return lode_factor_mn(D, mu)
    raise ValueError(f"unknown yield surface {surface!r}; known: {', '.join(SURFACES)}")


# --- Matsuoka-Nakai references (NumPy, host-side, for tests and reports) -----------------

def _unit_invariants(D):
    D = np.asarray(D, dtype=float)
    Dd = D - np.trace(D) / 3.0 * np.eye(3)
    n = np.sqrt(0.5 * np.sum(Dd * Dd))
    return Dd / n, n


def matsuoka_nakai_x_direct(D, k):
    """x = eta ||D|| / p solving (I.29) directly for one tensor D (3, 3) with T = -p I + 2 eta D.

    Roots of 8 k J3 x^3 + 4 (k - 3) x^2 - (k - 9) = 0 (J3 = I3(D)/||D||^3); returns the
    smallest positive real root (the physical one). NumPy.
    """
    Dh, _ = _unit_invariants(D)
    J3 = np.linalg.det(Dh)
    coeffs = [8.0 * k * J3, 4.0 * (k - 3.0), 0.0, -(k - 9.0)]
    if abs(coeffs[0]) < 1e-14:  # isochoric shear: the cubic degenerates to a quadratic
        return float(np.sqrt((k - 9.0) / (4.0 * (k - 3.0))))
    roots = np.roots(coeffs)
    real = roots[np.abs(roots.imag) < 1e-9 * np.max(np.abs(roots))].real
    return float(np.min(real[real > 0]))


def matsuoka_nakai_x_printed(D, k):
    """x = eta ||D|| / p from the closed form (I.30-I.33) exactly as printed (reference only).

    a = I2 (3 - k) / (I3 k), b = (9 - k) / (I3 k), gamma = arctan(-3 sqrt(-3 (4 a^3 b + 27 b^2))
    / (-2 a^3 - 27 b)) / 3; x = a (cos g - sqrt 3 sin g - 1) ||D|| / 6 for theta < 0,
    a (2 cos g - 1) ||D|| / 6 for theta > 0, sqrt((9-k)/(3-k)) / 2 at theta = 0. Not physical
    for theta <~ 21 deg; see the module docstring.
    """
    D = np.asarray(D, dtype=float)
    Dd = D - np.trace(D) / 3.0 * np.eye(3)
    n = np.sqrt(0.5 * np.sum(Dd * Dd))
    I2 = 0.5 * (np.trace(Dd) ** 2 - np.trace(Dd @ Dd))
    I3 = np.linalg.det(Dd)
    if abs(I3) < 1e-14 * n ** 3:
        return float(0.5 * np.sqrt((9.0 - k) / (3.0 - k)))
    a = I2 * (3.0 - k) / (I3 * k)
    b = (9.0 - k) / (I3 * k)
    g = np.arctan(-3.0 * np.sqrt(-3.0 * (4.0 * a ** 3 * b + 27.0 * b * b))
                  / (-2.0 * a ** 3 - 27.0 * b)) / 3.0
    if I3 < 0:  # theta < 0
        return float(a * (np.cos(g) - np.sqrt(3.0) * np.sin(g) - 1.0) / 6.0 * n)
    return float(a * (2.0 * np.cos(g) - 1.0) / 6.0 * n)


# --- yield functions f(T) (f = 0 on the surface), pure JAX ---------------------------------

def _pressure(T):
    return -(T[..., 0, 0] + T[..., 1, 1] + T[..., 2, 2]) / 3.0


def f_drucker_prager(T, mu):
    """f = sin(phi) p - ||T_dev|| (I.23), p = -tr(T)/3 [Pa]."""
    return mu * _pressure(T) - norm(deviator(T))


def f_mohr_coulomb(T, mu):
    """f = (T_1 - T_3) / (T_1 + T_3) - sin(phi) (I.26) with compression negative: T_1, T_3 the
    smallest and largest principal stress, written as (t_max - t_min) / -(t_max + t_min) - mu."""
    t = jnp.linalg.eigvalsh(T)
    return (t[..., -1] - t[..., 0]) / (-(t[..., -1] + t[..., 0])) - mu


def f_mohr_coulomb_invariants(T, mu):
    """Mohr-Coulomb through invariants (I.27), divided by p (dimensionless).

    (I.27) is written for the soil-mechanics stress sigma = -T (compression positive): with
    theta the Lode angle of sigma_dev, f = (sin(theta)/sqrt3 - cos(theta)/mu) sqrt(-I2(sigma_dev))
    + I1(sigma)/3. Applied to T itself (compression negative, as in I.3) it could never vanish;
    applied to -T it is equivalent to (I.26) and to the viscosity (I.28).
    """
    sig = -T
    Sd = deviator(sig)
    th = lode_angle(Sd)
    p = _pressure(T)
    return ((jnp.sin(th) / _SQRT3 - jnp.cos(th) / mu) * jnp.sqrt(-invariants(Sd)[1])
            + invariants(sig)[0] / 3.0) / p


def f_matsuoka_nakai(T, k):
    """f = I1(T) I2(T) / I3(T) - k_MN (I.29); 9 - k on the hydrostatic axis, 0 on the surface."""
    I1, I2, I3 = invariants(T)
    return I1 * I2 / I3 - k
