"""Reference stress models that judge the alignment assumption T_dev = 2 eta D (Fig. I.2).

Not solver options: Barodesy is intrinsically non-aligned and cannot be written as a scalar
viscosity. Three answers to "which strain rate belongs to this stress?":

- alignment / von Mises plastic potential (I.16, I.22): D parallel to T_dev;
- associated flow rule (I.20): D = lambda df/dT, normal to the yield surface (here
  Matsuoka-Nakai); it has a volumetric part (dilatancy), we compare deviatoric directions;
- Barodesy (I.17-I.19): the critical-state stress of a given D, inverted for D.

Sign conventions as in I.3: T compression negative, p = -tr(T)/3 > 0. (I.17) as printed,
T = 3 p R / tr(R) with R = -exp(...), has tr(T) = +3p; we use T = -3 p R / tr(R) so that p
keeps its meaning (the printed form is the compression-positive stress).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from .kinematics import deviator, norm
from .yield_surfaces import f_matsuoka_nakai

__all__ = ["barodesy_alpha", "barodesy_stress", "barodesy_strain_direction",
           "associated_flow_direction_mn", "alignment_direction", "sym_function"]


def sym_function(A, fn):
    """fn applied to a symmetric tensor field A (..., 3, 3) through its eigen-decomposition."""
    w, V = jnp.linalg.eigh(A)
    return jnp.einsum("...ij,...j,...kj->...ik", V, fn(w), V)


def barodesy_alpha(k):
    """Barodesy parameter alpha matched to Matsuoka-Nakai (I.19), k = k_MN; negative.

    alpha = sqrt(2/3) ln((k - 1 - sqrt((k-1)(k-9))) / (k - 1 + sqrt((k-1)(k-9)))); k = 12.285
    (phi = 36.5 deg) gives -0.986. With it Barodesy's critical stress lies on the MN surface
    in triaxial compression and extension.
    """
    r = jnp.sqrt((k - 1.0) * (k - 9.0))
    return jnp.sqrt(2.0 / 3.0) * jnp.log((k - 1.0 - r) / (k - 1.0 + r))


def barodesy_stress(D, p, alpha):
    """Barodesy critical-state stress T = -3 p R / tr(R), R = -exp(alpha D / (sqrt2 ||D||))
    (I.17, I.18; the sqrt 2 belongs to the norm I.8). D (..., 3, 3) [1/s], p [Pa] -> T [Pa]."""
    Dh = D / norm(D)[..., None, None]
    R = -sym_function(Dh, lambda w: jnp.exp(alpha * w / jnp.sqrt(2.0)))
    trR = jnp.trace(R, axis1=-2, axis2=-1)
    return -3.0 * jnp.asarray(p)[..., None, None] * R / trR[..., None, None]


def _unit(A):
    return A / norm(A)[..., None, None]


def barodesy_strain_direction(T):
    """Unit strain-rate direction (||D|| = 1) for which Barodesy gives a stress with the
    principal ratios of T (all principal stresses negative): from (I.17-I.18),
    ln(-T) = alpha D/(sqrt2 ||D||) + const I, so D/||D|| = -dev(ln(-T)) / ||dev(ln(-T))||
    (alpha < 0)."""
    L = sym_function(T, lambda w: jnp.log(-w))
    return -_unit(deviator(L))


def associated_flow_direction_mn(T, k):
    """Associated flow rule direction df/dT (I.20) of Matsuoka-Nakai (I.29) at T, deviatoric
    part, unit norm. The full gradient (with its volumetric part) is jax.grad of f."""
    grad = jnp.vectorize(jax.grad(lambda t: f_matsuoka_nakai(t, k)), signature="(3,3)->(3,3)")
    G = grad(T)
    G = 0.5 * (G + jnp.swapaxes(G, -1, -2))
    return _unit(deviator(G))


def alignment_direction(T):
    """Strain-rate direction under alignment (I.16) / von Mises potential (I.22):
    T_dev / ||T_dev||."""
    return _unit(deviator(T))
