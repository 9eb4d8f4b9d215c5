"""Impulse waves: the first crest of a gauge record and the thesis' scaling of its amplitude.

Definitions of Paper III (sec. III.2.3, III.3.3, III.4):

- the first wave crest a_m of a gauge record eta(t) is "the first local maximum within an
  interval of 0.4 s that exceeds the minimum value within this interval for 0.04 m"; its time
  is the arrival time (``first_crest``);
- the slide's dimensionless mass M (III.13), thickness S (III.14), Froude number F (III.15) and
  duration Delta T (III.16) (``impulse_parameters``); for an inlet of thickness s, speed v and
  duration dt, m_s = rho_s b s v dt (III.33), so M = S F Delta T (III.39);
- the regressions of the first crest A_m = a_m / h0 fitted to the 112 inlet-driven runs
  (III.34-III.38, ``crest_scaling``).
"""
from __future__ import annotations

import math

import numpy as np

G = 9.81


def first_crest(t, eta, window: float = 0.4, rise: float = 0.04):
    """(a_m, t_arrival): the first sample that is the largest of eta within the window of
    length ``window`` (s) centred on it and stands at least ``rise`` (m) above the smallest
    value in that window (III.3.3, thesis values 0.4 s and 0.04 m at laboratory scale).
    (nan, nan) if there is none. NaN samples (a dry gauge) are ignored. t ascending (s)."""
    t = np.asarray(t, float)
    eta = np.asarray(eta, float)
    if t.shape != eta.shape or t.ndim != 1:
        raise ValueError(f"t and eta must be 1D arrays of one length, got {t.shape} and {eta.shape}")
    ok = np.isfinite(eta)
    t, eta = t[ok], eta[ok]
    half = 0.5 * window
    lo = np.searchsorted(t, t - half, side="left")
    hi = np.searchsorted(t, t + half, side="right")
    for i in range(t.size):
        seg = eta[lo[i]:hi[i]]
        if eta[i] >= seg.max() and eta[i] - seg.min() >= rise:
            return float(eta[i]), float(t[i])
    return math.nan, math.nan


def impulse_parameters(s: float, v: float, dt: float, h0: float, g: float = G) -> dict:
    """Dimensionless slide parameters of an inlet-driven slide of thickness s (m), speed v (m/s)
    and duration dt (s) into still water of depth h0 (m): F (III.15), S (III.14), Delta T
    (III.16) and M = S F Delta T (III.13 with m_s of III.33; per unit width, any density)."""
    if min(s, v, dt, h0) <= 0:
        raise ValueError(f"s, v, dt and h0 must be positive, got {s}, {v}, {dt}, {h0}")
    F = v / math.sqrt(g * h0)
    S = s / h0
    dT = dt * math.sqrt(g / h0)
    return {"F": F, "S": S, "dT": dT, "M": S * F * dT}


def crest_scaling(F: float, S: float, M: float, dT: float, alpha_deg: float) -> dict:
    """The thesis' fits of A_m = a_m / h0 (III.34-III.38; average differences to its runs 26, 20,
    18, 16 and 14 %); alpha_deg is the slope angle (deg)."""
    c = math.cos(math.radians(alpha_deg))
    return {"A_M1": 0.45 * M ** 0.83,
            "A_M2": 1.3 * F ** 1.25 * S ** 0.97,
            "A_M2.2": 1.0 * M ** 0.99 * dT ** -0.58,
            "A_M3": 0.83 * F ** 0.76 * S ** 0.52 * M ** 0.40,
            "A_M4": 0.89 * F ** 0.80 * S ** 0.50 * M ** 0.38 * c ** 0.57}
