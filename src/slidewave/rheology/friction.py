"""Friction coefficients of dense granular flow: mu(I), mu(J) and the regularised mu(I).

Dimensionless numbers (Paper II) use the norm ||S|| = sqrt(tr(S^2)/2) (II.25), so that
2 ||S|| is the shear rate of simple shear:

- inertial number I = 2 d ||S|| sqrt(rho_g / p_s)         (II.29)
- Stokes number  St = 2 d^2 ||S|| rho_g / (nu_c rho_c)    (II.31)
- viscous number J  = 2 ||S|| nu_c rho_c / p_s            (II.32)

All functions are pure JAX and broadcast over fields. Where p_s <= 0 the numbers are +inf
(no confining pressure means infinitely fast compared with the micro time scale); the
viscosity models mask those points anyway (nu -> nu_min).
"""
from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

__all__ = [
    "inertial_number", "viscous_number", "stokes_number", "mu_I", "mu_J",
    "mu_I_extended", "barker_gray_C", "barker_gray_I1N", "barker_gray_min_mu_inf", "mu_I_regularised",
    "ConstantFriction", "MuIFriction", "MuJFriction", "RegularisedMuIFriction",
]


def _safe_ratio_over_p(num, p):
    """num / p for p > 0, +inf where p <= 0, with finite gradients everywhere."""
    pos = p > 0
    return jnp.where(pos, num / jnp.where(pos, p, 1.0), jnp.inf)


def inertial_number(S_norm, p, d, rho_g):
    """I = 2 d ||S|| sqrt(rho_g / p_s) (II.29); S_norm [1/s], p [Pa], d [m], rho_g [kg/m^3]."""
    pos = p > 0
    root = jnp.sqrt(rho_g / jnp.where(pos, p, 1.0))
    return jnp.where(pos, 2.0 * d * S_norm * root, jnp.inf)


def viscous_number(S_norm, p, nu_c, rho_c):
    """J = 2 ||S|| nu_c rho_c / p_s (II.32); nu_c [m^2/s], rho_c [kg/m^3] of the pore fluid."""
    return _safe_ratio_over_p(2.0 * S_norm * nu_c * rho_c, p)


def stokes_number(S_norm, d, rho_g, nu_c, rho_c):
    """St = 2 d^2 ||S|| rho_g / (nu_c rho_c) (II.31): St << 1 means the pore fluid controls."""
    return 2.0 * d * d * S_norm * rho_g / (nu_c * rho_c)


def mu_I(I, mu1, mu2, I0):
    """mu(I) = mu1 + (mu2 - mu1) I / (I0 + I) (II.30), Jop et al. (2006).

    mu -> mu1 as I -> 0 and mu -> mu2 as I -> inf (also for I = +inf).
    """
    inf = jnp.isinf(I)
    Is = jnp.where(inf, 0.0, I)  # no inf inside the arithmetic: keeps gradients NaN-free
    frac = jnp.where(inf, 1.0, Is / (I0 + Is))
    return mu1 + (mu2 - mu1) * frac


def mu_J(J, mu1, mu2, J0, phi_m):
    """mu(J) = mu1 + (mu2 - mu1) J / (J0 + J) + J + (5/2) phi_m sqrt(J) (II.33), Boyer et al.

    The last two terms are the viscous (Einstein-like) contributions of the pore fluid; mu -> mu1
    as J -> 0. J may be +inf (p_s <= 0): the result is +inf and is masked by the caller.
    """
    Jf = jnp.where(jnp.isinf(J), 0.0, J)
    mu = mu1 + (mu2 - mu1) * Jf / (J0 + Jf) + Jf + 2.5 * phi_m * jnp.sqrt(jnp.maximum(Jf, 1e-300))
    return jnp.where(jnp.isinf(J), jnp.inf, mu)


def mu_I_extended(I, mu1, mu2, I0, mu_inf=0.0):
    """(mu1 I0 + mu2 I + mu_inf I^2) / (I0 + I): mu(I) of (II.30) plus a term mu_inf I^2/(I0+I)
    that grows at large I (the optional high-I term of Barker & Gray 2017; mu_inf = 0 gives
    II.30)."""
    return mu_I(I, mu1, mu2, I0) + mu_inf * I * I / (I0 + I)


def barker_gray_C(I, mu1, mu2, I0, mu_inf=0.0):
    """Well-posedness indicator of Barker et al. (2015), as used by Barker & Gray (2017).

    C = 4 nu^2 - 4 nu + mu^2 (1 - nu / 2)^2 with nu = I mu'(I) / mu. The incompressible
    mu(I) rheology is linearly well-posed where C < 0 and ill-posed where C > 0 (constant
    friction, nu = 0, gives C = mu^2 > 0: Schaeffer's ill-posedness of Drucker-Prager).
    NumPy, host-side (used to set up the regularised model).
    """
    I = np.asarray(I, dtype=float)
    mu = mu1 + (mu2 - mu1) * I / (I0 + I) + mu_inf * I * I / (I0 + I)
    dmu = (mu2 - mu1) * I0 / (I0 + I) ** 2 + mu_inf * I * (I + 2.0 * I0) / (I0 + I) ** 2
    nu = I * dmu / mu
    return 4.0 * nu * nu - 4.0 * nu + mu * mu * (1.0 - 0.5 * nu) ** 2


def barker_gray_I1N(mu1, mu2, I0, mu_inf=0.0):
    """Lower end I_1^N of the well-posed range of mu(I) (C changes sign), by bisection.

    Returns None if the curve is nowhere well-posed (e.g. mu2 - mu1 too small). Host-side.
    """
    grid = np.logspace(-12, 3, 3001)
    C = barker_gray_C(grid, mu1, mu2, I0, mu_inf)
    idx = np.nonzero(C < 0.0)[0]
    if idx.size == 0 or idx[0] == 0:
        return None
    lo, hi = grid[idx[0] - 1], grid[idx[0]]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if barker_gray_C(mid, mu1, mu2, I0, mu_inf) < 0.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def barker_gray_min_mu_inf(mu1, mu2, I0, hi=10.0, tol=1e-6):
    """Smallest high-I coefficient mu_inf for which the extended mu(I) has a well-posed range
    (``barker_gray_I1N`` is not None), by bisection on [0, hi]; 0.0 if mu_inf = 0 already has
    one, None if even mu_inf = hi has none. Table II.1's mu(I) needs mu_inf >= 0.2175.
    Host-side."""
    if barker_gray_I1N(mu1, mu2, I0, 0.0) is not None:
        return 0.0
    if barker_gray_I1N(mu1, mu2, I0, hi) is None:
        return None
    lo = 0.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if barker_gray_I1N(mu1, mu2, I0, mid) is None:
            lo = mid
        else:
            hi = mid
    return hi


def mu_I_regularised(I, mu1, mu2, I0, alpha, I1N, A_minus, mu_inf=0.0):
    """Partially regularised mu(I) of Barker & Gray (2017, J. Fluid Mech. 828).

    For I >= I_1^N the (extended) mu(I) curve; for I < I_1^N the well-posed low-I branch
    mu = sqrt(alpha / ln(A_minus / I)) with A_minus = I_1^N exp(alpha / mu(I_1^N)^2), which is
    continuous at I_1^N and tends to 0 (slowly) as I -> 0. For it I mu'/mu = mu^2 / (2 alpha),
    so C < 0 holds there whenever alpha < 2 (alpha = 1.9 in Barker & Gray).
    """
    I_low = jnp.clip(I, 1e-300, I1N)  # keeps the log finite and away from the other branch
    low = jnp.sqrt(alpha / jnp.log(A_minus / I_low))
    low = jnp.where(I > 0, low, 0.0)
    I_high = jnp.where(jnp.isinf(I), 1.0, jnp.maximum(I, I1N))
    high = mu_I_extended(I_high, mu1, mu2, I0, mu_inf)
    high = jnp.where(jnp.isinf(I), jnp.where(mu_inf > 0, jnp.inf, mu2), high)
    return jnp.where(I < I1N, low, high)


# Friction laws as frozen (hashable) parameter objects; calling one with (S_norm, p) returns
# the friction coefficient field.

@dataclass(frozen=True)
class ConstantFriction:
    """Constant friction mu = sin(phi) (Drucker-Prager, Mohr-Coulomb, Matsuoka-Nakai)."""
    mu: float

    def __call__(self, S_norm, p):
        return jnp.full(jnp.broadcast_shapes(jnp.shape(S_norm), jnp.shape(p)), self.mu)


@dataclass(frozen=True)
class MuIFriction:
    """mu(I) (II.29-II.30): mu1, mu2, I0 [-], grain diameter d [m], grain density rho_s
    [kg/m^3] (the rho_g of I in II.29)."""
    mu1: float
    mu2: float
    I0: float
    d: float
    rho_s: float

    def __call__(self, S_norm, p):
        return mu_I(inertial_number(S_norm, p, self.d, self.rho_s), self.mu1, self.mu2, self.I0)


@dataclass(frozen=True)
class MuJFriction:
    """mu(J) (II.31-II.33): mu1, mu2, J0, phi_m [-]; pore fluid nu_c [m^2/s], rho_c [kg/m^3]."""
    mu1: float
    mu2: float
    J0: float
    phi_m: float
    nu_c: float
    rho_c: float

    def __call__(self, S_norm, p):
        J = viscous_number(S_norm, p, self.nu_c, self.rho_c)
        return mu_J(J, self.mu1, self.mu2, self.J0, self.phi_m)


@dataclass(frozen=True)
class RegularisedMuIFriction:
    """Barker & Gray (2017) partially regularised mu(I); I1N and A_minus derived at set-up."""
    mu1: float
    mu2: float
    I0: float
    d: float
    rho_s: float
    alpha: float
    mu_inf: float
    I1N: float
    A_minus: float

    def __call__(self, S_norm, p):
        I = inertial_number(S_norm, p, self.d, self.rho_s)
        return mu_I_regularised(I, self.mu1, self.mu2, self.I0, self.alpha, self.I1N,
                                self.A_minus, self.mu_inf)

