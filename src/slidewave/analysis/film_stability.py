"""Linear stability of a Newtonian film flowing down an incline: the exact reference of
``validation/roll_waves.py``.

The flat (Nusselt) film h deep, surface speed U_s = g sin(theta) h^2 / (2 nu), no slip at the
base, a passive gas above (no stress, no pressure at the surface, no surface tension), perturbed
by a wave ~ exp(i k (x - c t)): the Orr-Sommerfeld equation with the linearised kinematic and
stress conditions at the displaced surface (Benjamin 1957, Yih 1963). In units of h and U_s, with
y in [0, 1] from the base, base flow U = 2 y - y^2, alpha = k h and R = U_s h / nu:

    (U - c) (phi'' - alpha^2 phi) + 2 phi = (phi'''' - 2 alpha^2 phi'' + alpha^4 phi) / (i alpha R)
    base:        phi = phi' = 0
    kinematic:   (c - 1) eta = phi(1)
    tangential:  phi'' + alpha^2 phi - 2 eta = 0
    normal:      phi''' - (3 alpha^2 + i alpha R (1 - c)) phi' - 2 i alpha cot(theta) eta = 0

solved as a generalised eigenproblem in c by Chebyshev collocation in the split form
(phi, chi = phi'' - alpha^2 phi, eta), which keeps its digits at large N where collocating the
fourth derivative loses them. The surface mode is the eigenvalue that tends to c = 2 as alpha -> 0;
to first order in alpha, c = 2 + i alpha (8 R / 15 - (2/3) cot(theta)) (``long_wave_growth_rate``).
NumPy / SciPy, host side.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.linalg import eig

__all__ = ["surface_mode", "film_wave", "long_wave_growth_rate"]


@lru_cache(maxsize=8)
def _chebyshev(n: int):
    """Gauss-Lobatto points y in [0, 1] (y[0] = 1, the surface; y[n] = 0, the base) and the first
    and second derivative matrices there."""
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.r_[2.0, np.ones(n - 1), 2.0] * (-1.0) ** np.arange(n + 1)
    dx = x[:, None] - x[None, :]
    d = np.outer(c, 1.0 / c) / (dx + np.eye(n + 1))
    d -= np.diag(d.sum(axis=1))
    d1 = 2.0 * d  # d/dy = 2 d/dx
    return (x + 1.0) / 2.0, d1, d1 @ d1


def surface_mode(alpha: float, R: float, cot_theta: float, n: int = 32) -> complex:
    """Complex wave speed c (units of U_s) of the film's surface mode at alpha = k h and
    R = U_s h / nu; the growth rate is k U_s Im(c) (1/s), the phase speed U_s Re(c) (m/s)."""
    y, d1, d2 = _chebyshev(n)
    m = n + 1
    eye = np.eye(m)
    iaR = 1j * alpha * R
    A = np.zeros((2 * m + 1, 2 * m + 1), complex)
    B = np.zeros_like(A)
    P, X, e = slice(0, m), slice(m, 2 * m), 2 * m
    A[P, P], A[P, X] = d2 - alpha**2 * eye, -eye  # chi = phi'' - alpha^2 phi
    # i alpha R [(U - c) chi + 2 phi] = chi'' - alpha^2 chi
    A[X, P] = 2.0 * iaR * eye
    A[X, X] = iaR * np.diag(2.0 * y - y * y) - (d2 - alpha**2 * eye)
    B[X, X] = iaR * eye
    for r in (0, n, m, m + n):  # boundary rows take the boundary conditions
        A[r], B[r] = 0.0, 0.0
    A[0, P], A[n, P] = d1[n], eye[n]  # base (row n of the points): phi' = phi = 0
    # normal stress, phi''' = chi' + alpha^2 phi'
    A[m, X] = d1[0]
    A[m, P] = (-2.0 * alpha**2 - iaR) * d1[0]
    A[m, e] = -2j * alpha * cot_theta
    B[m, P] = -iaR * d1[0]
    A[m + n, X], A[m + n, P], A[m + n, e] = eye[0], 2.0 * alpha**2 * eye[0], -2.0  # tangential stress
    A[e, 0], A[e, e], B[e, e] = 1.0, 1.0, 1.0  # kinematic: phi(1) + eta = c eta
    scale = 1.0 / np.maximum(np.abs(A).max(axis=1), np.abs(B).max(axis=1))  # equilibrated rows
    w = eig(A * scale[:, None], B * scale[:, None], right=False)
    w = w[np.isfinite(w) & (np.abs(w) < 1e8)]
    # the surface mode: nearest its long-wave form (the shear modes lie far below, Im c < -2)
    guess = 2.0 + 1j * alpha * (8.0 * R / 15.0 - 2.0 * cot_theta / 3.0)
    return complex(w[np.argmin(np.abs(w - guess))])


def film_wave(k: float, h: float, nu: float, g: float, theta: float, n: int = 32) -> tuple[float, float]:
    """Growth rate sigma (1/s) and phase speed c (m/s) of a surface wave of wavenumber k (1/m) on
    a film h (m) deep, kinematic viscosity nu (m^2/s), down a plane at theta (rad), gravity g."""
    u_s = g * np.sin(theta) * h * h / (2.0 * nu)
    c = surface_mode(k * h, u_s * h / nu, 1.0 / np.tan(theta), n)
    return float(k * u_s * c.imag), float(u_s * c.real)


def long_wave_growth_rate(k: float, h: float, nu: float, g: float, theta: float) -> float:
    """The first term in k h of ``film_wave``'s growth rate (1/s): sigma = k^2 h U_s (8 R / 15 -
    (2/3) cot(theta)), zero at R_c = (5/4) cot(theta). At k h = 0.31 it is four times the exact
    rate at R = 3.6 and puts the threshold 27 % low (the exact R_c rises with k)."""
    u_s = g * np.sin(theta) * h * h / (2.0 * nu)
    R = u_s * h / nu
    return float(k * k * h * u_s * (8.0 * R / 15.0 - 2.0 / (3.0 * np.tan(theta))))
