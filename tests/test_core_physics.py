"""Core solver against analytic solutions: hydrostatics, Poiseuille (1 and 2 layers, planar and
axisymmetric) at time steps far beyond the explicit viscous limit, Taylor-Green decay."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from helpers import make_case, simulate
from slidewave.runner import build

G = 9.81


def _hydrostatic(grid, rho_cells, g=G):
    """Discrete hydrostatic pressure for p = 0 at the open top (rho_face = mean of the cells)."""
    rho = np.asarray(rho_cells)
    dz = grid.dx[1]
    p = np.zeros_like(rho)
    p[:, -1] = rho[:, -1] * g * dz / 2
    for j in range(grid.shape[1] - 2, -1, -1):
        p[:, j] = p[:, j + 1] + 0.5 * (rho[:, j] + rho[:, j + 1]) * g * dz
    return p


@pytest.mark.parametrize("level", [0.25, 0.2])
def test_water_air_at_rest_stays_at_rest(level):
    """1 s of water under air: |u| < 1e-6 m/s; p hydrostatic to 1e-8 (relative to its maximum),
    asserted 1e-12 for the exact continuous hydrostatic pressure at the cell centres.

    level 0.25 puts the surface on a cell face; 0.2 inside a cell row (0.4 of a row). The
    default gravity density here ("auto": "layered", each cell's components stacked by density
    along g for the faces' weight) rests with the exact hydrostatic pressure in both: measured
    1e-15 for 0.2 (until 2026-12-25 "momentum" was the default, exact only against its own
    discrete state: the test below)."""
    case = make_case(
        initial={"background": "air", "regions": [{"component": "water", "shape": "below", "level": level}]},
        boundaries={"y_hi": {"type": "open"}},
        time={"end": 1.0, "dt_max": 0.02, "dt_init": 0.02},
    )
    model, geom, s, infos = simulate(case)
    assert model.phys.gravity_density == "layered"
    umax = max(float(np.abs(np.asarray(x)).max()) for x in s.u)
    assert umax < 1e-6
    z = model.grid.centers(1)
    H = model.grid.hi[1]
    exact = np.where(z > level, 1.0 * G * (H - z), 1.0 * G * (H - level) + 1000.0 * G * (level - z))
    err = np.abs(np.asarray(s.p) - exact[None, :]).max() / exact.max()
    print(f"rest, level {level}: |u| {umax:.1e} m/s, p against the exact hydrostatic {err:.1e}")
    assert err < 1e-12


def test_momentum_gravity_density_rests_with_its_discrete_hydrostatic_state():
    """With ``physics.gravity_density = "momentum"`` (the face's momentum density, which spreads
    each cell's mass over the cell; what granular cases take) a surface inside a cell row (level
    0.2 m) rests with the discrete hydrostatic pressure of that spread mass: |u| < 1e-6 m/s, p to
    1e-8 of it (not the exact continuous one, which the layered default reaches, above)."""
    case = make_case(
        initial={"background": "air", "regions": [{"component": "water", "shape": "below", "level": 0.2}]},
        boundaries={"y_hi": {"type": "open"}}, physics={"gravity_density": "momentum"},
        time={"end": 1.0, "dt_max": 0.02, "dt_init": 0.02})
    model, geom, s, infos = simulate(case)
    assert max(float(np.abs(np.asarray(x)).max()) for x in s.u) < 1e-6
    rho = np.asarray(model.density(s.alpha))
    p_h = _hydrostatic(model.grid, rho)
    assert np.abs(np.asarray(s.p) - p_h).max() / p_h.max() < 1e-8


def test_a_jitted_step_compiles_once():
    """The initial state carries the types the step returns (t and dt were weakly typed Python
    scalars): a jitted step compiled a second program after its first call, in every script and
    test that loops over ``jax.jit(model.step)``."""
    case = make_case(initial={"background": "air", "regions": [{"component": "water", "shape": "below", "level": 0.2}]},
                     boundaries={"y_hi": {"type": "open"}})
    model, geom, s0, _ = build(case)
    step = jax.jit(model.step)
    s1, _ = step(s0, geom, jnp.asarray(1.0))
    s2, _ = step(s1, geom, jnp.asarray(1.0))

    def types(s):
        return [(x.shape, x.dtype, x.weak_type) for x in jax.tree_util.tree_leaves(s)]

    assert types(s0) == types(s1) == types(s2)
    assert step._cache_size() == 1


def test_pressure_reference_sets_the_level_of_a_closed_box():
    """Water under air in a closed box (no open side): the pressure's level is free, the
    solver's own a zero mean over the cells. With ``physics.pressure_reference`` in the air,
    p = 0 there and p is the same field otherwise (a constant apart, 1e-9 relative) after 5
    steps, the same velocity (1e-12 m/s); inside the water it is then the water's weight below the
    reference, as under an open top. A point inside a solid is a case error."""
    from slidewave.io.case import CaseError

    base = dict(initial={"background": "air", "regions": [{"component": "water", "shape": "below", "level": 0.25}]},
                time={"end": 1.0, "dt_max": 0.02, "dt_init": 0.02})
    _, _, s0, _ = simulate(make_case(**base), n_steps=5)
    model, _, s1, _ = simulate(make_case(**base, physics={"pressure_reference": [0.5, 0.45]}), n_steps=5)
    p0, p1 = np.asarray(s0.p), np.asarray(s1.p)
    assert p1[model.phys.pressure_ref] == 0.0 and model.phys.pressure_ref == (16, 14)
    shift = p1 - p0
    assert np.ptp(shift) < 1e-9 * np.abs(p0).max() and abs(shift.mean()) > 100.0
    assert max(float(np.abs(np.asarray(a) - np.asarray(b)).max()) for a, b in zip(s0.u, s1.u)) < 1e-12
    z = model.grid.centers(1)
    exact = np.where(z > 0.25, 1.0 * G * (z[14] - z), 1.0 * G * (z[14] - 0.25) + 1000.0 * G * (0.25 - z))
    assert np.abs(p1 - exact[None, :]).max() < 1e-8 * 1000.0 * G * 0.25
    solid = make_case(**base, physics={"pressure_reference": [0.5, 0.05]},
                      solids=[{"shape": "box", "lo": [0.0, 0.0], "hi": [1.0, 0.1]}])
    with pytest.raises(CaseError, match="physics.pressure_reference: the point lies inside a solid"):
        build(solid)


def _channel_case(cells, nu_lo, nu_hi=None, interface=None, G_x=1e-3, dt=0.25, axisym=False, end=None):
    mats = {"lo": {"density": 1000.0, "viscosity": {"model": "newtonian", "nu": nu_lo}}}
    regions = []
    if nu_hi is not None:
        mats["hi"] = {"density": 1000.0, "viscosity": {"model": "newtonian", "nu": nu_hi}}
        regions = [{"component": "hi", "shape": "box", "lo": [0.0, interface], "hi": [0.25, 1.0]}]
    else:
        mats["hi"] = {"density": 1000.0, "viscosity": {"model": "newtonian", "nu": nu_lo}}
    if axisym:  # pipe of radius 1 along z: r in [0, 1], periodic in z, gravity along z
        dom = {"mode": "axisymmetric", "lo": [0.0, 0.0], "hi": [1.0, 0.25], "cells": cells}
        bnd = {"x_lo": {"type": "axis"}, "x_hi": {"type": "no_slip"},
               "y_lo": {"type": "periodic"}, "y_hi": {"type": "periodic"}}
        grav = [0.0, G_x]
    else:  # channel of height 1 between walls, periodic in x, body force along x
        dom = {"mode": "planar", "lo": [0.0, 0.0], "hi": [0.25, 1.0], "cells": cells}
        bnd = {"x_lo": {"type": "periodic"}, "x_hi": {"type": "periodic"},
               "y_lo": {"type": "no_slip"}, "y_hi": {"type": "no_slip"}}
        grav = [G_x, 0.0]
    return make_case(domain=dom, materials=mats, boundaries=bnd, physics={"gravity": grav},
                     initial={"background": "lo", "regions": regions},
                     time={"end": end if end is not None else 40 * dt, "dt_max": dt, "dt_init": dt, "cfl": 0.5})


def test_plane_poiseuille_nu1_at_1000x_explicit_dt():
    """nu = 1 m^2/s, dt = 1000 x the explicit limit h^2/(4 nu): stable, steady to 1e-8.

    The steady state equals the exact solution of the discrete equations (second-order wall:
    u_j = G/(2 nu) (y_j (H - y_j) + h^2/4)), and the error against the analytic profile is
    (h/H)^2 relative, i.e. second order.
    """
    errs = []
    for n in (16, 32):
        h = 1.0 / n
        dt = 1000 * h * h / 4.0
        case = _channel_case([8, n], nu_lo=1.0, dt=dt)
        model, geom, s, infos = simulate(case)
        assert all(bool(i.finite) for i in infos)
        assert min(float(i.visc_cfl) for i in infos) > 500  # far beyond the explicit limit
        y = model.grid.centers(1)
        u = np.asarray(s.u[0])[:-1]
        exact_discrete = 1e-3 / 2.0 * (y * (1 - y) + h * h / 4)
        assert np.abs(u - exact_discrete[None]).max() / exact_discrete.max() < 1e-8
        assert np.abs(np.asarray(s.u[1])).max() < 1e-12
        analytic = 1e-3 / 2.0 * y * (1 - y)
        errs.append(np.abs(u - analytic[None]).max() / analytic.max())
    order = np.log2(errs[0] / errs[1])
    assert 1.9 < order < 2.1


def test_two_layer_poiseuille_viscosity_ratio_1e5():
    """Bottom layer nu = 1, top layer nu = 1e-5 (ratio 1e5), interface at y = 0.5 on a face.

    The weak top layer sees the stiff one as a wall; the wall-adjacent half cell gives the
    scheme's known second-order error (h / W)^2 relative with W = 0.5 the layer depth
    (0.0156 at 16 cells, 0.0039 at 32), which is what the bounds below check.
    """
    a, H, f = 0.5, 1.0, 1e-12  # tiny forcing: the CFL step (then dt_max = 1e6 s) exceeds the diffusion time
    mu1, mu2 = 1000.0 * 1.0, 1000.0 * 1e-5
    rho_f = 1000.0 * f
    # tau = -rho f y + C; u1 = (-rho f y^2/2 + C y)/mu1; u2 = (-rho f y^2/2 + C y + D)/mu2, u2(H) = 0
    # continuity at a fixes C
    Dc = lambda C: rho_f * H * H / 2 - C * H
    C = (rho_f * a * a / 2 * (1 / mu1 - 1 / mu2) + (rho_f * H * H / 2) / mu2) / (a / mu1 - a / mu2 + H / mu2)
    def analytic(y):
        return np.where(y < a, (-rho_f * y * y / 2 + C * y) / mu1, (-rho_f * y * y / 2 + C * y + Dc(C)) / mu2)
    errs = []
    for n in (16, 32):
        case = _channel_case([8, n], nu_lo=1.0, nu_hi=1e-5, interface=a, G_x=f, dt=1e6, end=3.0e7)
        model, geom, s, infos = simulate(case)
        y = model.grid.centers(1)
        u = np.asarray(s.u[0])[0]
        ua = analytic(y)
        errs.append(np.abs(u - ua).max() / np.abs(ua).max())
        assert all(bool(i.v_ok) and bool(i.p_ok) for i in infos)
    assert errs[0] < 1.05 * (2 / 16) ** 2 and errs[1] < 1.05 * (2 / 32) ** 2
    assert np.log2(errs[0] / errs[1]) > 1.8


def test_hagen_poiseuille_axisymmetric():
    """Pipe flow u_z = G/(4 nu) (R^2 - r^2) on the (r, z) grid; second order in h."""
    errs = []
    for n in (16, 32):
        h = 1.0 / n
        case = _channel_case([n, 8], nu_lo=1.0, axisym=True, dt=1000 * h * h / 4.0)
        model, geom, s, infos = simulate(case)
        r = model.grid.centers(0)
        u = np.asarray(s.u[1])[:, 0]
        exact = 1e-3 / 4.0 * (1 - r * r)
        errs.append(np.abs(u - exact).max() / exact.max())
        assert np.abs(np.asarray(s.u[0])).max() < 1e-12
    assert errs[1] < 2e-3
    assert np.log2(errs[0] / errs[1]) > 1.8


def test_hagen_poiseuille_past_an_embedded_pipe_wall():
    """Axisymmetric pipe flow, periodic along z, the pipe wall an embedded solid at
    R = 0.5 + 0.37 h (inside a cell): the flow rate converges to pi G R^4 / (8 nu) at second
    order, +0.71 % and +0.19 % at 16 and 32 cells per metre. Before 2026-12-22 this case gave
    NaN from the start: with gravity along the periodic axis the initial pressure's divergence
    was round-off (6e-22 under jit) that the singular pressure system could not take up, and
    CG chasing it broke down; the solve now has the projection's round-off floor."""
    errs = []
    for n in (16, 32):
        h = 1.0 / n
        R = 0.5 + 0.37 * h
        mats = {"lo": {"density": 1000.0, "viscosity": {"model": "newtonian", "nu": 1.0}}}
        case = make_case(domain={"mode": "axisymmetric", "lo": [0.0, 0.0], "hi": [1.0, 0.25], "cells": [n, 8]},
                         materials=mats, boundaries={"x_lo": {"type": "axis"}, "y_lo": {"type": "periodic"},
                                                     "y_hi": {"type": "periodic"}},
                         physics={"gravity": [0.0, 1e-3]}, initial={"background": "lo", "regions": []},
                         solids=[{"shape": "box", "lo": [R, 0.0], "hi": [1.0, 0.25]}],
                         time={"end": 3.0, "dt_max": 0.05, "dt_init": 0.05, "cfl": 0.5})
        model, geom, s, infos = simulate(case)
        assert all(bool(i.finite) and bool(i.v_ok) for i in infos)
        r = model.grid.centers(0)
        q = np.sum(np.asarray(s.u[1])[:, 0] * np.asarray(geom.face_frac[1])[:, 0] * r * h)  # per radian
        errs.append(q / (1e-3 * R ** 4 / 16.0) - 1.0)
    print("embedded pipe wall flow-rate errors", errs)
    assert 0 < errs[1] < 0.005 and np.log2(errs[0] / errs[1]) > 1.7, errs


def test_taylor_green_decay_second_order():
    """u = sin x cos y e^{-2 nu t} on a periodic [0, 2 pi]^2; dt ~ h^2 so the error is spatial."""
    errs = []
    nu, T = 0.05, 0.5
    for n in (16, 32):
        h = 2 * np.pi / n
        dt = 0.4 * h * h
        case = make_case(
            domain={"mode": "planar", "lo": [0.0, 0.0], "hi": [2 * np.pi, 2 * np.pi], "cells": [n, n]},
            materials={"fluid": {"density": 1.0, "viscosity": {"model": "newtonian", "nu": nu}},
                       "other": {"density": 1.0, "viscosity": {"model": "newtonian", "nu": nu}}},
            initial={"background": "fluid", "regions": []},
            boundaries={s: {"type": "periodic"} for s in ("x_lo", "x_hi", "y_lo", "y_hi")},
            physics={"gravity": [0.0, 0.0]},
            time={"end": T, "dt_max": dt, "dt_init": dt, "cfl": 0.9},
        )
        from slidewave.runner import build
        import jax, jax.numpy as jnp
        model, geom, s0, _ = build(case)
        g = model.grid
        xf, yf = g.face_mesh(0)
        u0 = np.sin(xf) * np.cos(yf)
        xg, yg = g.face_mesh(1)
        v0 = -np.cos(xg) * np.sin(yg)
        s = s0._replace(u=(jnp.asarray(u0), jnp.asarray(v0)))
        step = jax.jit(model.step)
        while float(s.t) < T * (1 - 1e-12):
            s, info = step(s, geom, jnp.asarray(T))
        decay = np.exp(-2 * nu * T)
        err = np.abs(np.asarray(s.u[0]) - u0 * decay).max()
        errs.append(err)
    order = np.log2(errs[0] / errs[1])
    assert order > 1.8, (errs, order)


@pytest.mark.parametrize("gravity_density", ["momentum", "layered"])
def test_standing_wave_keeps_the_linear_period_and_amplitude(gravity_density):
    """The first sloshing mode of a tank (1 m long, water 0.25 m deep, air 0.25 m above, free-slip
    walls, open top), started from rest with the surface h + A cos(pi x / L), A = 5 mm (A k =
    0.016, linear): its period is that of two-layer linear theory,
    omega^2 = g k (rho_w - rho_a) / (rho_w coth(k h) + rho_a coth(k h_a)), T = 1.3990 s, and
    its amplitude stays (water's viscous decay 2 nu k^2 = 2e-5 1/s is nothing over 4.5 s).
    Measured (the mode-1 Fourier amplitude of the column depths, zero crossings): T +0.25 % at
    32 x 16 and -0.20 % at 64 x 32; half-cycle peaks 1.000 ... 1.009 and 1.002 ... 1.012 of A.
    With ``physics.gravity_density = "momentum"`` (everywhere the default until 2026-12-25; now
    only in granular cases and with tilted gravity) the air at the surface runs at
    0.4 m/s within 0.1 s and up to 1.2 m/s (the wave's own orbital speed A omega is 0.022 m/s):
    printed, not asserted. It starts in the first step (5.3 m/s^2 on the face beside a cell
    holding a 0.008 sliver of water, whose weight the cell pressure puts at its centre) and sets
    the time step at 64 x 32 (597 steps for 450 at dt_max). With "layered" (each cell's contents
    stacked by density along g for the faces' weight) the air stays at 0.045 m/s (64 x 32:
    0.063), the period is +0.10 % (32 x 16) and -0.002 % (64 x 32) and the peaks 0.998 ... 1.000
    of A (momentum's grow to 1.009). "auto", the default, resolves to "layered" here
    (``test_check_names_the_gravity_density_in_use``)."""
    L, H, h, A = 1.0, 0.5, 0.25, 0.005
    xs = np.linspace(0.0, L, 201)
    surface = [[float(x), float(h + A * np.cos(np.pi * x / L))] for x in xs[::-1]]
    case = make_case(
        initial={"background": "air",
                 "regions": [{"component": "water", "shape": "polygon", "points": [[0.0, 0.0], [L, 0.0]] + surface}]},
        boundaries={"x_lo": {"type": "free_slip"}, "x_hi": {"type": "free_slip"}, "y_lo": {"type": "free_slip"},
                    "y_hi": {"type": "open"}},
        physics={"gravity_density": gravity_density},
        time={"end": 4.5, "cfl": 0.5, "dt_max": 0.01, "dt_init": 0.01})
    model, geom, s, _ = build(case)
    step = jax.jit(model.step)
    g = model.grid
    cosk = np.cos(np.pi * g.centers(0) / L)
    V = g.cell_volume * g.full_volume_factor
    vol0 = float((np.asarray(s.alpha)[-1] * V).sum())

    def mode1(s):
        col = np.asarray(s.alpha)[-1].sum(axis=1) * g.dx[1]
        return 2.0 * np.mean((col - col.mean()) * cosk)

    t, eta, umax = [0.0], [mode1(s)], [0.0]
    while float(s.t) < 4.5 * (1 - 1e-12):
        s, _ = step(s, geom, jnp.asarray(4.5))
        t.append(float(s.t))
        eta.append(mode1(s))
        umax.append(max(float(np.abs(np.asarray(x)).max()) for x in s.u))
    t, eta = np.asarray(t), np.asarray(eta)
    k = np.pi / L
    omega = np.sqrt(G * k * (1000.0 - 1.0) / (1000.0 / np.tanh(k * h) + 1.0 / np.tanh(k * (H - h))))
    zc = np.array([t[i] - eta[i] * (t[i + 1] - t[i]) / (eta[i + 1] - eta[i])
                   for i in range(len(t) - 1) if eta[i] * eta[i + 1] < 0])
    period = 2.0 * np.mean(np.diff(zc))
    peaks = np.array([np.abs(eta[(t > a) & (t < b)]).max() for a, b in zip(zc[:-1], zc[1:])]) / eta[0]
    vol = float((np.asarray(s.alpha)[-1] * V).sum())
    print(f"standing wave, {gravity_density}: T {period:.4f} s against {2 * np.pi / omega:.4f} ({period * omega / (2 * np.pi) - 1:+.4f}), "
          f"{len(zc)} crossings, half-cycle peaks / A {np.round(peaks, 4)}, spurious air current up to "
          f"{max(umax):.2f} m/s (wave A omega {A * omega:.3f})")
    assert abs(eta[0] / A - 1) < 0.01  # the polygon's surface, area-exact in the cells
    assert len(zc) >= 6
    assert abs(period * omega / (2 * np.pi) - 1) < 0.005
    assert peaks.min() > 0.99 and peaks.max() < 1.02
    assert abs(vol / vol0 - 1) < 1e-12
    if gravity_density == "layered":
        assert abs(period * omega / (2 * np.pi) - 1) < 0.002
        assert max(umax) < 0.1  # the air moves with the wave, not 50 times faster


def test_water_at_rest_over_a_30_degree_ramp_cut_cells():
    """Embedded 30 degree ramp (cut cells, no staircase): still water stays still."""
    ramp = [[0.0, 0.0], [0.8, 0.0], [0.8, 0.8 * np.tan(np.radians(30.0))]]
    case = make_case(
        initial={"background": "air", "regions": [{"component": "water", "shape": "below", "level": 0.3}]},
        solids=[{"shape": "polygon", "points": ramp}],
        boundaries={"y_hi": {"type": "open"}},
        time={"end": 0.2, "dt_max": 0.02, "dt_init": 0.02},
    )
    model, geom, s, infos = simulate(case)
    ff = np.asarray(geom.face_frac[0])
    assert ((ff > 0) & (ff < 1)).sum() > 10  # cut faces along the ramp, not a staircase
    umax = max(float(np.abs(np.asarray(x)).max()) for x in s.u)
    assert umax < 1e-6
    v0, v1 = np.asarray(model.volumes(model.initial_state(s.alpha).alpha, geom)), np.asarray(model.volumes(s.alpha, geom))
    assert abs(v1[1] - v0[1]) / v0[1] < 1e-12


def test_periodic_flow_over_a_cut_cell_bump_conserves_volume():
    """Water driven along a periodic channel (gravity tilted by 0.5 m/s^2) over an embedded
    half-disk: each component's volume to round-off and the two seam faces of the periodic axis
    equal. The seam faces took densities from their own side only (edge-padded means, and in the
    projection the advected density on the first face but the cell mean on the last), so their
    velocities drifted apart by 1.8e-7 m/s and the water volume by 6.3e-9 in 0.5 s (0.4 x 0.1 m,
    64 x 16); the VOF, which takes the first face for both, lost its balance with the projection."""
    case = make_case(
        initial={"background": "air", "regions": [{"component": "water", "shape": "below", "level": 0.25}]},
        solids=[{"shape": "sphere", "center": [0.5, 0.0], "radius": 0.12}],
        boundaries={"x_lo": {"type": "periodic"}, "x_hi": {"type": "periodic"}, "y_hi": {"type": "open"}},
        physics={"gravity": [0.5, -9.8]},
        time={"end": 0.5, "dt_max": 0.01, "dt_init": 1e-3},
    )
    model, geom, s, infos = simulate(case)
    v0 = np.asarray(model.volumes(model.initial_state(build(case)[2].alpha).alpha, geom))
    v1 = np.asarray(model.volumes(s.alpha, geom))
    u0 = np.asarray(s.u[0])
    assert float(np.abs(u0).max()) > 0.05  # it flows
    assert np.array_equal(u0[0], u0[-1])
    assert np.all(np.abs(v1 - v0) / v0 < 1e-12), (v1 - v0) / v0


def test_slide_into_water_over_cut_cells_stays_bounded_and_leaves_no_air():
    """A sand block slides down a 35 deg cut-cell ramp into water (96x32, 0.6 s; open fractions
    down to 0.007). Every fraction stays in [0, 1] at every step, each volume is kept to
    round-off, and the cut cells under the slide hold no air. Before the cut-cell
    corrections of ``numerics.vof``, the fractions reached -0.0015 and 1.097 and 7 cut cells kept
    1.1e-5 m^2 of air (0.22 % of the slide) at 0.6 s. The block starts 0.1 m further down the
    ramp than in the case file, so that its front is well into the water by 0.6 s (0.3875 m;
    the water line is at 0.33 m). History of the front at 0.6 s, the case file's block / this
    one: 0.325 m / - until the ramp took the no-slip of every velocity component
    (2026-12-22, ``grid.embedded.wall_shear_cells``), then 0.25 / 0.35 m, with the toe's cut
    cell (open 0.26) still 0.086 air at 0.6 s, so that this check left out the two cells behind
    the front for a day; since the cut cells' granular strain rate sees the ramp
    (``kinematics.embedded_wall_gradient``, the same day) 0.3375 / 0.3875 m and no cut cell
    holds trapped air, so the check is whole again."""
    from slidewave.io.case import load_case
    from pathlib import Path
    case = load_case(Path(__file__).parent / "cases" / "slide_into_water.toml",
                     ["domain.cells=[96,32]", "time.end=0.6",
                      "initial.regions.1.points=[[0.12,0.266],[0.24,0.182],[0.24,0.222],[0.12,0.306]]"])
    model, geom, s, _ = build(case)
    step = jax.jit(model.step)
    o = np.asarray(geom.open_frac)
    V = model.grid.cell_volume * o
    v0 = (np.asarray(s.alpha) * V).sum(axis=(1, 2))
    lo, hi = 0.0, 1.0
    while float(s.t) < 0.6 * (1 - 1e-12):
        s, _ = step(s, geom, jnp.asarray(0.6))
        a = np.asarray(s.alpha)
        lo, hi = min(lo, a.min()), max(hi, a.max())
    assert lo >= -1e-12 and hi <= 1 + 1e-12, (lo, hi)
    a = np.asarray(s.alpha)
    v1 = (a * V).sum(axis=(1, 2))
    assert np.all(np.abs(v1 - v0) / v0 < 1e-11), (v1 - v0) / v0
    front = int(np.max(np.where((a[1] > 0.5).any(axis=1))[0]))
    assert front * model.grid.dx[0] > 0.33  # it slid (from 0.24 m) into the water
    # air in a cut cell whose open neighbour above holds (almost) none: trapped under the slide
    air = np.clip(1 - a.sum(0), 0, None)
    above = np.ones_like(air)
    above[:, :-1] = air[:, 1:]
    trapped = (o > 0) & (o < 1) & (air > 1e-6) & (above < 1e-3)
    assert (air * V)[trapped].sum() < 2e-4 * v0[1], ((air * V)[trapped].sum(), int(trapped.sum()))


@pytest.mark.parametrize("inflow_pressure", ["total", "static"])
def test_column_draining_through_open_ends_reaches_torricelli_speed(inflow_pressure):
    """Water in a free-slip tube (0.2 m tall) open at both ends falls from rest (the bottom's
    atmosphere at p = 0, ``static_pressure = "zero"``: by default it is the background, water,
    at rest, and the column would stay put). With the
    atmosphere's total pressure at the top (inflow) and its static pressure at the bottom
    (outflow) the plug obeys dw/dt = g - w^2 / (2 H): w = W tanh(g t / W), W = sqrt(2 g H)
    (Torricelli), 1.9809 m/s. With a static p = 0 on the inflow too nothing resists: free fall,
    w = g t."""
    case = make_case(
        domain={"mode": "planar", "lo": [0.0, 0.0], "hi": [0.05, 0.2], "cells": [4, 16]},
        initial={"background": "water", "regions": []},
        boundaries={"x_lo": {"type": "free_slip"}, "x_hi": {"type": "free_slip"},
                    "y_lo": {"type": "open", "static_pressure": "zero"},
                    "y_hi": {"type": "open", "inflow_pressure": inflow_pressure}},
        time={"end": 1.0, "dt_max": 0.005, "dt_init": 0.005})
    model, geom, s, infos = simulate(case)
    v = -np.asarray(s.u[1])
    assert np.ptp(v) < 1e-9  # a plug
    if inflow_pressure == "total":
        W = np.sqrt(2 * G * 0.2)
        assert abs(v.mean() / (W * np.tanh(G * 1.0 / W)) - 1) < 1e-3, v.mean()
    else:
        assert abs(v.mean() - G * 1.0) < 1e-9, v.mean()


def test_atmosphere_pressure_is_the_backgrounds_weight():
    """``atmosphere_pressure`` on its own: rho0 g . (x - x_top) on open sides' face centres, 0 at
    the domain's highest point, nothing along periodic axes, None where it is 0 everywhere."""
    from slidewave.grid.mac import Grid
    from slidewave.models.two_component import atmosphere_pressure

    grid = Grid((4, 5), (0.0, 0.0), (1.0, 0.5))
    walls_open = (("no_slip", "open"), ("no_slip", "open"))
    atm = atmosphere_pressure(grid, walls_open, (0.0, -10.0), 2.0)
    assert atm[1] == (None, None) and atm[0][0] is None  # the open top is at the highest point
    np.testing.assert_allclose(atm[0][1], 2.0 * 10.0 * (0.5 - grid.centers(1)), rtol=1e-15)
    # "zero" on that side: none
    assert atmosphere_pressure(grid, walls_open, (0.0, -10.0), 2.0, ((True, False), (True, True)))[0][1] is None
    # tilted gravity: the top's pressure varies along it; periodic along x, it cannot
    tilted = atmosphere_pressure(grid, walls_open, (3.0, -10.0), 2.0)
    np.testing.assert_allclose(tilted[1][1], 2.0 * 3.0 * (grid.centers(0) - 0.0), rtol=1e-15)
    periodic = atmosphere_pressure(grid, (("periodic", "periodic"), ("no_slip", "open")), (3.0, -10.0), 2.0)
    assert periodic == ((None, None), (None, None))


@pytest.mark.parametrize("static_pressure", ["hydrostatic", "zero"])
def test_air_at_rest_beside_an_open_side_stays_at_rest(static_pressure):
    """Water at rest in a tank (0.5 m wide, 0.25 m deep) beside a solid block 0.3125 m high;
    air above, the top and the right side above the block open. Beyond the side the atmosphere
    is the background air at rest: its pressure rho_a g (H - z) on the side (0 on the top) keeps
    everything at rest for 0.5 s, |u| < 1e-6 m/s (measured 0), p hydrostatic to 1e-8. With
    p = 0 all along the side ("zero", the only behaviour until 2026-12-22) the air beside it is
    out of balance by rho_a g (H - z), up to 1.8 Pa, and it runs: 1.75 m/s after 0.5 s."""
    case = make_case(
        initial={"background": "air", "regions": [{"component": "water", "shape": "box", "lo": [0.0, 0.0],
                                                   "hi": [0.5, 0.25]}]},
        solids=[{"shape": "box", "lo": [0.5, 0.0], "hi": [1.0, 0.3125]}],
        boundaries={"y_hi": {"type": "open"}, "x_hi": {"type": "open", "static_pressure": static_pressure}},
        time={"end": 0.5, "dt_max": 0.01, "dt_init": 0.01})
    model, geom, s, infos = simulate(case)
    umax = max(float(np.abs(np.asarray(x)).max()) for x in s.u)
    print(f"open side, {static_pressure}: max|u| {umax:.3e} m/s after 0.5 s")
    if static_pressure == "zero":
        assert umax > 0.5
        return
    assert umax < 1e-6
    z = model.grid.centers(1)[None, :]
    H, level = model.grid.hi[1], 0.25  # on a face: the discrete hydrostatic state is the exact one
    exact = np.where(z > level, 1.0 * G * (H - z), 1.0 * G * (H - level) + 1000.0 * G * (level - z))
    fluid = np.asarray(geom.open_frac) > 0
    err = np.abs(np.asarray(s.p) - exact)[fluid].max()
    assert err < 1e-8 * exact.max(), err


def test_reservoir_empties_over_an_open_side_as_ritter_and_a_free_overfall():
    """Water 0.1 m deep in a 1 m long flume (free-slip bed and back wall) whose end is open to
    the air (128 x 20 cells over 1 x 0.15 m). The end is a free overfall: p is the atmosphere's
    all along it. Shallow-water theory (Ritter) gives the discharge at the critical section,
    q = 8/27 sqrt(g h0^3) = 0.02935 m^2/s, and the depth h = (2 c0 - xi/t)^2 / (9 g) upstream of
    it (xi = x - L, c0 = sqrt(g h0)), until the rarefaction reaches the back wall (t = 1.01 s);
    the brink at the end sits at 0.715 of the critical depth 4/9 h0 (Rouse 1936). Measured (and
    at 256 x 40, the same to 0.1 %): q 1.050 / 1.034 / 1.023 / 1.018 of Ritter's over
    [0.2, 0.4] / [0.4, 0.6] / [0.6, 0.8] / [0.8, 0.9] s, an excess falling as 1 / t (the
    release's non-hydrostatic start); depth at t = 1 s +0.3 / +2.4 / +0.1 % at x = 0.25 / 0.5 /
    0.75 m; brink -0.2 % off 0.715 y_c. With p = 0 along the side (``static_pressure = "zero"``,
    the air's weight out of balance) the water's numbers are the same to 0.1 %, but the air
    running through the side above it took the step count from 390 to 584."""
    L, H, h0 = 1.0, 0.15, 0.1
    case = make_case(
        domain={"mode": "planar", "lo": [0.0, 0.0], "hi": [L, H], "cells": [128, 20]},
        initial={"background": "air", "regions": [{"component": "water", "shape": "box", "lo": [0.0, 0.0],
                                                   "hi": [L, h0]}]},
        boundaries={"x_lo": {"type": "free_slip"}, "y_lo": {"type": "free_slip"}, "y_hi": {"type": "open"},
                    "x_hi": {"type": "open"}},
        time={"end": 1.0, "cfl": 0.5, "dt_max": 5e-3, "dt_init": 1e-4})
    model, geom, s, _ = build(case)
    step = jax.jit(model.step)
    g = model.grid
    V = g.cell_volume * g.full_volume_factor
    t, vol = [0.0], [float((np.asarray(s.alpha)[-1] * V).sum())]
    while float(s.t) < 1.0 * (1 - 1e-12):
        s, _ = step(s, geom, jnp.asarray(1.0))
        t.append(float(s.t))
        vol.append(float((np.asarray(s.alpha)[-1] * V).sum()))
    t, vol = np.asarray(t), np.asarray(vol)
    q_ritter = 8.0 / 27.0 * np.sqrt(G * h0 ** 3)
    windows = ((0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 0.9))
    q = [float(np.subtract(*np.interp(w, t, vol)) / (w[1] - w[0])) / q_ritter for w in windows]
    h = np.asarray(s.alpha)[-1].sum(axis=1) * g.dx[1]
    x = g.centers(0)
    c0 = np.sqrt(G * h0)
    ritter = lambda xx: (2 * c0 - (xx - L) / 1.0) ** 2 / (9 * G)
    depth = [float(np.interp(xx, x, h) / ritter(xx) - 1) for xx in (0.25, 0.5, 0.75)]
    brink = h[-1] / (0.715 * 4.0 / 9.0 * h0) - 1
    print(f"overfall: q / Ritter {np.round(q, 4)}, depth at t = 1 s {np.round(depth, 4)}, brink {brink:+.4f}")
    assert all(a > b for a, b in zip(q, q[1:])) and q[-1] > 1.0  # the excess decays
    assert q[2] < 1.04
    assert max(abs(e) for e in depth) < 0.03
    assert abs(brink) < 0.03


def test_viscous_slide_leaves_through_an_open_side_smoothly():
    """A nu = 1 m^2/s block (1430 kg/m^3, 0.2 x 0.1 m) in air against an open side (64 x 24
    cells over 0.5 x 0.2 m, convective CFL 0.5): the lagged side traction
    (``Model.open_side_traction``) at its stiffest, the slide's viscosity 1e8 times the air's, at
    nu dt / dx^2 of about 75, for 0.9 s. It drains over the side as a creeping flow: the surface falls
    monotonically towards the side (no bulge), the volume leaves at a steady rate (0.2-0.4 s at
    0.958 of the rate over 0.1-0.2 s, measured), the air stays nearly still (max |u| 0.023 m/s).
    With p = 0 all along the side (``static_pressure = "zero"``, the only kind until 2026-12-22;
    measured with the arithmetic traction below) the air ran through the side above the slide at 1.2-1.8 m/s, the surface rose to
    a 6 mm bulge at the side and the outflow stalled (0.5 of the first rate). The traction takes
    the harmonic mean of the two cells' viscosity along the side: with the arithmetic one (until
    2026-12-22) this run blew up at 0.85 s (|u| 10.8 m/s at the slide's surface by the side).
    Beyond about 1 s the air at the block's slumping back face runs at 0.1-0.7 m/s, with and
    without the traction and with either gravity density: not this test's subject."""
    case = make_case(
        domain={"mode": "planar", "lo": [0.0, 0.0], "hi": [0.5, 0.2], "cells": [64, 24]},
        materials={"air": {"density": 1.0, "viscosity": {"model": "newtonian", "nu": 1.48e-5}},
                   "slide": {"density": 1430.0, "viscosity": {"model": "newtonian", "nu": 1.0}}},
        initial={"background": "air", "regions": [{"component": "slide", "shape": "box", "lo": [0.3, 0.0],
                                                   "hi": [0.5, 0.1]}]},
        boundaries={"x_lo": {"type": "free_slip"}, "y_hi": {"type": "open"}, "x_hi": {"type": "open"}},
        time={"end": 0.9, "cfl": 0.5, "dt_max": 5e-3, "dt_init": 1e-4})
    model, geom, s, _ = build(case)
    step = jax.jit(model.step)
    g = model.grid
    V = g.cell_volume * g.full_volume_factor
    t, vol, umax = [0.0], [float((np.asarray(s.alpha)[-1] * V).sum())], [0.0]
    while float(s.t) < 0.9 * (1 - 1e-12):
        s, _ = step(s, geom, jnp.asarray(0.9))
        t.append(float(s.t))
        vol.append(float((np.asarray(s.alpha)[-1] * V).sum()))
        umax.append(max(float(np.abs(np.asarray(x)).max()) for x in s.u))
    t, vol, umax = map(np.asarray, (t, vol, umax))
    h = np.asarray(s.alpha)[-1].sum(axis=1) * g.dx[1]
    at = lambda x: vol[np.searchsorted(t, x - 1e-9)]
    ratio = (at(0.2) - at(0.4)) / (2.0 * (at(0.1) - at(0.2)))
    visc = 1.0 * np.diff(t).mean() / g.dx[0] ** 2
    print(f"slide over an open side: {len(t) - 1} steps, nu dt/dx^2 {visc:.0f}, max|u| {umax.max():.3f} "
          f"(after 0.1 s {umax[t >= 0.1].max():.3f}) m/s, rate ratio {ratio:.3f}, "
          f"h at the side {1e3 * h[-10:].round(4)} mm")
    assert np.isfinite(umax).all() and umax.max() < 0.1
    assert umax[t >= 0.1].max() < 0.05
    assert np.all(np.diff(h[-10:]) <= 0.0)
    assert at(0.4) < at(0.2) < at(0.1) < vol[0]
    assert 0.8 < ratio < 1.1


def test_open_sides_carry_their_normal_velocity_along_the_side():
    """w = A sin(k x), uniform in z, carried along x at U = 1 m/s through a channel periodic in x
    and open at top and bottom (static p = 0 on both, no gravity, nu 1e-10 m^2/s): divergence
    free, so the projection does nothing, and every row of w faces, the two open sides' included,
    is transported by the same momentum advection. w stays uniform in z to the solvers' round-off
    and moves along x. Before 2026-12-22 the open sides' normal velocity was not advected: it stood still
    under the passing wave (rows 0.13 A apart after 10 steps), and a mu(I) layer under an open top
    (examples/incline_bagnold.toml on 40 x 40 cells) grew a travelling wave from it."""
    U, A, k = 1.0, 0.01, 2 * np.pi
    case = make_case(
        domain={"mode": "planar", "lo": [0.0, 0.0], "hi": [1.0, 0.5], "cells": [32, 16]},
        materials={"air": {"density": 1.0, "viscosity": {"model": "newtonian", "nu": 1e-10}},
                   "water": {"density": 1000.0, "viscosity": {"model": "newtonian", "nu": 1e-10}}},
        initial={"background": "water", "regions": []},
        boundaries={"x_lo": {"type": "periodic"}, "x_hi": {"type": "periodic"},
                    "y_lo": {"type": "open", "inflow_pressure": "static"},
                    "y_hi": {"type": "open", "inflow_pressure": "static"}},
        physics={"gravity": [0.0, 0.0]},
        time={"end": 0.15, "dt_max": 0.015, "dt_init": 0.015})
    model, geom, s, comps = build(case)
    g = model.grid
    x = g.centers(0)[:, None] * np.ones(g.face_shape(1))
    s = model.initial_state(s.alpha, u=(jnp.full(g.face_shape(0), U), jnp.asarray(A * np.sin(k * x))))
    step = jax.jit(model.step)
    for _ in range(10):
        s, info = step(s, geom, jnp.asarray(0.15))
    w = np.asarray(s.u[1])
    assert float(s.t) == pytest.approx(0.15, rel=1e-12)
    # round-off of the solves (tol 1e-12) against the flow speed: measured 2.1e-12 U (0 since the
    # open sides take their shear traction)
    assert np.max(np.abs(w - w[:, 8:9])) < 1e-10 * U, np.max(np.abs(w - w[:, 8:9]))
    # carried by U t = 0.15 m: the wave's phase moved by k U t (van Leer flattens its crests a
    # little, so the phase and not the shape)
    shift = np.angle(np.fft.rfft(w[:, 8])[1] / np.fft.rfft(A * np.sin(k * g.centers(0)))[1])
    print(f"open sides: rows equal to {np.max(np.abs(w - w[:, 8:9])):.2e} m/s, phase {-shift:.4f} rad "
          f"against k U t = {k * U * 0.15:.4f}")
    assert abs(-shift / (k * U * 0.15) - 1) < 0.02


# p = 0 at both ends: the water falls through the channel (the default atmosphere, the
# background water at rest below, would hold it)
OPEN_STATIC = {"type": "open", "inflow_pressure": "static", "static_pressure": "zero"}


def _open_channel_case(ends, mode="planar", nu=1e-2, end=2.0):
    """Water (``nu`` m^2/s) between no-slip walls 0.05 m apart (8 x 16 cells over 0.2 m; in
    ``mode`` "axisymmetric" a pipe of that radius), ``ends`` the kind of both ends, falling from
    rest for ``end`` s (viscous time L^2 / nu: 0.25 s at nu 1e-2)."""
    ends = ends if isinstance(ends, dict) else {"type": ends}
    visc = {"model": "newtonian", "nu": nu}
    return make_case(
        domain={"mode": mode, "lo": [0.0, 0.0], "hi": [0.05, 0.2], "cells": [8, 16]},
        materials={"air": {"density": 1.0, "viscosity": visc}, "water": {"density": 1000.0, "viscosity": visc}},
        initial={"background": "water", "regions": []},
        boundaries={"x_lo": {"type": "no_slip" if mode == "planar" else "axis"}, "x_hi": {"type": "no_slip"},
                    "y_lo": ends, "y_hi": ends},
        time={"end": end, "dt_max": 0.005, "dt_init": 0.005})


def _falling_channel(ends, mode="planar"):
    """``_open_channel_case`` run for 2 s: (downward velocity on the w faces, pressure)."""
    model, geom, s, infos = simulate(_open_channel_case(ends, mode))
    return -np.asarray(s.u[1]), np.asarray(s.p)


@pytest.mark.parametrize("mode", ["planar", "axisymmetric"])
def test_channel_flow_leaves_through_open_ends_fully_developed(mode):
    """Gravity-driven flow down a channel (or a pipe) open at both ends (static p = 0) is the
    same channel's periodic, developed (Poiseuille) flow to round-off, and its pressure is 0.
    Measured: 6e-12 / 8e-12 of the speed, |p| < 6e-10 Pa. The open faces are unknowns of the
    viscous solve (their half cells) and the tangential faces beside the side take the developed
    flow's shear from it (``Model.open_side_traction``). History (mid-channel off the periodic
    profile / the ends' faces off mid-channel / largest |p|, planar; pipe):

    - until 2026-12-22, open faces with gravity and the pressure gradient only: 5.1 % / 20.6 % /
      61 Pa; pipe 2.8 % / 26.1 % / 61 Pa;
    - open faces in the viscous solve, no side traction: 0.44 % / 4.2 % / 86 Pa; pipe 1.01 % /
      8.1 % / 143 Pa."""
    w_per, _ = _falling_channel("periodic", mode)
    w, p = _falling_channel(OPEN_STATIC, mode)
    ref = w_per[:, 8]
    mid = np.max(np.abs(w[:, 8] - ref)) / ref.max()
    ends = max(np.max(np.abs(w[:, k] - w[:, 8])) for k in (0, -1)) / w[:, 8].max()
    print(f"open {mode} channel: mid {mid:.2e} off the periodic one, ends {ends:.2e} off mid, "
          f"|p| <= {np.abs(p).max():.2e} Pa")
    assert mid < 1e-9
    assert ends < 1e-9
    assert np.abs(p).max() < 1e-6


def test_open_side_traction_keeps_a_viscous_outflow_stable():
    """The side traction is lagged (explicit). A nu = 1 m^2/s channel (viscous CFL 128 at dt
    5 ms) open at both ends, started from a random divergence-free velocity of 0.1 m/s: it
    settles to the developed flow (0.2 % at the ends after 1 s, measured), not a growing mode;
    the lag relaxes slowly there (end pressure 31 Pa after one step, 11 Pa after 200)."""
    case = _open_channel_case(OPEN_STATIC, nu=1.0, end=1.0)
    model, geom, s, comps = build(case)
    rng = np.random.default_rng(0)
    m = model.unknown_mask(geom)
    s = model.initial_state(s.alpha, u=tuple(m[d] * jnp.asarray(0.1 * rng.standard_normal(m[d].shape))
                                             for d in range(2)))
    s = s._replace(u=model.initial_velocity(s, geom))
    step = jax.jit(model.step)
    p_max = []
    for _ in range(200):
        s, info = step(s, geom, jnp.asarray(1.0))
        p_max.append(float(jnp.abs(s.p).max()))
    w = -np.asarray(s.u[1])
    exact = G * 0.05 ** 2 / 8.0  # developed channel flow's peak, m/s (the discrete one is 0.16 % above)
    ends = np.max(np.abs(w[:, 0] - w[:, 8])) / w[:, 8].max()
    print(f"nu = 1 open channel: peak {w.max():.5f} m/s (exact {exact:.5f}), ends {100 * ends:.2f} % off mid, "
          f"end pressure {p_max[0]:.1f} -> {p_max[-1]:.1f} Pa")
    assert abs(w.max() / exact - 1) < 0.01
    assert ends < 0.01
    assert p_max[-1] < p_max[0] and all(b <= a * (1 + 1e-9) for a, b in zip(p_max[20:], p_max[21:]))


def test_inlet_delivers_its_volume():
    """Water enters through part of the left wall at 0.5 m/s for 0.1 s over 0.1 m: 0.005 m^2."""
    case = make_case(
        boundaries={"x_lo": {"type": "inlet", "component": "water", "velocity": 0.5, "t_start": 0.0,
                             "t_end": 0.1, "range": [0.0, 0.1]},
                    "y_hi": {"type": "open"}},
        time={"end": 0.15, "dt_max": 0.005, "dt_init": 0.005},
    )
    model, geom, s, infos = simulate(case)
    v = np.asarray(model.volumes(s.alpha, geom))
    # the inlet opens for whole steps only: 0.1 s is 20 steps of 5 ms exactly (dt stays 5 ms: CFL)
    assert all(abs(float(i.dt) - 0.005) < 1e-15 for i in infos)
    assert abs(v[1] - 0.5 * 0.1 * 0.1) / (0.5 * 0.1 * 0.1) < 1e-9


def _sliding_layer_case(slide_viscosity, floor, T):
    """A 0.25 m layer of "slide" (density 1430) under air, sliding at 1 m/s in a periodic channel
    (8x16 cells on 0.25 x 0.5 m: dz = H / 8) on the floor boundary ``floor``; dt = 5 ms."""
    return make_case(
        materials={"air": {"density": 1.0, "viscosity": {"model": "newtonian", "nu": 1.48e-5}},
                   "slide": {"density": 1430.0, "viscosity": slide_viscosity}},
        domain={"mode": "planar", "lo": [0.0, 0.0], "hi": [0.25, 0.5], "cells": [8, 16]},
        initial={"background": "air", "regions": [{"component": "slide", "shape": "below", "level": 0.25,
                                                   "velocity": [1.0, 0.0]}]},
        boundaries={"x_lo": {"type": "periodic"}, "x_hi": {"type": "periodic"}, "y_lo": floor, "y_hi": {"type": "open"}},
        time={"end": T, "dt_max": 0.005, "dt_init": 0.005, "cfl": 0.5})


def _layer_speed(case, s):
    """The slide's mean x velocity (m/s); BASE's unused water comes first among the fractions."""
    a = np.asarray(s.alpha[case.component_names.index("slide") - 1])
    u = np.asarray(s.u[0])[:-1]
    return (a * u).sum() / a.sum()


def test_wall_friction_decelerates_a_plug_at_mu_g():
    """A nu = 1 m^2/s layer sliding on a friction floor (mu_wall = 0.317, thesis II.3) in a
    periodic channel: its mean velocity falls at mu_wall g (shear stress = mu_wall x pressure)."""
    mu, T = 0.317, 0.2
    case = _sliding_layer_case({"model": "newtonian", "nu": 1.0}, {"type": "no_slip", "mu_wall": mu}, T)
    model, geom, s, infos = simulate(case)
    U = _layer_speed(case, s)
    expected = 1.0 - mu * G * T
    assert abs(U - expected) / expected < 0.01


def test_coulomb_wall_takes_the_normal_traction():
    """physics.wall_normal_stress: the Coulomb wall multiplies mu_wall by the normal traction
    p_w - 2 eta D_nn ("traction", default) or by p_w alone ("pressure"). On a field that slides
    at 1 m/s and stretches along the floor (D_nn = dw/dz = -s) with p = 0 and eta = 7 Pa s, the
    implicit drag per unit speed of the floor faces differs by exactly mu_wall 2 eta s A; the
    "face_viscosity" law is unchanged by the option."""
    mu, s_rate, eta0 = 0.317, 2.0, 7.0
    drags = {}
    for law in ("coulomb", "face_viscosity"):
        for stress in ("traction", "pressure"):
            case = _sliding_layer_case({"model": "newtonian", "nu": 1.0}, {"type": "no_slip", "mu_wall": mu, "wall_law": law}, 0.1)
            case = case.model_copy(update={"physics": case.physics.model_copy(update={"wall_normal_stress": stress})})
            model, geom, st, _ = build(case)
            g = model.grid
            zf = np.arange(g.shape[1] + 1) * g.dx[1]
            w = -s_rate * np.broadcast_to(zf, g.face_shape(1))
            u = (jnp.ones(g.face_shape(0)), jnp.asarray(w))
            drags[law, stress] = np.asarray(model.wall_drag(u, jnp.zeros(g.shape), st.alpha, jnp.full(g.shape, eta0))[0])
    area = model.grid.dx[0]  # per unit depth (planar): face length along the floor
    diff = drags["coulomb", "traction"] - drags["coulomb", "pressure"]
    # interior floor faces (the two periodic end faces are one face, half on each)
    assert np.allclose(diff[1:-1, 0], mu * 2 * eta0 * s_rate * area, rtol=1e-12)
    assert np.allclose(diff[[0, -1], 0], 0.5 * mu * 2 * eta0 * s_rate * area, rtol=1e-12)
    assert np.all(diff[:, 1:] == 0)
    assert np.array_equal(drags["face_viscosity", "traction"], drags["face_viscosity", "pressure"])


def _granular_plug_case(law, nu_min, T):
    """A granular layer (DP, mu = 0.5, nu_max = 100: a plug, as its shear stays below half its
    strength) on a friction floor mu_wall = 0.05 with the given wall law."""
    visc = {"model": "drucker_prager", "mu": 0.5, "nu_min": nu_min, "nu_max": 100.0}
    return _sliding_layer_case(visc, {"type": "no_slip", "mu_wall": 0.05, "wall_law": law}, T)


def test_face_viscosity_wall_law_is_coulomb_until_nu_min_binds():
    """wall_law = "face_viscosity" (the thesis' wall face viscosity from mu_wall, truncated to the
    material's [nu_min, nu_max]). With a negligible nu_min it is the Coulomb law: the plug slows
    at mu_wall g (both laws to 1e-6 of each other, 1 % of the analytic speed). With nu_min =
    0.01 m^2/s the floor binds, whatever mu_wall: each step the layer's x momentum falls by
    the wall shear 2 rho nu_min u_1 / dz times the floor area and dt, u_1 the new speed of the
    wall-adjacent faces (1e-9 of the change; 9e-13 measured); the mean speed then decays nearly as
    exp(-2 nu_min t / (dz H)) (0.607 against 0.599 at 0.2 s: the top cells, at p ~ 0, are at
    nu_min too and lag the plug)."""
    T, H, dz, mu, rho = 0.2, 0.25, 0.5 / 16, 0.05, 1430.0
    cases = [_granular_plug_case(law, 1e-6, T) for law in ("coulomb", "face_viscosity")]
    coulomb, face = (_layer_speed(c, simulate(c)[2]) for c in cases)
    assert abs(coulomb - (1.0 - mu * G * T)) / (1.0 - mu * G * T) < 0.01
    assert abs(face - coulomb) < 1e-6
    case = _granular_plug_case("face_viscosity", 0.01, T)
    model, geom, s, _ = build(case)
    step = jax.jit(model.step)
    dx = 0.25 / 8
    momentum = lambda st: float(np.sum(np.asarray(model.density(st.alpha)) * np.asarray(st.u[0])[:-1]) * dx * dz)
    errs = []
    while float(s.t) < T * (1 - 1e-12):
        new, _ = step(s, geom, jnp.asarray(T))
        shear = 2 * rho * 0.01 / dz * float(np.sum(np.asarray(new.u[0])[:-1, 0])) * dx
        errs.append(abs(momentum(s) - momentum(new) - float(new.t - s.t) * shear) / (momentum(s) - momentum(new)))
        s = new
    assert len(errs) == 40 and max(errs) < 1e-9, max(errs)
    assert abs(_layer_speed(case, s) - np.exp(-2 * 0.01 * T / (dz * H))) < 0.02


def _embedded_channel(cells, hi_y, solids):
    """Channel periodic in x, nu = 1, body force 1e-3 m/s^2 along x, steady after 60 steps."""
    mats = {"lo": {"density": 1000.0, "viscosity": {"model": "newtonian", "nu": 1.0}}}
    dom = {"mode": "planar", "lo": [0.0, 0.0], "hi": [0.25, hi_y], "cells": cells}
    bnd = {"x_lo": {"type": "periodic"}, "x_hi": {"type": "periodic"},
           "y_lo": {"type": "no_slip"}, "y_hi": {"type": "no_slip"}}
    return make_case(domain=dom, materials=mats, boundaries=bnd, physics={"gravity": [1e-3, 0.0]},
                     initial={"background": "lo", "regions": []}, solids=solids,
                     time={"end": 3.0, "dt_max": 0.05, "dt_init": 0.05, "cfl": 0.5})


def _inclined_channel(n, slope, offset=0.2137, height=0.5):
    """Channel between two parallel cut-cell walls at slope ``slope`` (rise per run), doubly
    periodic on [0, 2] x [0, 1] (n cells per metre), nu = 1, a body force of 1e-3 m/s^2 along
    the channel; ``height``: its vertical width. Returns (case, G W^3 / (12 nu), the width W)."""
    th = np.arctan(slope)
    solids = []
    for j in range(-3, 3):  # the solid bands between the channel's copies, y - slope x in (offset + height, offset + 1) + j
        lo, hi = offset + height + j, offset + 1.0 + j
        pts = [[-0.5, -0.5 * slope + lo], [2.5, 2.5 * slope + lo], [2.5, 2.5 * slope + hi], [-0.5, -0.5 * slope + hi]]
        if max(p[1] for p in pts) > 0.0 and min(p[1] for p in pts) < 1.0:
            solids.append({"shape": "polygon", "points": pts})
    mats = {"fluid": {"density": 1000.0, "viscosity": {"model": "newtonian", "nu": 1.0}}}
    case = make_case(domain={"mode": "planar", "lo": [0.0, 0.0], "hi": [2.0, 1.0], "cells": [2 * n, n]},
                     materials=mats, boundaries={s: {"type": "periodic"} for s in ("x_lo", "x_hi", "y_lo", "y_hi")},
                     physics={"gravity": [1e-3 * np.cos(th), 1e-3 * np.sin(th)]},
                     initial={"background": "fluid", "regions": []}, solids=solids,
                     time={"end": 1.0, "dt_max": 0.05, "dt_init": 0.05, "cfl": 0.5})
    w = height * np.cos(th)
    return case, 1e-3 * w ** 3 / 12.0, w


@pytest.mark.parametrize("slope", [0.5, 1.0])
def test_poiseuille_flow_between_oblique_cut_cell_walls(slope):
    """Steady flow between two walls at 26.6 deg (slope 1/2) and 45 deg to the grid, cut cells
    on both: the flow rate through every vertical section is the same (to round-off) and within
    1.5 % of G W^3 / (12 nu) at h = 1/32 (14 and 11 cells across). Measured, h = 1/16, 1/32,
    1/64: 26.6 deg +2.51, +0.44 % (order 2.5), 45 deg -1.33, -1.24 % on the two coarser (along
    45 deg every cut cell has the same shape and the error falls slowly); before the shear
    lengths wrapped at the periodic seams (2026-12-22) +2.8, +0.51, +0.08 % and -1.36, -1.24,
    -0.95 %. Until the walls took
    the no-slip of every velocity component (2026-12-22, ``grid.embedded.wall_shear_cells``) the
    same grids gave +12.3, +5.6, +2.7 % and +19.4, +9.4 % (t = 3 s): first order, a wall at
    angle theta took cos^2 theta of the shear of a flow along it on u_x. The channel approaches
    its steady state slowly, old code and new (not investigated; nu dt / h^2 = 13 at h = 1/16):
    run on to t = 20 s the h = 1/16 channels give +2.53 % and -1.37 %."""
    errs = []
    for n in (16, 32):
        case, q_exact, _ = _inclined_channel(n, slope)
        _, geom, s, infos = simulate(case)
        assert all(bool(i.v_ok) for i in infos)
        q = np.sum(np.asarray(s.u[0]) * np.asarray(geom.face_frac[0]), axis=1) / n  # through each x = const
        assert np.ptp(q) < 1e-9 * q_exact
        errs.append(float(q.mean()) / q_exact - 1.0)
    print("oblique channel flow-rate errors", slope, errs)
    assert abs(errs[1]) < 0.015, errs
    if slope == 0.5:
        assert np.log2(abs(errs[0] / errs[1])) > 1.8, errs


def test_embedded_no_slip_wall_in_the_viscous_operator():
    """No-slip on embedded walls. A solid box whose face lies on a grid line gives exactly the
    channel between domain walls (1e-12; before the embedded wall shear it was 12 % off). A wall
    inside a cell (at 0.37 h above a grid line): the flow rate converges to the analytic
    G H^3 / (12 nu) at second order, +2.75 %, +0.73 %, +0.19 % at 16, 32, 64 cells (wall at
    0.8 h: +2.50 %, +0.70 %, +0.18 %). The shear next to the cut faces spans the distance
    between the centroids of the faces' open parts. With the grid spacing there instead it was
    first order (+11.8 %, +5.9 %, +2.9 %); without the embedded wall shear +42 %, +21 %, +11 %."""
    ref = _embedded_channel([8, 16], 0.5, [])
    _, _, s_ref, _ = simulate(ref)
    emb = _embedded_channel([8, 32], 1.0, [{"shape": "box", "lo": [0.0, 0.5], "hi": [0.25, 1.0]}])
    _, _, s_emb, _ = simulate(emb)
    u_ref = np.asarray(s_ref.u[0])[:-1]
    u_emb = np.asarray(s_emb.u[0])[:-1]
    assert np.abs(u_emb[:, :16] - u_ref).max() < 1e-9 * u_ref.max()
    assert np.abs(u_emb[:, 16:]).max() == 0.0
    errs = []
    for n in (16, 32):
        b = 0.5 + 0.37 / n
        case = _embedded_channel([8, n], 1.0, [{"shape": "box", "lo": [0.0, b], "hi": [0.25, 1.0]}])
        _, geom, s, _ = simulate(case)
        q = np.sum(np.asarray(s.u[0])[0] * np.asarray(geom.face_frac[0])[0]) / n
        errs.append(q / (1e-3 * b ** 3 / 12.0) - 1.0)
    print("embedded wall flow-rate errors", errs)
    assert 0 < errs[1] < 0.01 and 1.7 < np.log2(errs[0] / errs[1]) < 2.3
