"""Viscosity models: Newtonian and the granular (frictional) viscosities.

A frictional viscosity is a yield surface ("DP", "MC", "MN", see ``yield_surfaces``) times a
friction law (constant sin(phi), mu(I), mu(J), regularised mu(I), see ``friction``):

    eta = mu(||D'||, p) p / (2 ||D'||_reg) * g(theta, mu)      (I.24, I.25, I.28, I.30, II.26)
    nu  = clip(eta / rho, nu_min, nu_max)                      (I.2.4, II.27)

D' = dev(D) (equal to D for incompressible flow, S_g of Paper II for the grain phase),
||D'||_reg = sqrt(||D'||^2 + D_reg^2) never vanishes, and p <= 0 gives eta = 0, i.e.
nu = nu_min. Models are frozen dataclasses (hashable: usable as static jit arguments); their
methods are pure JAX, vectorised over fields, without Python branching on array values, and
have finite values and gradients everywhere, D = 0 and p <= 0 included.

Construct them from a case-file table with ``registry.make_viscosity``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import jax.numpy as jnp

from .friction import ConstantFriction, MuIFriction, MuJFriction, RegularisedMuIFriction
from .kinematics import deviator, regularised_norm
from .yield_surfaces import lode_factor

__all__ = ["NewtonianViscosity", "FrictionalViscosity", "ViscosityModel", "nu_max_estimate",
           "D_REG_DEFAULT"]

# Regularisation of ||D|| in 1/s: far below any resolved strain rate (where ||D|| is this
# small, nu is truncated at nu_max anyway), large enough to keep p / ||D|| finite.
D_REG_DEFAULT = 1e-12

# Pressures below this [Pa] enter the friction law (I, J) as this value: 1/p^2 stays finite.
P_FLOOR = 1e-100

FrictionLaw = Union[ConstantFriction, MuIFriction, MuJFriction, RegularisedMuIFriction]


def nu_max_estimate(H, g=9.81, eps=0.1):
    """Upper viscosity threshold nu_max = sqrt(|g| H^3) / eps [m^2/s] (II.28, II.69).

    H [m] is the characteristic height of the case, eps the ratio of the other terms of the
    momentum equation to the viscous one in static zones. Note: (II.28) is printed as
    (1/10) sqrt(|g| H^3), but its derivation (II.69, nu_max > sqrt(|g| H^3) / eps with
    eps = 1/10) and the thesis' own numbers (H = 0.1 m gives "of order 1 m^2/s") need the
    factor 10, not 1/10; this helper follows (II.69): H = 0.1 m -> 0.99 m^2/s.
    """
    return (g * H ** 3) ** 0.5 / eps


@dataclass(frozen=True)
class NewtonianViscosity:
    """Constant viscosity: kinematic ``nu`` [m^2/s] or dynamic ``mu`` [Pa s] (exactly one).

    With ``mu`` the kinematic viscosity is mu / rho of the material density passed to ``nu``;
    ``nu_const`` is then mu / rho_ref if a reference density was given, else None.
    """
    nu_value: float | None = None
    mu_value: float | None = None
    rho_ref: float | None = None
    name: str = "newtonian"

    is_newtonian = True

    @property
    def nu_const(self) -> float | None:
        if self.nu_value is not None:
            return self.nu_value
        if self.rho_ref is not None:
            return self.mu_value / self.rho_ref
        return None

    def nu(self, D, p, rho):
        """Kinematic viscosity field (...) [m^2/s]; D (..., 3, 3), p (...) and rho broadcast."""
        shape = jnp.broadcast_shapes(jnp.shape(D)[:-2], jnp.shape(p), jnp.shape(rho))
        if self.nu_value is not None:
            return jnp.full(shape, self.nu_value)
        return jnp.broadcast_to(self.mu_value / jnp.asarray(rho, dtype=float), shape)

    def eta(self, D, p, rho):
        """Dynamic viscosity rho * nu [Pa s]."""
        return jnp.asarray(rho) * self.nu(D, p, rho)


@dataclass(frozen=True)
class FrictionalViscosity:
    """Granular viscosity: yield ``surface`` ("DP", "MC", "MN") with a ``friction`` law,
    truncated to [nu_min, nu_max] [m^2/s]; ``D_reg`` [1/s] regularises ||D|| (see module)."""
    surface: str
    friction: FrictionLaw
    nu_min: float
    nu_max: float
    D_reg: float = D_REG_DEFAULT
    name: str = ""

    is_newtonian = False
    nu_const = None

    def mu(self, D, p):
        """Friction coefficient field mu (...) (sin(phi), mu(I), mu(J), ...)."""
        return self.friction(regularised_norm(deviator(D), self.D_reg), p)

    def eta_raw(self, D, p, D_lode=None):
        """Dynamic viscosity before truncation [Pa s]: mu p g(theta) / (2 ||D'||_reg).

        On the yield surface: T = -p I + 2 eta_raw D' satisfies f(T) = 0 (for ||D'|| >> D_reg).
        0 where p <= 0. ``D_lode``: the strain rate whose Lode angle theta sets g (default D).
        """
        Dd = deviator(D)
        p = jnp.asarray(p, dtype=float)
        pos = p > 0
        # safe value, masked below; the floor keeps d(1/p)/dp finite as p -> 0+ (p = 1e-300)
        p_pos = jnp.maximum(jnp.where(pos, p, 1.0), P_FLOOR)
        n_reg = regularised_norm(Dd, self.D_reg)
        # The same regularised norm enters I or J: at D = 0 a friction law with mu(0) = 0
        # (Barker & Gray) still gives eta -> nu_max instead of 0 / 0.
        mu = self.friction(n_reg, p_pos)
        g = lode_factor(self.surface, Dd if D_lode is None else deviator(D_lode), mu)
        eta = mu * p_pos * g / (2.0 * n_reg)
        return jnp.where(pos, eta, 0.0)

    def nu(self, D, p, rho, D_lode=None):
        """Kinematic viscosity clip(eta_raw / rho, nu_min, nu_max) (...) [m^2/s].

        D (..., 3, 3) [1/s], effective (particle) pressure p (...) [Pa], material density rho
        [kg/m^3] (two-phase grains: rho_g * phi_bar, II.27); D_lode: see ``eta_raw``.
        """
        return jnp.clip(self.eta_raw(D, p, D_lode) / rho, self.nu_min, self.nu_max)

    def eta(self, D, p, rho, D_lode=None):
        """Truncated dynamic viscosity rho * nu [Pa s]."""
        return jnp.asarray(rho) * self.nu(D, p, rho, D_lode)


ViscosityModel = Union[NewtonianViscosity, FrictionalViscosity]
