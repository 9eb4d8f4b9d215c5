"""Drag between grains and pore fluid, and the equivalent permeability (II.2.6).

- Kozeny-Carman drag  k_gc = 150 phi_g^2 nu_c rho_c / (phi_c d^2), phi_c = 1 - phi_g  (II.45)
- hydraulic conductivity  K = rho_c |g| / k_gc                      [m/s]           (II.46)
- intrinsic permeability  kappa = nu_c rho_c / k_gc = phi_c d^2 / (150 phi_g^2) [m^2] (II.47)
- drag from a permeability  k_gc = rho_c nu_c / kappa               [kg/(m^3 s)]    (II.48)

k_gc multiplies the velocity difference in the momentum exchange term. Rondon et al. (2011)
grains (d = 0.225 mm, phi_g = 0.6) give kappa = 3.75e-10 m^2, the "kappa of about 1e-10 m^2"
of Paper II (II.4).
"""
from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp

__all__ = ["kozeny_carman_drag", "kozeny_carman_permeability", "hydraulic_conductivity",
           "intrinsic_permeability", "drag_from_permeability", "KozenyCarman",
           "ConstantPermeability", "DragModel", "G_STANDARD"]

G_STANDARD = 9.81  # m/s^2

# Fluid fraction floor: keeps k_gc finite (but huge) for phi_g -> 1.
_PHI_C_MIN = 1e-12


def kozeny_carman_drag(phi_g, d, nu_c, rho_c):
    """k_gc = 150 phi_g^2 nu_c rho_c / ((1 - phi_g) d^2) (II.45) [kg/(m^3 s)]."""
    phi_c = jnp.maximum(1.0 - phi_g, _PHI_C_MIN)
    return 150.0 * phi_g ** 2 * nu_c * rho_c / (phi_c * d * d)


def kozeny_carman_permeability(phi_g, d):
    """kappa = (1 - phi_g) d^2 / (150 phi_g^2) (II.47) [m^2]; +inf at phi_g = 0."""
    pos = phi_g > 0
    ph = jnp.where(pos, phi_g, 1.0)
    return jnp.where(pos, (1.0 - phi_g) * d * d / (150.0 * ph * ph), jnp.inf)


def hydraulic_conductivity(k_gc, rho_c, g=G_STANDARD):
    """K = rho_c |g| / k_gc (II.46) [m/s] (Darcy's law); +inf where k_gc = 0."""
    pos = k_gc > 0
    return jnp.where(pos, rho_c * g / jnp.where(pos, k_gc, 1.0), jnp.inf)


def intrinsic_permeability(k_gc, nu_c, rho_c):
    """kappa = nu_c rho_c / k_gc (II.47) [m^2]; +inf where k_gc = 0."""
    pos = k_gc > 0
    return jnp.where(pos, nu_c * rho_c / jnp.where(pos, k_gc, 1.0), jnp.inf)


def drag_from_permeability(kappa, nu_c, rho_c):
    """k_gc = rho_c nu_c / kappa (II.48) [kg/(m^3 s)]."""
    return rho_c * nu_c / kappa


@dataclass(frozen=True)
class KozenyCarman:
    """Kozeny-Carman drag (II.45): grain diameter d [m], pore fluid nu_c [m^2/s], rho_c [kg/m^3]."""
    d: float
    nu_c: float
    rho_c: float
    name: str = "kozeny_carman"

    def k_gc(self, phi_g):
        """Drag coefficient field [kg/(m^3 s)] at packing density phi_g."""
        return kozeny_carman_drag(jnp.asarray(phi_g, dtype=float), self.d, self.nu_c, self.rho_c)

    def permeability(self, phi_g):
        """Intrinsic permeability kappa [m^2] (II.47)."""
        return kozeny_carman_permeability(jnp.asarray(phi_g, dtype=float), self.d)

    def hydraulic_conductivity(self, phi_g, g=G_STANDARD):
        """Hydraulic conductivity K [m/s] (II.46)."""
        return hydraulic_conductivity(self.k_gc(phi_g), self.rho_c, g)


@dataclass(frozen=True)
class ConstantPermeability:
    """Drag from a given intrinsic permeability kappa [m^2] (II.48), independent of phi_g."""
    kappa: float
    nu_c: float
    rho_c: float
    name: str = "permeability"

    def k_gc(self, phi_g):
        return jnp.full(jnp.shape(phi_g), drag_from_permeability(self.kappa, self.nu_c,
                                                                 self.rho_c))

    def permeability(self, phi_g):
        return jnp.full(jnp.shape(phi_g), self.kappa)

    def hydraulic_conductivity(self, phi_g, g=G_STANDARD):
        return hydraulic_conductivity(self.k_gc(phi_g), self.rho_c, g)


DragModel = KozenyCarman | ConstantPermeability
