"""Particle (effective) pressure p_s of the two-phase model from the packing density (II.2.5).

- critical state line  p_s = a (phi_g - phi_rlp) / (phi_rcp - phi_g)                     (II.37)
- phi(I) superposed    p_s = (II.37) + rho_g (phi_g / phi_bar)
                              (2 ||S_g|| d dphi / (phi_rcp - phi_g))^2                    (II.40)
- phi(J) with creep    p_s = (II.37) + 2 nu_c rho_c ||S_g|| / (phi_hat_m / phi_g - 1)^2   (II.43)
                       phi_hat_m = phi_m + (phi_rcp - phi_m)(S0 - ||S||) for ||S|| < S0,
                                   phi_m otherwise                                        (II.44)

Units: phi dimensionless, ||S_g|| = sqrt(tr(S_g^2)/2) [1/s], p_s and a [Pa], d [m], rho [kg/m^3],
nu_c [m^2/s]. (II.44) is used exactly as printed: (S0 - ||S||) enters in 1/s, so with S0 = 5
1/s (Table II.2) phi_hat_m reaches phi_rcp at ||S|| = S0 - 1 1/s and exceeds it below.

Error state. Packing densities phi_g >= phi_rcp (and for phi(J) also phi_g >= phi_hat_m, which
covers the thesis' "||S|| >= S0 and phi_g >= phi_m") are invalid: the thesis says such runs
must be stopped. ``p_s`` returns +inf there (the asymptote), ``invalid`` gives the jittable
mask, and ``check`` (host-side) raises ``PackingDensityError`` naming the worst cell.
Below phi_rlp (II.37) is negative, as printed; only its gradient, which stays positive, drives
the grains, and the viscosities treat p_s <= 0 as nu_min.
"""
from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "critical_state_pressure", "phi_I_pressure", "phi_I_pressure_original", "phi_hat_m",
    "phi_J_pressure", "phi_J_pressure_original", "CriticalStateLine", "PhiIPressure",
    "PhiJPressure", "PackingDensityError", "ParticlePressureModel",
]


class PackingDensityError(RuntimeError):
    """A packing density reached the invalid range (phi_g >= phi_rcp, ...): stop the run."""


def _safe_gap(upper, phi):
    """(upper - phi), with 1 substituted where it is <= 0 (masked by the caller)."""
    gap = upper - phi
    return jnp.where(gap > 0, gap, 1.0), gap > 0


def critical_state_pressure(phi_g, a, phi_rlp, phi_rcp):
    """p_s = a (phi_g - phi_rlp) / (phi_rcp - phi_g) (II.37) [Pa]; +inf for phi_g >= phi_rcp."""
    gap, ok = _safe_gap(phi_rcp, phi_g)
    return jnp.where(ok, a * (phi_g - phi_rlp) / gap, jnp.inf)


def phi_I_pressure_original(phi_g, S_norm, rho_g, d, dphi, phi_max):
    """Forterre & Pouliquen phi(I) turned into a pressure (II.39), for comparison (Fig. II.4):
    p_s = rho_g (2 ||S|| d dphi / (phi_max - phi_g))^2; +inf for phi_g >= phi_max."""
    gap, ok = _safe_gap(phi_max, phi_g)
    return jnp.where(ok, rho_g * (2.0 * S_norm * d * dphi / gap) ** 2, jnp.inf)


def phi_I_pressure(phi_g, S_norm, a, phi_rlp, phi_rcp, rho_g, d, dphi, phi_bar):
    """Modified phi(I) pressure (II.40) [Pa]: (II.37) + rho_g phi_g/phi_bar (2||S|| d dphi /
    (phi_rcp - phi_g))^2. Equals (II.37) at ||S|| = 0, vanishes dynamically at phi_g = 0."""
    gap, ok = _safe_gap(phi_rcp, phi_g)
    dyn = rho_g * phi_g / phi_bar * (2.0 * S_norm * d * dphi / gap) ** 2
    return jnp.where(ok, a * (phi_g - phi_rlp) / gap + dyn, jnp.inf)


def phi_hat_m(S_norm, phi_m, phi_rcp, S0):
    """Creep-modified dynamic packing limit (II.44), continuous at ||S|| = S0."""
    return jnp.where(S_norm < S0, phi_m + (phi_rcp - phi_m) * (S0 - S_norm), phi_m)


def phi_J_pressure_original(phi_g, S_norm, nu_c, rho_c, phi_m):
    """Boyer et al. phi(J) turned into a pressure (II.42), for comparison (Fig. II.5):
    p_s = 2 nu_c rho_c ||S|| / (phi_m / phi_g - 1)^2; +inf for phi_g >= phi_m."""
    ok = (phi_g < phi_m) & (phi_g > 0)
    ratio = jnp.where(ok, phi_m / jnp.where(ok, phi_g, 1.0) - 1.0, 1.0)
    val = 2.0 * nu_c * rho_c * S_norm / ratio ** 2
    return jnp.where(ok, val, jnp.where(phi_g > 0, jnp.inf, 0.0))


def phi_J_pressure(phi_g, S_norm, a, phi_rlp, phi_rcp, nu_c, rho_c, phi_m, S0):
    """Modified phi(J) pressure with creep (II.43, II.44) [Pa]; equals (II.37) at ||S|| = 0.

    +inf where phi_g >= min(phi_rcp, phi_hat_m) (invalid, see module docstring).
    """
    ph = phi_hat_m(S_norm, phi_m, phi_rcp, S0)
    gap, ok_rcp = _safe_gap(phi_rcp, phi_g)
    ok = ok_rcp & (phi_g < ph)
    pos = phi_g > 0
    ratio = jnp.where(ok & pos, ph / jnp.where(pos, phi_g, 1.0) - 1.0, 1.0)
    dyn = jnp.where(pos, 2.0 * nu_c * rho_c * S_norm / ratio ** 2, 0.0)
    return jnp.where(ok, a * (phi_g - phi_rlp) / gap + dyn, jnp.inf)


class _PressureBase:
    """Shared methods: ``invalid`` mask, host-side ``check``, and ``critical_packing``."""

    def upper_limit(self, S_norm):
        """Packing density where p_s becomes singular (validity limit) at ||S||."""
        return jnp.full(jnp.shape(S_norm), self.phi_rcp, dtype=float)

    def invalid(self, phi_g, S_norm=0.0):
        """Boolean mask of invalid states (phi_g >= the singular limit); jittable."""
        return jnp.asarray(phi_g) >= self.upper_limit(jnp.asarray(S_norm, dtype=float))

    def check(self, phi_g, S_norm=0.0, where: str = "") -> None:
        """Raise PackingDensityError if any state is invalid (host-side, outside jit)."""
        bad = np.asarray(self.invalid(phi_g, S_norm))
        if bad.any():
            phi = np.broadcast_to(np.asarray(phi_g, dtype=float), bad.shape)
            idx = np.unravel_index(np.argmax(np.where(bad, phi, -np.inf)), bad.shape)
            loc = f" at {where}" if where else ""
            raise PackingDensityError(
                f"particle_pressure.{self.name}: packing density phi_g = {phi[idx]:.6g} at "
                f"index {tuple(int(i) for i in idx)}{loc} is at or above the limit "
                f"(phi_rcp = {self.phi_rcp}); {int(bad.sum())} invalid cell(s): stop the run "
                f"and refine the time step")

    def critical_packing(self, p_s, S_norm=0.0, iterations: int = 80):
        """Packing density phi_g whose pressure is p_s at ||S|| (inverse of p_s, by bisection
        on [0, upper limit), where p_s is increasing). Vectorised, jittable; used for
        Figs. II.4b / II.5b and to initialise phi_g from a pressure field."""
        p_s = jnp.asarray(p_s, dtype=float)
        S = jnp.broadcast_to(jnp.asarray(S_norm, dtype=float), jnp.broadcast_shapes(
            jnp.shape(p_s), jnp.shape(S_norm)))
        p_s = jnp.broadcast_to(p_s, S.shape)
        hi = self.upper_limit(S) * (1.0 - 1e-15)
        lo = jnp.zeros_like(hi)

        def body(_, bounds):
            lo, hi = bounds
            mid = 0.5 * (lo + hi)
            above = self.p_s(mid, S) > p_s
            return jnp.where(above, lo, mid), jnp.where(above, mid, hi)

        lo, hi = jax.lax.fori_loop(0, iterations, body, (lo, hi))
        return 0.5 * (lo + hi)


@dataclass(frozen=True)
class CriticalStateLine(_PressureBase):
    """(II.37): a [Pa], phi_rlp, phi_rcp. ``p_s(phi_g, S_norm)`` ignores S_norm."""
    a: float
    phi_rlp: float
    phi_rcp: float
    name: str = "critical_state"

    def p_s(self, phi_g, S_norm=0.0):
        """Particle pressure [Pa] (broadcast over phi_g and S_norm)."""
        out = critical_state_pressure(jnp.asarray(phi_g, dtype=float), self.a, self.phi_rlp,
                                      self.phi_rcp)
        return jnp.broadcast_to(out, jnp.broadcast_shapes(jnp.shape(out), jnp.shape(S_norm)))


@dataclass(frozen=True)
class PhiIPressure(_PressureBase):
    """(II.40): a [Pa], phi_rlp, phi_rcp, rho_g [kg/m^3], d [m], dphi, phi_bar."""
    a: float
    phi_rlp: float
    phi_rcp: float
    rho_g: float
    d: float
    dphi: float
    phi_bar: float
    name: str = "phi_I"

    def p_s(self, phi_g, S_norm):
        """Particle pressure [Pa] at packing phi_g and grain shear rate ||S_g|| [1/s]."""
        return phi_I_pressure(jnp.asarray(phi_g, dtype=float), S_norm, self.a, self.phi_rlp,
                              self.phi_rcp, self.rho_g, self.d, self.dphi, self.phi_bar)


@dataclass(frozen=True)
class PhiJPressure(_PressureBase):
    """(II.43-II.44): a [Pa], phi_rlp, phi_rcp, nu_c [m^2/s], rho_c [kg/m^3], phi_m, S0 [1/s]."""
    a: float
    phi_rlp: float
    phi_rcp: float
    nu_c: float
    rho_c: float
    phi_m: float
    S0: float
    name: str = "phi_J"

    def upper_limit(self, S_norm):
        return jnp.minimum(self.phi_rcp, phi_hat_m(S_norm, self.phi_m, self.phi_rcp, self.S0))

    def p_s(self, phi_g, S_norm):
        """Particle pressure [Pa] at packing phi_g and grain shear rate ||S_g|| [1/s]."""
        return phi_J_pressure(jnp.asarray(phi_g, dtype=float), S_norm, self.a, self.phi_rlp,
                              self.phi_rcp, self.nu_c, self.rho_c, self.phi_m, self.S0)


ParticlePressureModel = CriticalStateLine | PhiIPressure | PhiJPressure
