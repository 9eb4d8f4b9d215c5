"""Steady uniform granular flow down an incline: the Bagnold profile of any mu(I) law.

In a steady layer of depth h on a plane at angle theta, tau / p = tan(theta) at every depth,
so a friction law mu(I) fixes one inertial number I_theta (mu(I_theta) = tan(theta)) for the
whole layer; with p = rho g cos(theta) (h - z) and gamma_dot = I sqrt(p / rho_s) / d (II.29)
the shear rate integrates to the Bagnold profile (GDR MiDi 2004):

    u(z) = (2/3) (I_theta / d) sqrt(g cos(theta)) (h^1.5 - (h - z)^1.5)         [m/s]

(rho_s = rho, the grains' density, as in ``incline_bagnold.toml``). NumPy, host side.

Such layers are unstable to long surface waves (roll waves) above a threshold Froude number;
``whitham_froude`` and ``mode_amplitude`` are for measuring that (``validation/roll_waves.py``;
the Newtonian film's exact linear theory is ``analysis.film_stability``).
"""
from __future__ import annotations

import numpy as np

__all__ = ["steady_inertial_number", "bagnold_velocity", "bagnold_flux", "wall_distance", "oblique_layer",
           "whitham_froude", "mode_amplitude"]


def _mu_of_I(friction, I):
    """mu at inertial number I of a friction law called as friction(||S||, p) (II.29:
    I = 2 d ||S|| sqrt(rho_s / p)): evaluated at p = 1 Pa."""
    S = I / (2.0 * friction.d * np.sqrt(friction.rho_s))
    return float(friction(S, 1.0))


def steady_inertial_number(friction, tan_theta: float, lo: float = 1e-9, hi: float = 1e3) -> float:
    """I_theta with mu(I_theta) = tan(theta), by bisection in log I on [lo, hi].

    ``friction``: a mu(I)-type law with ``d`` and ``rho_s`` (``rheology.friction.MuIFriction``,
    ``RegularisedMuIFriction``; increasing in I). Raises ValueError if tan(theta) lies outside
    mu(lo) ... mu(hi): no steady layer (it stops, or accelerates without bound)."""
    f_lo, f_hi = _mu_of_I(friction, lo) - tan_theta, _mu_of_I(friction, hi) - tan_theta
    if f_lo > 0 or f_hi < 0:
        raise ValueError(f"tan(theta) = {tan_theta:g} is outside mu(I) = {f_lo + tan_theta:g} ... "
                         f"{f_hi + tan_theta:g} for I in [{lo:g}, {hi:g}]: no steady uniform layer")
    a, b = np.log(lo), np.log(hi)
    for _ in range(200):
        m = 0.5 * (a + b)
        if _mu_of_I(friction, np.exp(m)) < tan_theta:
            a = m
        else:
            b = m
        if b - a < 1e-15:
            break
    return float(np.exp(0.5 * (a + b)))


def bagnold_velocity(z, h: float, I: float, d: float, g_normal: float):
    """Velocity along the slope (m/s) at distance z (m) from the base of a layer h (m) deep,
    inertial number I, grain diameter d (m), g_normal = g cos(theta) (m/s^2); 0 below the base,
    the surface speed above the surface."""
    zc = np.clip(np.asarray(z, dtype=float), 0.0, h)
    return (2.0 / 3.0) * (I / d) * np.sqrt(g_normal) * (h ** 1.5 - (h - zc) ** 1.5)


def bagnold_flux(h: float, I: float, d: float, g_normal: float) -> float:
    """Volume flux per unit width (m^2/s) of the Bagnold layer: the integral of u over 0 ... h,
    (2/3) (I / d) sqrt(g cos(theta)) (3/5) h^2.5."""
    return (2.0 / 3.0) * (I / d) * np.sqrt(g_normal) * 0.6 * h ** 2.5


def whitham_froude(exponent: float, shape_factor: float = 1.0) -> float:
    """Threshold Froude number u_mean / sqrt(g cos(theta) h) of long surface waves on a layer
    whose uniform flow has u_mean ~ h^exponent at a fixed slope, in the depth-averaged
    (Saint-Venant) equations with momentum flux shape_factor h u_mean^2: unstable where the
    kinematic wave speed (1 + exponent) u_mean outruns the faster dynamic one,
    shape_factor u_mean + sqrt(g cos(theta) h + shape_factor (shape_factor - 1) u_mean^2) (Whitham 1974).
    Bagnold layers (exponent 3/2): 2/3 with a plug profile (shape factor 1; Forterre & Pouliquen
    2003), sqrt(4/5) = 0.894 with the Bagnold profile's 5/4. A Newtonian film (exponent 2) with a
    plug profile: 1/2."""
    a = 1.0 + exponent - shape_factor
    b = shape_factor * (shape_factor - 1.0)
    if a * a <= b:
        return float("inf")  # the kinematic wave never outruns the dynamic one
    return float(1.0 / np.sqrt(a * a - b))


def mode_amplitude(depth, length: float, mode: int = 1):
    """Complex amplitude of Fourier mode ``mode`` of a periodic depth profile: depth(x) ~
    mean + Re(A exp(2 pi i mode x / length)), from the depths (m) of N equal columns at
    x_j = (j + 1/2) length / N (the last axis). |A| in m, arg A in rad."""
    depth = np.asarray(depth, dtype=float)
    n = depth.shape[-1]
    x = (np.arange(n) + 0.5) * length / n
    return 2.0 / n * np.sum(depth * np.exp(-2j * np.pi * mode * x / length), axis=-1)


def wall_distance(x, y, slope: float, b: float, period: float):
    """Distance (m) from the wall y = slope x + b along its normal, for a wall repeated every
    ``period`` (m) in y (a doubly periodic domain); x, y in m."""
    return ((np.asarray(y) - slope * np.asarray(x) - b) % period) / np.sqrt(1.0 + slope * slope)


def oblique_layer(grid, geom, state, slope: float, b: float, period: float, u_exact, p_exact,
                  component: int = 0) -> dict:
    """A layer flowing down the planar wall y = slope x + b (repeated every ``period`` in y) in a
    2D run, measured against its analytic speed along the slope ``u_exact(z)`` (m/s) and pressure
    ``p_exact(z)`` (Pa) at wall distance z (m).

    Returns ``flux`` (m^2/s): the mean over the columns of the flow rate of ``component``
    (``state.alpha`` index) through the vertical sections (x faces), down the slope positive;
    ``u_error``: u - u_exact (m/s) at the centres of full cells (the component's fraction > 0.999,
    no solid), with ``z`` their distances; ``p_error``: p / p_exact - 1 in those cells with
    p_exact > 0 (NaN elsewhere); ``x``: the cell centres' x."""
    from ..numerics.kinematics import cell_velocity

    a = np.asarray(state.alpha[component])
    ff = np.asarray(geom.face_frac[0])
    ux = np.asarray(state.u[0])
    ap = np.concatenate([a[-1:], a, a[:1]], axis=0)
    af = 0.5 * (ap[:-1] + ap[1:])  # the component on the x faces (periodic along x)
    down = -1.0 if slope > 0 else 1.0  # a wall rising with x: down the slope is -x
    q = down * (ux * ff * af).sum(axis=1)[:-1] * grid.dx[1]  # the periodic copy dropped
    th = np.arctan(slope)
    uc = np.asarray(cell_velocity(grid, state.u))
    ut = down * (uc[0] * np.cos(th) + uc[1] * np.sin(th))
    X, Y = np.meshgrid(grid.centers(0), grid.centers(1), indexing="ij")
    z = wall_distance(X, Y, slope, b, period)
    full = (a > 0.999) & (np.asarray(geom.open_frac) == 1.0)
    ue = np.asarray(u_exact(z))
    pe = np.asarray(p_exact(z))
    u_err = np.where(full, ut - ue, np.nan)
    p_err = np.where(full & (pe > 0), np.asarray(state.p) / np.where(pe > 0, pe, 1.0) - 1.0, np.nan)
    return dict(flux=float(q.mean()), flux_columns=q, u_error=u_err, p_error=p_err, z=z, x=X, full=full)
