"""Figures of the rheology library as PNG: yield surfaces (Fig. I.3), alignment (Fig. I.2),
particle pressure (Figs. II.4, II.5) and drag / permeability (Fig. II.6).

Stresses are drawn compression-positive (sigma = -T, soil-mechanics habit) in the deviatoric
plane, with coordinates scaled so that the distance from the origin is ||T_dev|| / p (I.8).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_open
from . import drag as drag_mod
from .friction import ConstantFriction
from .particle_pressure import (CriticalStateLine, PhiIPressure, PhiJPressure,
                                phi_I_pressure_original, phi_J_pressure_original)
from .reference_stress import (alignment_direction, associated_flow_direction_mn,
                               barodesy_alpha, barodesy_strain_direction)
from .viscosity import FrictionalViscosity
from .yield_surfaces import k_mn

__all__ = ["plot_all", "plot_yield_surfaces", "plot_alignment", "plot_particle_pressure_phi_I",
           "plot_particle_pressure_phi_J", "plot_drag", "TABLE_II1", "TABLE_II2"]

# Two-phase parameters of Table II.1 (subaerial) and Table II.2 (subaquatic).
TABLE_II1 = dict(a=130.0, phi_rlp=0.53, phi_rcp=0.63, rho_g=2600.0, d=1e-3, dphi=0.1,
                 phi_bar=0.6)
TABLE_II2 = dict(a=130.0, phi_rlp=0.53, phi_rcp=0.63, nu_c=1.2e-5, rho_c=1000.0, phi_m=0.585,
                 S0=5.0)


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: Path) -> Path:
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format="png", dpi=120)
    _pyplot().close(fig)
    return path


def _sweep(n):
    """Unit principal strain rates for deviatoric polar angles omega in [0, 2 pi]."""
    om = np.linspace(0.0, 2.0 * np.pi, n)
    d = (2.0 / np.sqrt(3.0)) * np.stack(
        [np.cos(om), np.cos(om - 2 * np.pi / 3), np.cos(om + 2 * np.pi / 3)], axis=-1)
    return d


def _plane(v):
    """Deviatoric-plane coordinates of principal values v (..., 3), radius = ||dev v|| (I.8)."""
    x = (v[..., 1] - v[..., 2]) / np.sqrt(2.0)
    y = (2.0 * v[..., 0] - v[..., 1] - v[..., 2]) / np.sqrt(6.0)
    return x / np.sqrt(2.0), y / np.sqrt(2.0)


def _eta_over_p(model, D):
    import jax
    return jax.jit(lambda D: model.eta_raw(D, 1.0))(D)  # one fused program: fast to build


def _stresses(surface, mu, d):
    """Principal stresses T / p (..., 3) of a surface for principal strain rates d."""
    model = FrictionalViscosity(surface, ConstantFriction(mu), 0.0, math.inf, D_reg=0.0)
    D = np.einsum("...i,ij->...ij", d, np.eye(3))
    x = np.asarray(_eta_over_p(model, D))
    return -1.0 + 2.0 * x[..., None] * d


def plot_yield_surfaces(path, phi_deg=36.5) -> Path:
    """Fig. I.3: DP, MC and MN in the deviatoric plane at p = 1 (compression positive)."""
    plt = _pyplot()
    mu = math.sin(math.radians(phi_deg))
    d = _sweep(721)
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    for surface, colour, label in (("DP", "tab:blue", "Drucker-Prager"),
                                   ("MC", "tab:orange", "Mohr-Coulomb"),
                                   ("MN", "tab:green", "Matsuoka-Nakai")):
        x, y = _plane(-_stresses(surface, mu, -d))
        ax.plot(x, y, color=colour, label=label)
    r = 1.0
    for ang, name in ((90, "TXC"), (-90, "TXE"), (0, "SHR")):
        a = math.radians(ang)
        ax.plot([0, r * math.cos(a)], [0, r * math.sin(a)], color="0.7", lw=0.8, ls="--")
        ax.annotate(name, (1.05 * r * math.cos(a), 1.05 * r * math.sin(a)), ha="center")
    for k, lab in enumerate(("$\\sigma_1$", "$\\sigma_2$", "$\\sigma_3$")):
        e = np.zeros(3)
        e[k] = 1.0
        ex, ey = _plane(e)
        ax.annotate(lab, (1.25 * ex / math.hypot(ex, ey), 1.25 * ey / math.hypot(ex, ey)))
    ax.set_aspect("equal")
    ax.set_xlim(-1.3, 1.3)
    ax.set_ylim(-1.3, 1.3)
    ax.set_title(f"yield surfaces, deviatoric plane, $\\phi$ = {phi_deg}$^\\circ$; "
                 "radius $\\|T_{dev}\\|/p$", fontsize=9)
    ax.legend(loc="lower right", fontsize=8)
    return _save(fig, Path(path))


def plot_alignment(path, phi_deg=36.5, n_points=24) -> Path:
    """Fig. I.2: MN surface and strain-rate directions of alignment, associated flow, Barodesy."""
    import jax
    import jax.numpy as jnp

    plt = _pyplot()
    mu = math.sin(math.radians(phi_deg))
    k = float(k_mn(mu))
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    x, y = _plane(-_stresses("MN", mu, -_sweep(721)))
    ax.plot(x, y, color="k", lw=1.0, label="Matsuoka-Nakai")
    d = _sweep(n_points + 1)[:-1]
    t = _stresses("MN", mu, d)                       # stresses on the surface, T / p
    T = jnp.asarray(np.einsum("...i,ij->...ij", t, np.eye(3)))
    px, py = _plane(-t)
    ax.plot(px, py, "k.", ms=5)
    dirs = jax.jit(lambda T: (alignment_direction(T), associated_flow_direction_mn(T, k),
                              barodesy_strain_direction(T)))(T)
    dirs = zip(("alignment (von Mises)", "associated flow rule", "Barodesy"),
               ("tab:blue", "tab:green", "tab:orange"), dirs)
    for label, colour, Dh in dirs:
        v = -np.diagonal(np.asarray(Dh), axis1=-2, axis2=-1)  # compression-positive rate
        ux, uy = _plane(v)
        ax.quiver(px, py, ux, uy, color=colour, angles="xy", scale_units="xy", scale=5.0,
                  width=0.004, label=label)
    ax.set_aspect("equal")
    ax.set_xlim(-1.1, 1.1)
    ax.set_ylim(-1.1, 1.1)
    ax.set_title(f"stress / strain-rate directions, MN, $\\phi$ = {phi_deg}$^\\circ$, "
                 f"Barodesy $\\alpha$ = {float(barodesy_alpha(k)):.3f}", fontsize=9)
    ax.legend(loc="lower right", fontsize=7)
    return _save(fig, Path(path))


def _jit(fn):
    import jax
    return jax.jit(fn)  # one compiled program per curve family, not one per operation


def plot_particle_pressure_phi_I(path) -> Path:
    """Fig. II.4: phi(I) pressure (II.40) vs the original (II.39) and the CSL (II.37)."""
    plt = _pyplot()
    P = TABLE_II1
    model = PhiIPressure(**P)
    csl = CriticalStateLine(P["a"], P["phi_rlp"], P["phi_rcp"])
    phi = np.linspace(0.50, P["phi_rcp"] - 1e-4, 600)
    rates = (1.0, 10.0, 100.0)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    a1.plot(phi, np.asarray(csl.p_s(phi)), "k", label="critical state (II.37)")
    p_axis = np.logspace(0, 4, 300)
    a2.plot(p_axis, np.asarray(csl.critical_packing(p_axis)), "k")
    critical = _jit(model.critical_packing)
    p_s = _jit(model.p_s)
    original = _jit(lambda phi, S: phi_I_pressure_original(phi, S, P["rho_g"], P["d"],
                                                           P["dphi"], P["phi_rcp"]))
    for S, c in zip(rates, ("tab:blue", "tab:orange", "tab:green")):
        a1.plot(phi, np.asarray(p_s(phi, S)), color=c, label=f"(II.40), |S| = {S:g} 1/s")
        a1.plot(phi, np.asarray(original(phi, S)), color=c, ls="--")
        a2.plot(p_axis, np.asarray(critical(p_axis, S)), color=c)
        a2.plot(p_axis, P["phi_rcp"] - 2 * S * P["d"] * P["dphi"] * np.sqrt(P["rho_g"] / p_axis),
                color=c, ls="--")
    a1.set(yscale="log", ylim=(1, 1e5), xlabel="$\\phi_g$", ylabel="$p_s$ [Pa]")
    a1.legend(fontsize=7)
    a2.set(xscale="log", ylim=(0.5, 0.64), xlabel="$p_s$ [Pa]", ylabel="critical $\\phi_g$")
    fig.suptitle("phi(I) particle pressure, Table II.1 (dashed: Forterre & Pouliquen II.39)",
                 fontsize=9)
    return _save(fig, Path(path))


def plot_particle_pressure_phi_J(path) -> Path:
    """Fig. II.5: phi(J) pressure with creep (II.43-II.44) vs the original (II.42)."""
    plt = _pyplot()
    P = TABLE_II2
    model = PhiJPressure(**P)
    csl = CriticalStateLine(P["a"], P["phi_rlp"], P["phi_rcp"])
    phi = np.linspace(0.50, P["phi_rcp"] - 1e-4, 600)
    rates = (1.0, 4.5, 10.0, 100.0)  # 4.5 < S0: creep limit phi_hat_m = 0.6075
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    a1.plot(phi, np.asarray(csl.p_s(phi)), "k", label="critical state (II.37)")
    p_axis = np.logspace(0, 4, 300)
    a2.plot(p_axis, np.asarray(csl.critical_packing(p_axis)), "k")
    critical = _jit(model.critical_packing)
    p_s = _jit(model.p_s)
    original = _jit(lambda phi, S: phi_J_pressure_original(phi, S, P["nu_c"], P["rho_c"],
                                                           P["phi_m"]))
    for S, c in zip(rates, colours):
        a1.plot(phi, np.asarray(p_s(phi, S)), color=c, label=f"(II.43), |S| = {S:g} 1/s")
        a1.plot(phi, np.asarray(original(phi, S)), color=c, ls="--")
        a2.plot(p_axis, np.asarray(critical(p_axis, S)), color=c)
        J = 2 * S * P["nu_c"] * P["rho_c"] / p_axis
        a2.plot(p_axis, P["phi_m"] / (1 + np.sqrt(J)), color=c, ls="--")
    a2.axhspan(P["phi_m"], P["phi_rcp"], color="0.9", zorder=0)
    a1.set(yscale="log", ylim=(1, 1e5), xlabel="$\\phi_g$", ylabel="$p_s$ [Pa]")
    a1.legend(fontsize=7)
    a2.set(xscale="log", ylim=(0.5, 0.64), xlabel="$p_s$ [Pa]", ylabel="critical $\\phi_g$")
    fig.suptitle("phi(J) particle pressure with creep S0 = 5 1/s, Table II.2 "
                 "(dashed: Boyer et al. II.42; grey: creep only)", fontsize=9)
    return _save(fig, Path(path))


def plot_drag(path, nu_c=1.2e-5, rho_c=1000.0) -> Path:
    """Fig. II.6: Kozeny-Carman drag k_gc (II.45) and permeability kappa (II.47)."""
    plt = _pyplot()
    phi = np.linspace(0.3, 0.64, 200)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    for d_mm in (0.1, 0.225, 0.5, 1.0, 2.0):
        m = drag_mod.KozenyCarman(d_mm * 1e-3, nu_c, rho_c)
        a1.plot(phi, np.asarray(m.k_gc(phi)), label=f"d = {d_mm:g} mm")
        a2.plot(phi, np.asarray(m.permeability(phi)), label=f"d = {d_mm:g} mm")
    a1.set(yscale="log", xlabel="$\\phi_g$", ylabel="$k_{gc}$ [kg m$^{-3}$ s$^{-1}$]",
           title=f"drag, $\\nu_c$ = {nu_c:g} m$^2$/s, $\\rho_c$ = {rho_c:g} kg/m$^3$")
    a2.set(yscale="log", xlabel="$\\phi_g$", ylabel="$\\kappa$ [m$^2$]",
           title="intrinsic permeability")
    a1.legend(fontsize=7)
    return _save(fig, Path(path))


def plot_all(outdir, phi_deg=36.5) -> list[Path]:
    """All rheology figures into ``outdir`` (created); returns the PNG paths."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    return [
        plot_yield_surfaces(out / "yield_surfaces_I3.png", phi_deg),
        plot_alignment(out / "alignment_I2.png", phi_deg),
        plot_particle_pressure_phi_I(out / "particle_pressure_phi_I_II4.png"),
        plot_particle_pressure_phi_J(out / "particle_pressure_phi_J_II5.png"),
        plot_drag(out / "drag_permeability_II6.png"),
    ]
