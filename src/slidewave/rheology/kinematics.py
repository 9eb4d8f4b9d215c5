"""Strain-rate kinematics: strain rate, deviator, invariants, norm and Lode angle (I.4–I.12).

Convention (the whole code base relies on it): a field of velocity gradients ``L`` has shape
(..., 3, 3) with ``L[..., i, j] = du_i / dx_j``. Planar 2D fields have a zero third row and
column; axisymmetric (r, z) fields put the hoop strain rate u_r / r at ``L[..., 2, 2]``.

All functions are pure JAX, vectorised over the leading axes, and safe at D = 0 and at
exactly +-30 deg: values and gradients stay finite there (the "double where" trick keeps NaNs
out of reverse-mode AD).
"""
from __future__ import annotations

import jax.numpy as jnp

__all__ = [
    "strain_rate", "deviator", "invariant_I1", "invariant_I2", "invariant_I3", "invariants",
    "norm", "norm_squared", "regularised_norm", "lode_sin3", "lode_cos3", "lode_angle",
    "velocity_gradient_planar", "velocity_gradient_axisymmetric", "principal_strain_rates",
    "TINY",
]

# Squared norms below this are treated as exactly zero (1/s^2). Far below any physical strain
# rate, far above the float64 underflow limit, so D / ||D|| is accurate whenever it is used.
TINY = 1e-200

_SQRT3 = 3.0 ** 0.5


def strain_rate(L):
    """Strain-rate (stretching) tensor D = sym(L) = (L + L^T) / 2 (I.4), shape (..., 3, 3), 1/s."""
    L = jnp.asarray(L)
    return 0.5 * (L + jnp.swapaxes(L, -1, -2))


def _trace(A):
    return A[..., 0, 0] + A[..., 1, 1] + A[..., 2, 2]


def deviator(A):
    """Deviatoric part A - tr(A)/3 I (same units as A)."""
    A = jnp.asarray(A)
    return A - (_trace(A) / 3.0)[..., None, None] * jnp.eye(3, dtype=A.dtype)


def invariant_I1(A):
    """First invariant I1 = tr(A) (I.5)."""
    return _trace(jnp.asarray(A))


def invariant_I2(A):
    """Second invariant I2 = (tr(A)^2 - tr(A^2)) / 2 (I.7); I2(D) = -||D||^2 if tr D = 0 (I.9)."""
    A = jnp.asarray(A)
    tr = _trace(A)
    return 0.5 * (tr * tr - jnp.sum(A * jnp.swapaxes(A, -1, -2), axis=(-2, -1)))


def invariant_I3(A):
    """Third invariant I3 = det(A) (I.11), written out (cheaper and smoother than an LU)."""
    A = jnp.asarray(A)
    a = lambda i, j: A[..., i, j]  # noqa: E731
    return (a(0, 0) * (a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1))
            - a(0, 1) * (a(1, 0) * a(2, 2) - a(1, 2) * a(2, 0))
            + a(0, 2) * (a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0)))


def invariants(A):
    """(I1, I2, I3) of A (I.5, I.7, I.11)."""
    return invariant_I1(A), invariant_I2(A), invariant_I3(A)


def norm_squared(A):
    """||A||^2 = tr(A A^T) / 2; for symmetric A this is tr(A^2)/2 of (I.8)."""
    A = jnp.asarray(A)
    return 0.5 * jnp.sum(A * A, axis=(-2, -1))


def norm(A):
    """Tensor norm ||A|| = sqrt(tr(A^2) / 2) (I.8, II.25); note: not the Frobenius norm.

    Simple shear with rate gamma_dot has ||D|| = gamma_dot / 2. The gradient at A = 0 is 0
    (finite), not NaN.
    """
    n2 = norm_squared(A)
    pos = n2 > TINY
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, n2, 1.0)), 0.0)


def regularised_norm(A, eps):
    """sqrt(||A||^2 + eps^2): equal to ||A|| for ||A|| >> eps, never zero, smooth everywhere.

    Used as the denominator of the granular viscosities so they never divide by zero.
    """
    return jnp.sqrt(norm_squared(A) + eps * eps)


def _unit_deviator(D):
    """dev(D) / ||dev(D)|| and the mask ||dev(D)|| > 0 (zero tensor where the mask is False)."""
    Dd = deviator(D)
    n2 = norm_squared(Dd)
    pos = n2 > TINY
    inv_n = jnp.where(pos, 1.0 / jnp.sqrt(jnp.where(pos, n2, 1.0)), 0.0)
    return Dd * inv_n[..., None, None], pos


_S2 = 2.0 ** 0.5
# the 15 index pairs i < j of the 6 independent components of a symmetric tensor
_PAIRS = tuple((i, j) for i in range(6) for j in range(i + 1, 6))


def _lode_sin_cos3(D):
    """(sin 3 theta, cos 3 theta, mask ||D'|| > 0) of D' = dev(D), D symmetric.

    sin 3 theta = (3 sqrt 3 / 2) I3(D^) with D^ = D'/||D'||, and I3 = tr(D^3)/3 for a traceless
    tensor (Cayley-Hamilton). cos^2 3 theta = 1 - sin^2 3 theta = Delta / 4 with Delta =
    prod (d_i - d_j)^2 the discriminant, i.e. the Gram determinant of I, D^, D^2. With
    W = D^2 - tr(D^2)/3 I (D^ and W orthogonal to I in the tr(AB) product) it is
    3 |D^ ^ W|^2, a sum of squared 2x2 minors: accurate to rounding where sin 3 theta -> +-1,
    where sqrt(1 - sin^2) would lose half the digits. The minors are taken of the 6 independent
    components (off-diagonals times sqrt 2, an isometry of tr(AB)), 15 of them, written out
    elementwise: the same value as the 81 minors of the flattened 3x3 tensors to rounding
    (measured: theta within 6e-16 rad) at a tenth of the cost on the CPU.
    """
    Dh, pos = _unit_deviator(D)
    a00, a11, a22 = Dh[..., 0, 0], Dh[..., 1, 1], Dh[..., 2, 2]
    a01, a02, a12 = Dh[..., 0, 1], Dh[..., 0, 2], Dh[..., 1, 2]
    # D^2 of the symmetric unit deviator, written out from its 6 components
    b00 = a00 * a00 + a01 * a01 + a02 * a02
    b11 = a01 * a01 + a11 * a11 + a12 * a12
    b22 = a02 * a02 + a12 * a12 + a22 * a22
    b01 = a00 * a01 + a01 * a11 + a02 * a12
    b02 = a00 * a02 + a01 * a12 + a02 * a22
    b12 = a01 * a02 + a11 * a12 + a12 * a22
    tr3 = (a00 * b00 + a11 * b11 + a22 * b22) + 2.0 * (a01 * b01 + a02 * b02 + a12 * b12)
    s3 = 0.5 * _SQRT3 * tr3  # (3 sqrt3 / 2) tr(D^3) / 3
    t = (b00 + b11 + b22) / 3.0
    v = (a00, a11, a22, _S2 * a01, _S2 * a02, _S2 * a12)
    w = (b00 - t, b11 - t, b22 - t, _S2 * b01, _S2 * b02, _S2 * b12)
    q = 0.75 * sum((v[i] * w[j] - v[j] * w[i]) ** 2 for i, j in _PAIRS)  # = Delta / 4 = cos^2(3 theta)
    nz = q > TINY
    c3 = jnp.where(nz, jnp.sqrt(jnp.where(nz, q, 1.0)), 0.0)
    s3 = jnp.where(pos, jnp.clip(s3, -1.0, 1.0), 0.0)
    c3 = jnp.where(pos, jnp.clip(c3, 0.0, 1.0), 1.0)
    return s3, c3, pos


def lode_sin3(D):
    """sin(3 theta) of the Lode angle, (3 sqrt(3) / 2) I3(D') / ||D'||^3 with D' = dev(D) (I.12).

    Using the deviator makes the definition independent of a small numerical divergence; for
    tr D = 0 it is exactly (I.12). Clipped to [-1, 1]; 0 at D' = 0 (no deformation type).
    Smooth in D away from D' = 0.
    """
    return _lode_sin_cos3(D)[0]


def lode_cos3(D):
    """cos(3 theta) >= 0, computed without cancellation near theta = +-30 deg; 1 at D' = 0."""
    return _lode_sin_cos3(D)[1]


def lode_angle(D):
    """Lode angle theta in radians, in [-pi/6, pi/6] (I.12): arcsin(sin 3 theta) / 3.

    theta < 0: true triaxial compression (one negative, two positive principal strain rates);
    theta = 0: isochoric shear (all planar incompressible flows); theta > 0: true triaxial
    extension. Evaluated as atan2(sin 3 theta, cos 3 theta) / 3 with the cancellation-free
    cos 3 theta of ``lode_cos3``: accurate to rounding also at exactly +-pi/6 (arcsin alone
    loses sqrt(eps) ~ 1e-8 there), 0 at D = 0, finite gradients everywhere.
    """
    s3, c3, _ = _lode_sin_cos3(D)
    return jnp.arctan2(s3, c3) / 3.0


def _assemble(rows):
    comps = [c for r in rows for c in r if c is not None]
    shape = jnp.broadcast_shapes(*(jnp.shape(c) for c in comps))
    dtype = jnp.result_type(float, *comps)
    full = lambda c: (jnp.zeros(shape, dtype) if c is None  # noqa: E731
                      else jnp.broadcast_to(jnp.asarray(c, dtype), shape))
    return jnp.stack([jnp.stack([full(c) for c in r], axis=-1) for r in rows], axis=-2)


def velocity_gradient_planar(dux_dx, dux_dy, duy_dx, duy_dy):
    """Assemble L (..., 3, 3) of a planar 2D field (zero third row and column), 1/s."""
    return _assemble([[dux_dx, dux_dy, None], [duy_dx, duy_dy, None], [None, None, None]])


def velocity_gradient_axisymmetric(dur_dr, dur_dz, duz_dr, duz_dz, ur_over_r):
    """Assemble L (..., 3, 3) of an axisymmetric (r, z) field, 1/s.

    Axes are (r, z, hoop); the hoop component L[..., 2, 2] = u_r / r makes the deformation
    three-dimensional (non-zero Lode angle) even though the field is 2D.
    """
    return _assemble([[dur_dr, dur_dz, None], [duz_dr, duz_dz, None],
                      [None, None, ur_over_r]])


def principal_strain_rates(theta, d_norm=1.0):
    """Principal values (..., 3) of a traceless D with Lode angle ``theta`` [rad] and norm d_norm.

    d_i = -(2 / sqrt(3)) ||D|| sin(theta + 2 pi / 3, theta, theta - 2 pi / 3); theta = -30 deg
    gives (-1.155, 0.577, 0.577) ||D||, theta = 0 gives (-1, 0, 1) ||D|| as in Table I.1.
    """
    theta = jnp.asarray(theta, dtype=float)
    shifts = jnp.array([2.0 * jnp.pi / 3.0, 0.0, -2.0 * jnp.pi / 3.0])
    return -(2.0 / _SQRT3) * jnp.asarray(d_norm)[..., None] * jnp.sin(theta[..., None] + shifts)
