"""Granular diagnostics of Paper I, sec. I.4-I.5: Lode angle and ||D|| maps (Figs. I.7, I.10,
I.14), stress ratios MC/DP and MN/DP (Figs. I.8, I.11, I.15), shear bands (Fig. I.16) and the
dissipated energy binned by Lode angle (Fig. I.17).

Input fields are cell-centred: strain rates ``D`` of shape (*grid_shape, 3, 3) in 1/s (planar
2D: zero third row and column; axisymmetric: hoop rate u_r / r at [2, 2]), viscosity ``eta``
(Pa s, dynamic: T_dev = 2 eta D, I.16) and the slide fraction ``alpha_slide`` of grid_shape.
Everything is pure jax.numpy, vectorised over cells and jittable.
"""
from __future__ import annotations

import jax.numpy as jnp

from ..numerics.stencil import sl
from ..rheology.kinematics import deviator, lode_angle, norm, norm_squared
from ..rheology.yield_surfaces import lode_factor_dp, lode_factor_mc, lode_factor_mn

__all__ = ["granular_fields", "dissipation_rate", "dissipation_by_lode",
           "stress_ratio_extremes", "pressure_roughness", "slip_line_cells", "SHEAR_RATE_MIN", "LODE_BAND_DEG",
           "LODE_RANGE_DEG"]

SHEAR_RATE_MIN = 1.0   # 1/s: Fig. I.16 marks shear bands as "shear rate higher than 1 s^-1"
LODE_BAND_DEG = 5.0    # deg: Fig. I.16 marks "Lode-angle between -5 and 5 deg" (red)
LODE_RANGE_DEG = 30.0  # deg: the Lode angle (I.12) lies in [-30, 30]
FULL = 0.999           # slide fraction of a cell "inside" the slide for pressure_roughness


def dissipation_rate(D, eta):
    """Viscous dissipation rate of the granular stress, T_dev : D, in W/m^3 (= Pa/s).

    With T_dev = 2 eta dev(D) (I.16) this is 2 eta dev(D):dev(D) = 4 eta ||dev D||^2 in the
    norm ||A|| = sqrt(tr(A^2)/2) of (I.8); for the incompressible D of the solver dev(D) = D,
    so it is 4 eta ||D||^2. (The shorthand "2 eta ||D||^2" holds only for the Frobenius norm
    |D| = sqrt(tr D^2), see the footnote to I.8; with the I.8 norm it would be half the stress
    power.) The isotropic part -p I does no work on an isochoric D and is left out: this is the
    deviatoric stress power, i.e. the rate of energy dissipated by friction (Fig. I.17).
    """
    return 4.0 * eta * norm_squared(deviator(D))


def granular_fields(D, eta, alpha_slide, mu, d_floor=1e-6, shear_rate_min=SHEAR_RATE_MIN,
                    lode_band_deg=LODE_BAND_DEG) -> dict:
    """Cell fields of the granular analysis, all of ``alpha_slide``'s shape.

    D: (..., 3, 3) strain rate [1/s]; eta: (...) dynamic viscosity [Pa s]; alpha_slide: (...)
    slide fraction [-]; mu = sin(phi) [-], scalar or (...) (Paper I uses mu = sin(phi), the
    element test of Table I.1 too); d_floor [1/s]: below it a cell counts as at rest.

    Every field is 0 outside the slide (alpha_slide <= 0.5). Keys:

    - ``D_norm``: ||D|| = sqrt(tr(D^2)/2) [1/s] (I.8), the "strain rate" of Figs. I.7, I.10,
      I.14.
    - ``lode_angle``: Lode angle (I.12) in degrees, in [-30, 30]; 0 where ||D|| < d_floor (the
      angle of a resting cell is undefined, numerical noise would pick any value).
    - ``stress_ratio_mc_dp``, ``stress_ratio_mn_dp``: yield stress of Mohr-Coulomb (I.28) and
      Matsuoka-Nakai (I.30) over Drucker-Prager (I.24) at the same p and D, i.e. the Lode
      factor ratio g_MC / g_DP (Figs. I.8, I.11, I.15; Table I.1 "relative"); 1 where
      ||D|| < d_floor (the criteria coincide at theta = 0).
    - ``dissipation``: T_dev : D = 4 eta ||dev D||^2 [W/m^3], see ``dissipation_rate``.
    - ``shear_band``: 1.0 where ||D|| > shear_rate_min (default 1 1/s), else 0.0: the blue
      zones of Fig. I.16 ("Shearbands with a shear rate higher than 1 s^-1"; the shear rate is
      the ||D|| plotted in Figs. I.7/I.10/I.14).
    - ``lode_near_zero``: 1.0 where |theta| <= lode_band_deg (default 5 deg) and
      ||D|| >= d_floor, else 0.0: the red zones of Fig. I.16 (near-isochoric shear).
    - ``band_class``: shear_band + 2 lode_near_zero, i.e. 0 neither, 1 shear band only, 2 Lode
      near 0 only, 3 both: the overlay of Fig. I.16, whose point is that the shear bands of
      the low collapses lie where theta ~ 0 (sec. I.5).
    """
    D = jnp.asarray(D)
    slide = jnp.asarray(alpha_slide) > 0.5
    d_norm = norm(D)
    moving = d_norm >= d_floor
    zero = jnp.zeros_like(d_norm)

    lode = jnp.where(moving, jnp.degrees(lode_angle(D)), 0.0)
    dp = lode_factor_dp(D, mu)
    mc = jnp.where(moving, lode_factor_mc(D, mu) / dp, 1.0)
    mn = jnp.where(moving, lode_factor_mn(D, mu) / dp, 1.0)
    band = (d_norm > shear_rate_min).astype(d_norm.dtype)
    near0 = (moving & (jnp.abs(lode) <= lode_band_deg)).astype(d_norm.dtype)

    masked = lambda f: jnp.where(slide, f, zero)
    return {
        "D_norm": masked(d_norm),
        "lode_angle": masked(lode),
        "stress_ratio_mc_dp": masked(mc),
        "stress_ratio_mn_dp": masked(mn),
        "dissipation": masked(dissipation_rate(D, eta)),
        "shear_band": masked(band),
        "lode_near_zero": masked(near0),
        "band_class": masked(band + 2.0 * near0),
    }


def dissipation_by_lode(lode_deg, dissipation, cell_volume, mask, bins=12, dt=1.0):
    """Dissipated energy per Lode-angle bin (Fig. I.17).

    lode_deg: Lode angle [deg]; dissipation: rate [W/m^3]; cell_volume [m^3] broadcastable to
    them (axisymmetric grids: multiply the per-radian volume by 2 pi for the full ring, or
    keep it per radian consistently); mask: cells to count (e.g. alpha_slide > 0.5); bins:
    number of equal bins over [-30, 30] deg (a Python int); dt [s]: time step.

    Returns (edges_deg (bins + 1,), energy (bins,)): energy = sum over the cells of a bin of
    dissipation * volume * dt, in J (in W with dt = 1). The result is additive, so the time
    integral of Fig. I.17 is the sum of the calls of all steps with their dt. Angles are
    clipped to [-30, 30] so a rounding excess does not drop a cell; +30 falls in the last bin.
    With an even ``bins`` (the default 12: 5 deg bins) theta = 0 lies on an edge and counts in
    [0, 5), and rounding noise around an exact 0 (planar flows) splits between the two central
    bins; pass an odd ``bins`` for a bin centred on 0.
    """
    lode = jnp.clip(jnp.ravel(jnp.asarray(lode_deg)), -LODE_RANGE_DEG, LODE_RANGE_DEG)
    shape = jnp.shape(lode_deg)
    w = jnp.where(jnp.broadcast_to(mask, shape),
                  jnp.asarray(dissipation) * jnp.broadcast_to(cell_volume, shape) * dt, 0.0)
    energy, edges = jnp.histogram(lode, bins=bins, range=(-LODE_RANGE_DEG, LODE_RANGE_DEG),
                                  weights=jnp.ravel(w))
    return edges, energy


def stress_ratio_extremes(ratio, mask):
    """(min, max) of a stress ratio field over the cells in ``mask``; (nan, nan) if none.

    For phi = 36.5 deg MN/DP ranges over [0.887, 1.277] (theta = +30 and -30 deg, Table I.1)
    and MC/DP over [0.946, 1.440]: its maximum is the compression corner (-30 deg), but its
    minimum sqrt(3) / sqrt(3 + mu^2) lies on the side of the hexagon at tan(theta) = mu /
    sqrt(3) (18.9 deg), below the extension corner's 0.964. Sec. I.5 quotes "up to 44 %" (MC)
    and "up to 28 %" (MN).
    """
    ratio = jnp.asarray(ratio)
    mask = jnp.broadcast_to(mask, ratio.shape)
    any_ = jnp.any(mask)
    lo = jnp.min(jnp.where(mask, ratio, jnp.inf))
    hi = jnp.max(jnp.where(mask, ratio, -jnp.inf))
    return jnp.where(any_, lo, jnp.nan), jnp.where(any_, hi, jnp.nan)


def pressure_roughness(p, alpha_slide, rho, g, dz):
    """Grid-scale pressure noise inside the slide, in units of one cell's hydrostatic step.

    rms over the cells whose own and 2 ndim face neighbours' slide fraction exceeds ``FULL``
    (0.999) of the summed second differences sum_d (p[i+1] - 2 p[i] + p[i-1]) along each axis
    (Pa), divided by rho |g| dz (Pa): p (Pa) and alpha_slide of the grid's shape, rho the slide
    density (kg/m^3), g (m/s^2), dz the vertical cell size (m). A hydrostatic or any linear
    field gives 0; a smooth field gives O(dz) (its curvature times dz^2); a checkerboard of
    amplitude A gives 4 ndim A / (rho g dz). A measure of the thesis' "oscillations in pressure"
    (sec. II.8.3): C4 and C2 collapses with a smooth pressure give 0.1-0.5 in most frames (up to
    about 3 in single frames of the fast first 0.1 s); a grid-scale pressure mode that persists
    gives 3 and more (C4 at 288x112 with arithmetic shear edges and the predicted pressure
    gradient: `git show d25195a:validation/collapses_predicted.md`, a report since merged into
    validation/collapses.md, whose "Pressure oscillations" section has the current runs). NaN
    where no cell qualifies.
    """
    p = jnp.asarray(p)
    inner = _full_with_neighbours(jnp.asarray(alpha_slide) > FULL)
    lap = jnp.zeros_like(p)
    for d in range(p.ndim):
        lo, mid, hi = (sl(p.ndim, d, slice(a, p.shape[d] - 2 + a)) for a in (0, 1, 2))
        lap = lap + _pad_inner(p[hi] - 2.0 * p[mid] + p[lo], d)
    count = jnp.sum(inner)
    rms = jnp.sqrt(jnp.sum(jnp.where(inner, lap, 0.0) ** 2) / jnp.maximum(count, 1))
    return jnp.where(count > 0, rms / (rho * abs(g) * dz), jnp.nan)


def slip_line_cells(d_norm, alpha_slide, min_rate=0.1, ratio=2.0):
    """(count, of) cells on slip lines one cell wide: ||D|| (1/s) above ``ratio`` times the mean
    of its 2 ndim face neighbours and above ``min_rate``, among the cells whose own and face
    neighbours' slide fraction exceeds FULL (``of``: those of them above ``min_rate``). A smooth
    field, or a band two cells wide or more, has none; a line one cell wide along the grid
    diagonal has every cell of it counted (its face neighbours are all off the line).
    """
    d = jnp.asarray(d_norm)
    inner = _full_with_neighbours(jnp.asarray(alpha_slide) > FULL)
    nb = sum(_pad_inner(d[lo] + d[hi], ax) for ax, lo, hi in _face_pairs(d)) / (2 * d.ndim)
    moving = inner & (d > min_rate)
    return int(jnp.sum(moving & (d > ratio * nb))), int(jnp.sum(moving))


def _face_pairs(f):
    """(axis, lower, upper): per axis the index slices of each inner cell's two face neighbours."""
    return [(ax, *(sl(f.ndim, ax, slice(k, f.shape[ax] - 2 + k)) for k in (0, 2))) for ax in range(f.ndim)]


def _pad_inner(x, ax):
    """An array over the inner cells along ``ax`` padded back to the grid with zeros."""
    pad = [(0, 0)] * x.ndim
    pad[ax] = (1, 1)
    return jnp.pad(x, pad)


def _full_with_neighbours(full):
    """Cells flagged ``full`` whose 2 ndim face neighbours are too (boundary cells: never, they
    have no second difference)."""
    inner = full
    for ax, lo, hi in _face_pairs(full):
        inner = inner & _pad_inner(full[lo] & full[hi], ax)
    return inner
