"""Moving no-slip walls (``velocity`` on a no_slip side) and oblique inlets
(``tangential_velocity``): the wall's tangential velocity enters the implicit viscous stress,
the momentum advection and the strain rate through the ghost values 2 U_w - u."""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from helpers import BASE, simulate
from slidewave.analysis.cavity import centre_lines, extrema, ghia_errors, read_ghia
from slidewave.io.case import parse_case


def single_fluid(rho, nu, **changes):
    """helpers.BASE with one Newtonian material "fluid" (no interface to transport)."""
    raw = copy.deepcopy(BASE)
    raw["materials"] = {"fluid": {"density": rho, "viscosity": {"model": "newtonian", "nu": nu}}}
    raw["initial"] = {"background": "fluid", "regions": []}
    raw["physics"] = {"gravity": [0.0, 0.0]}
    raw.update(changes)
    raw["output"]["every"] = raw["time"]["end"]
    return parse_case(raw)


# Ghia, Ghia & Shin (1982), Tables I and II (u on x = 1/2, v on y = 1/2)
GHIA = Path(__file__).parents[1] / "validation" / "data" / "ghia_1982.csv"
# grid-converged Re = 100 extrema as quoted in the later literature (min u on the vertical,
# max and min v on the horizontal centre line); Ghia's own are 1.5-3.5 % smaller in magnitude
CONVERGED = np.array([-0.2140424, 0.1795728, -0.2538030])


def test_couette_flow_under_a_moving_lid_at_1000x_explicit_dt():
    """Plane Couette flow, nu = 1 m^2/s, dt = 1000 x h^2 / (4 nu): the steady profile u = U y / H
    is exact on the grid (the ghost 2 U - u puts U on the wall), so it holds to round-off."""
    n, U = 16, 1e-3  # slow: the convective CFL does not bind
    h = 1.0 / n
    dt = 1000 * h * h / 4.0
    case = single_fluid(1000.0, 1.0, domain={"mode": "planar", "lo": [0.0, 0.0], "hi": [0.25, 1.0], "cells": [8, n]},
                        boundaries={"x_lo": {"type": "periodic"}, "x_hi": {"type": "periodic"},
                                    "y_hi": {"type": "no_slip", "velocity": [U, 0.0]}},
                        time={"end": 40 * dt, "dt_max": dt, "dt_init": dt, "cfl": 0.5})
    model, geom, s, infos = simulate(case)
    assert all(bool(i.finite) for i in infos)
    assert min(float(i.visc_cfl) for i in infos[1:]) > 500
    y = model.grid.centers(1)
    u = np.asarray(s.u[0])[:-1]
    assert np.abs(u - U * y[None]).max() / U < 1e-10
    assert np.abs(np.asarray(s.u[1])).max() < 1e-12


def _cavity(n):
    case = single_fluid(1.0, 0.01, domain={"mode": "planar", "lo": [0.0, 0.0], "hi": [1.0, 1.0], "cells": [n, n]},
                        boundaries={"y_hi": {"type": "no_slip", "velocity": [1.0, 0.0]}},
                        time={"end": 20.0, "dt_max": 0.05, "dt_init": 1e-3, "cfl": 0.5})
    model, geom, s, infos = simulate(case)
    assert all(bool(i.finite) for i in infos)
    su, sv = centre_lines(model.grid, s.u)
    eu, ev = ghia_errors(su, sv, read_ghia(GHIA, 100))
    return eu, ev, np.array(extrema(su, sv))


def test_lid_driven_cavity_re100_against_ghia():
    """Lid-driven cavity at Re = U L / nu = 100, steady by t = 20 L / U (t = 30 changes nothing
    at 5 digits). At 32 x 32 the centre-line profiles lie within 0.01 U of Ghia et al.'s table
    everywhere (measured 0.0025 for u, 0.0070 for v), about the accuracy of that table itself;
    the extrema converge to the grid-converged values at second order (16 -> 32: error / 5)."""
    eu16, ev16, x16 = _cavity(16)
    eu32, ev32, x32 = _cavity(32)
    assert np.abs(eu32).max() < 0.01 and np.abs(ev32).max() < 0.01
    e16, e32 = np.abs(x16 - CONVERGED), np.abs(x32 - CONVERGED)
    assert np.all(e32 < 0.25 * e16 * 1.1)  # second order: a quarter, 10 % slack
    assert np.all(e32 / np.abs(CONVERGED) < 0.025)


def _stream(nu, initial_v):
    regions = [{"component": "fluid", "shape": "box", "lo": [0.0, 0.0], "hi": [1.0, 0.5],
                "velocity": [0.5, initial_v]}]
    case = single_fluid(1000.0, nu, initial={"background": "fluid", "regions": regions},
                        boundaries={"x_lo": {"type": "inlet", "component": "fluid", "velocity": 0.5,
                                             "tangential_velocity": [0.3]},
                                    "x_hi": {"type": "open"},
                                    "y_lo": {"type": "periodic"}, "y_hi": {"type": "periodic"}},
                        time={"end": 0.4, "dt_max": 0.01, "dt_init": 0.01})
    return simulate(case)


def test_oblique_inlet_keeps_a_uniform_stream_and_brings_its_momentum():
    """An inlet with normal speed 0.5 and tangential 0.3 m/s (periodic along the side):
    - a stream already at (0.5, 0.3) stays uniform to round-off (with a wall at rest instead,
      the tangential velocity near the inlet would decay);
    - into fluid at rest, the tangential momentum inside grows at the inflow's flux
      rho U V L = 75 N/m until it reaches the outlet (viscous wall shear 1e-5 of it)."""
    model, geom, s, infos = _stream(1e-3, 0.3)
    assert np.abs(np.asarray(s.u[0]) - 0.5).max() < 1e-12
    assert np.abs(np.asarray(s.u[1]) - 0.3).max() < 1e-12
    model, geom, s, infos = _stream(1e-6, 0.0)
    g = model.grid
    v = np.asarray(s.u[1])[:, :-1]  # periodic: the last face repeats the first
    momentum = 1000.0 * v.sum() * g.dx[0] * g.dx[1]
    expected = 1000.0 * 0.5 * 0.3 * 0.5 * float(s.t)
    assert abs(momentum / expected - 1) < 1e-4
    assert v.max() <= 0.3 + 1e-12 and v.min() >= -1e-12  # transport makes no new extrema


def test_annular_couette_flow_axisymmetric_second_order():
    """Axisymmetric (r, z): fluid between r1 = 0.5 and r2 = 1 m, the outer wall sliding along z
    at U, periodic in z: u_z = U ln(r / r1) / ln(r2 / r1). Error 6.7e-4 U at 16 cells across the
    gap, 1.7e-4 U at 32: second order."""
    errs = []
    for n in (16, 32):
        r1, r2, U = 0.5, 1.0, 1e-3
        h = (r2 - r1) / n
        dt = 1000 * h * h / 4
        case = single_fluid(1000.0, 1.0,
                            domain={"mode": "axisymmetric", "lo": [r1, 0.0], "hi": [r2, 0.125], "cells": [n, 4]},
                            boundaries={"x_lo": {"type": "no_slip"}, "x_hi": {"type": "no_slip", "velocity": [0.0, U]},
                                        "y_lo": {"type": "periodic"}, "y_hi": {"type": "periodic"}},
                            time={"end": 60 * dt, "dt_max": dt, "dt_init": dt, "cfl": 0.5})
        model, geom, s, infos = simulate(case)
        r = model.grid.centers(0)
        w = np.asarray(s.u[1])
        exact = U * np.log(r / r1) / np.log(r2 / r1)
        errs.append(np.abs(w - exact[:, None]).max() / U)
        assert np.abs(np.asarray(s.u[0])).max() < 1e-15
    assert errs[1] < 1e-3
    assert 1.9 < np.log2(errs[0] / errs[1]) < 2.1


def test_3d_couette_flow_under_a_lid_moving_diagonally():
    """3D, periodic in x and z, the top wall moving at (U, 0, W): both profiles linear, exact on
    the grid to round-off."""
    n, U, W = 16, 1e-3, -5e-4
    h = 1.0 / n
    dt = 1000 * h * h / 4.0
    case = single_fluid(1000.0, 1.0, domain={"mode": "planar", "lo": [0.0, 0.0, 0.0], "hi": [0.25, 1.0, 0.25],
                                             "cells": [4, n, 4]},
                        physics={"gravity": [0.0, 0.0, 0.0]},
                        boundaries={"x_lo": {"type": "periodic"}, "x_hi": {"type": "periodic"},
                                    "z_lo": {"type": "periodic"}, "z_hi": {"type": "periodic"},
                                    "y_hi": {"type": "no_slip", "velocity": [U, 0.0, W]}},
                        time={"end": 40 * dt, "dt_max": dt, "dt_init": dt, "cfl": 0.5})
    model, geom, s, infos = simulate(case)
    y = model.grid.centers(1)[None, :, None]
    assert np.abs(np.asarray(s.u[0]) - U * y).max() / U < 1e-10
    assert np.abs(np.asarray(s.u[2]) - W * y).max() / abs(W) < 1e-10
    assert np.abs(np.asarray(s.u[1])).max() < 1e-12
