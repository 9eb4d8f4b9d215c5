"""Geometric VOF transport (slidewave.numerics.vof.advect_vof): conservation, boundedness,
exact translations, Zalesak's slotted disk (convergence order), axisymmetric and 3D cases,
two components, inflow, cut-cell scaling and the returned fluxes."""
from functools import partial

import numpy as np
import jax
import jax.numpy as jnp
import pytest

import slidewave  # noqa: F401  (float64)
from slidewave.grid.mac import Grid
from slidewave.numerics.vof import advect_vof, vof_cfl


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------
@partial(jax.jit, static_argnames=("grid", "method"))
def _run(alpha, u, dt, grid, nsteps, inflow=None, open_frac=None, face_frac=None, method="myc"):
    """nsteps steps of advect_vof (nsteps traced: one compilation per grid and options)."""
    def body(i, a):
        return advect_vof(a, u, dt, grid, i, inflow, open_frac, face_frac, method=method)[0]
    return jax.lax.fori_loop(0, nsteps, body, alpha)


def run(alpha, u, dt, grid, nsteps, full=False, **kw):
    """Run nsteps; ``full=True`` passes every optional argument (zero inflow, all-open cells
    unless given), so that the tests on one grid share a single compilation."""
    a = jnp.asarray(alpha)
    a = a[None] if a.ndim == grid.ndim else a
    u = tuple(jnp.asarray(x) for x in u)
    if full:
        m = a.shape[0]
        zero = lambda d: jnp.zeros((m,) + tuple(n for k, n in enumerate(grid.shape) if k != d))
        if kw.get("inflow") is None:
            kw["inflow"] = tuple((zero(d), zero(d)) for d in range(grid.ndim))
        if kw.get("open_frac") is None:
            kw["open_frac"] = jnp.ones(grid.shape)
        if kw.get("face_frac") is None:
            kw["face_frac"] = tuple(jnp.ones(grid.face_shape(d)) for d in range(grid.ndim))
    # dt as a strongly typed float64 array: a Python float and a NumPy scalar would compile twice
    return np.asarray(_run(a, u, jnp.asarray(dt, jnp.float64), grid, int(nsteps), **kw))


def fractions(grid, inside, sub=16):
    """Cell fractions of the set inside(*coords) by sub^ndim point sampling per cell."""
    axes = [grid.lo[d] + (np.arange(grid.shape[d] * sub) + 0.5) * grid.dx[d] / sub
            for d in range(grid.ndim)]
    X = np.meshgrid(*axes, indexing="ij")
    ins = inside(*X).astype(float)
    if grid.axisymmetric:  # r-weighted
        w = X[0]
        sh = (grid.shape[0], sub, grid.shape[1], sub)
        return (ins * w).reshape(sh).sum(axis=(1, 3)) / w.reshape(sh).sum(axis=(1, 3))
    sh = sum(((n, sub) for n in grid.shape), ())
    return ins.reshape(sh).mean(axis=tuple(range(1, 2 * grid.ndim, 2)))


def ring_fractions(grid, r1, r2, z1, z2):
    """Exact r-weighted fractions of the ring r1 < r < r2, z1 < z < z2 (axisymmetric grid)."""
    rn, zn = grid.nodes(0), grid.nodes(1)
    lo, hi = rn[:-1], rn[1:]
    fr = (np.clip(r2, lo, hi) ** 2 - np.clip(r1, lo, hi) ** 2) / (hi ** 2 - lo ** 2)
    fz = (np.clip(z2, zn[:-1], zn[1:]) - np.clip(z1, zn[:-1], zn[1:])) / grid.dx[1]
    return fr[:, None] * fz[None, :]


def volume(alpha, grid):
    a = np.asarray(alpha)
    return float((a * grid.cell_volume).sum())


def streamfunction_velocity(grid, psi):
    """Planar 2D face velocities from a node streamfunction: u = dpsi/dy, v = -dpsi/dx, so the
    discrete divergence vanishes to round-off."""
    X, Y = np.meshgrid(grid.nodes(0), grid.nodes(1), indexing="ij")
    p = psi(X, Y)
    return (np.diff(p, axis=1) / grid.dx[1], -np.diff(p, axis=0) / grid.dx[0])


def stokes_velocity(grid, psi):
    """Axisymmetric face velocities from a node Stokes streamfunction (per-radian face volume
    fluxes Q_r = -d_z psi, Q_z = d_r psi), u = Q / A (0 on the axis)."""
    R, Z = np.meshgrid(grid.nodes(0), grid.nodes(1), indexing="ij")
    p = psi(R, Z)
    Qr = -np.diff(p, axis=1)
    Qz = np.diff(p, axis=0)
    Ar = np.broadcast_to(grid.face_area(0), Qr.shape)
    Az = np.broadcast_to(grid.face_area(1), Qz.shape)
    ur = np.where(Ar > 0, Qr / np.where(Ar > 0, Ar, 1.0), 0.0)
    return ur, Qz / Az


def divergence(u, grid):
    div = 0.0
    for d in range(grid.ndim):
        q = np.asarray(u[d]) * grid.face_area(d)
        div = div + np.diff(q, axis=d)
    return div / grid.cell_volume


def check_bounded(a, tol=1e-12):
    assert a.min() >= -tol, a.min()
    assert a.max() <= 1.0 + tol, a.max() - 1.0


# ------------------------------------------------------------------------------------------
# translations
# ------------------------------------------------------------------------------------------
G64 = Grid((64, 64), (0.0, 0.0), (1.0, 1.0))


def test_band_translation_is_exact_for_integer_shifts():
    g = G64
    h = g.dx[0]
    # a band spanning y with edges inside cells, moved 8 cells along x at CFL 0.25
    a0 = fractions(g, lambda x, y: (x > 10.3 * h) & (x < 21.75 * h))
    u = (np.full(g.face_shape(0), 1.0), np.zeros(g.face_shape(1)))
    a = run(a0, u, 0.25 * h, g, 32, full=True)[0]
    ref = np.roll(a0, 8, axis=0)
    assert np.abs(a - ref).max() < 1e-13
    assert abs(volume(a, g) - volume(a0, g)) < 1e-13 * volume(a0, g)


def test_square_diagonal_translation():
    g = G64
    h = g.dx[0]
    a0 = fractions(g, lambda x, y: (np.abs(x - 20 * h) < 6 * h) & (np.abs(y - 20 * h) < 6 * h))
    u = (np.full(g.face_shape(0), 1.0), np.full(g.face_shape(1), 1.0))
    dt = 0.25 * h
    assert float(vof_cfl(u, dt, g)) <= 0.5
    a = run(a0, u, dt, g, 64, full=True)[0]  # 16 cells along the diagonal
    ref = np.roll(np.roll(a0, 16, axis=0), 16, axis=1)
    assert abs(volume(a, g) - volume(a0, g)) < 1e-12 * volume(a0, g)
    check_bounded(a)
    # cells two or more cells inside / outside the square stay exactly full / empty; the
    # errors (from the corners, where the 3x3 normals are not exact) stay at the edges
    inner = np.zeros(g.shape, bool)
    inner[32:40, 32:40] = True
    outer = np.ones(g.shape, bool)
    outer[28:44, 28:44] = False
    assert np.abs(a[inner] - 1.0).max() < 1e-12 and np.abs(a[outer]).max() < 1e-12
    e1 = np.abs(a - ref).sum() * h * h / (4 * 12 * h)
    print(f"square: L1 error / perimeter = {e1 / h:.3e} h")
    assert e1 < 0.25 * h  # L1 error per unit perimeter (rounded corners): a fraction of a cell


def test_circle_diagonal_translation():
    g = G64
    h = g.dx[0]
    R = 8 * h
    a0 = fractions(g, lambda x, y: (x - 20 * h) ** 2 + (y - 20 * h) ** 2 < R ** 2)
    u = (np.full(g.face_shape(0), 1.0), np.full(g.face_shape(1), 1.0))
    a = run(a0, u, 0.25 * h, g, 80, full=True)[0]  # 20 cells along the diagonal
    ref = np.roll(np.roll(a0, 20, axis=0), 20, axis=1)
    assert abs(volume(a, g) - volume(a0, g)) < 1e-12 * volume(a0, g)
    check_bounded(a)
    e1 = np.abs(a - ref).sum() * h * h / (2 * np.pi * R)
    print(f"circle: L1 error / perimeter = {e1 / h:.3e} h")
    assert e1 < 0.05 * h, e1 / h


# ------------------------------------------------------------------------------------------
# Zalesak's slotted disk
# ------------------------------------------------------------------------------------------
R_Z, W_Z, TOP_Z = 0.15, 0.05, 0.85


def _zalesak_inside(x, y):
    disk = (x - 0.5) ** 2 + (y - 0.75) ** 2 <= R_Z ** 2
    slot = (np.abs(x - 0.5) <= 0.5 * W_Z) & (y <= TOP_Z)
    return disk & ~slot


def _zalesak_perimeter():
    w = 0.5 * W_Z
    yb = 0.75 - np.sqrt(R_Z ** 2 - w ** 2)
    return 2 * np.pi * R_Z - 2 * np.arcsin(w / R_Z) * R_Z + 2 * (TOP_Z - yb) + W_Z


def zalesak(n, method="myc"):
    """One revolution of the slotted disk in the unit box; returns (E, a, a0, grid)."""
    g = Grid((n, n), (0.0, 0.0), (1.0, 1.0))
    a0 = fractions(g, _zalesak_inside)
    omega = 2 * np.pi
    u = streamfunction_velocity(g, lambda x, y: -0.5 * omega * ((x - 0.5) ** 2 + (y - 0.5) ** 2))
    assert np.abs(divergence(u, g)).max() < 1e-11 * omega
    nsteps = int(np.ceil(omega * 0.5 * n / 0.35))  # face CFL <= 0.35 everywhere
    dt = 1.0 / nsteps
    assert float(vof_cfl(u, dt, g)) <= 0.36
    a = run(a0, u, dt, g, nsteps, method=method)[0]
    e = np.abs(a - a0).sum() * g.dx[0] * g.dx[1] / _zalesak_perimeter()
    return e, a, a0, g


_ZAL = {}


def _zal(n):
    if n not in _ZAL:
        _ZAL[n] = zalesak(n)
    return _ZAL[n]


@pytest.mark.parametrize("n", [50, 100])
def test_zalesak_conservation_and_bounds(n):
    e, a, a0, g = _zal(n)
    assert abs(volume(a, g) - volume(a0, g)) < 1e-12 * volume(a0, g)
    check_bounded(a)


def test_zalesak_error_falls_with_resolution():
    e50, e100 = _zal(50)[0], _zal(100)[0]
    order = np.log2(e50 / e100)
    print(f"Zalesak E(50) = {e50:.3e}, E(100) = {e100:.3e}, order {order:.2f}")
    assert e100 < 1.5e-3 and e50 < 5e-3
    assert order > 1.2


@pytest.mark.validation
def test_zalesak_order_three_resolutions():
    es = [_zal(n)[0] for n in (50, 100, 200)]
    orders = np.log2(np.asarray(es[:-1]) / np.asarray(es[1:]))
    fit = -np.polyfit(np.log([50, 100, 200]), np.log(es), 1)[0]
    print("Zalesak E:", es, "orders:", orders, "fit:", fit)
    e, a, a0, g = _zal(200)
    assert abs(volume(a, g) - volume(a0, g)) < 1e-12 * volume(a0, g)
    check_bounded(a)
    assert fit > 1.0 and np.all(orders > 1.0)


# ------------------------------------------------------------------------------------------
# axisymmetric
# ------------------------------------------------------------------------------------------
GAX = Grid((32, 64), (0.0, 0.0), (1.0, 2.0), axisymmetric=True)


def test_axisymmetric_cylinder_translating_along_z():
    g = GAX
    h = g.dx[0]
    a0 = ring_fractions(g, 0.0, 0.41, 0.4, 0.8)
    u = (np.zeros(g.face_shape(0)), np.full(g.face_shape(1), 1.0))
    a = run(a0, u, 0.25 * h, g, 48)[0]  # 12 cells up
    assert abs(volume(a, g) - volume(a0, g)) < 1e-12 * volume(a0, g)
    check_bounded(a)
    ref = np.roll(a0, 12, axis=1)
    e1 = (np.abs(a - ref) * g.cell_volume).sum() / volume(a0, g)
    print(f"axisymmetric cylinder: relative L1 error {e1:.3e}")
    assert e1 < 0.02
    # away from the rim (r = 0.41 = 13.1 dr; the caps now at z = 0.775 and 1.175) the side
    # wall and the caps move exactly; the rim errors stay within 3-4 cells of r = 0.41
    far = np.ones(g.shape, bool)
    far[10:17, :] = False
    assert np.abs(a - ref)[far].max() < 1e-12


def test_axisymmetric_radial_flow():
    # u_r = K / r on the r-faces (r_f u_f constant): discretely divergence-free except for the
    # line source in the axis cell, which holds no fluid (u = 0 on the axis face itself)
    g = GAX
    K = 0.2
    rf = g.nodes(0)
    ur = np.broadcast_to(np.where(rf > 0, K / np.where(rf > 0, rf, 1.0), 0.0)[:, None], g.face_shape(0))
    u = (ur.copy(), np.zeros(g.face_shape(1)))
    div = divergence(u, g)
    assert np.abs(div[1:]).max() < 1e-13
    a0 = ring_fractions(g, 0.3, 0.53, 0.8, 1.2)
    dt = 0.3 * g.dx[0] / (K / 0.25)
    assert float(vof_cfl((u[0][8:], u[1][8:]), dt, Grid((24, 64), (0.25, 0.0), (1.0, 2.0), True))) <= 0.5
    nsteps = 60
    a = run(a0, u, dt, g, nsteps)[0]
    assert abs(volume(a, g) - volume(a0, g)) < 1e-12 * volume(a0, g)
    check_bounded(a)
    assert np.all(a[:8] == 0.0)  # nothing reaches the fast cells near the axis
    # exact solution: r^2 -> r^2 + 2 K t
    t = nsteps * dt
    r1, r2 = np.sqrt(0.3 ** 2 + 2 * K * t), np.sqrt(0.53 ** 2 + 2 * K * t)
    ref = ring_fractions(g, r1, r2, 0.8, 1.2)
    e1 = (np.abs(a - ref) * g.cell_volume).sum() / volume(a0, g)
    print(f"axisymmetric radial flow: relative L1 error {e1:.3e}")
    assert e1 < 0.06, e1  # from the four rim corners (the r-faces alone move exactly)
    assert np.abs(a - ref)[:, 27:37].max() < 1e-12


def test_axisymmetric_stagnation_flow_on_the_axis():
    # u_z = C (z - 1), u_r = -C r / 2 from a Stokes streamfunction: a drop on the axis is
    # stretched along it; fluid crosses the cells next to the axis
    g = GAX
    C = 1.0
    u = stokes_velocity(g, lambda r, z: 0.5 * C * r ** 2 * (z - 1.0))
    assert np.abs(divergence(u, g)).max() < 1e-12
    a0 = fractions(g, lambda r, z: r ** 2 + (z - 1.0) ** 2 < 0.3 ** 2)
    dt = 0.3 * g.dx[1] / (C * 1.0)
    assert float(vof_cfl(u, dt, g)) <= 0.5
    a = run(a0, u, dt, g, 40)[0]
    assert abs(volume(a, g) - volume(a0, g)) < 1e-12 * volume(a0, g)
    check_bounded(a)
    assert a[0].max() > 0.99  # the drop still covers the axis


# ------------------------------------------------------------------------------------------
# 3D
# ------------------------------------------------------------------------------------------
G3 = Grid((24, 24, 24), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))


def test_3d_sphere_diagonal_translation():
    g = G3
    h = g.dx[0]
    R = 5 * h
    a0 = fractions(g, lambda x, y, z: (x - 8 * h) ** 2 + (y - 8 * h) ** 2 + (z - 8 * h) ** 2 < R ** 2, sub=8)
    u = tuple(np.full(g.face_shape(d), 1.0) for d in range(3))
    a = run(a0, u, 0.25 * h, g, 32)[0]  # 8 cells along each axis
    assert abs(volume(a, g) - volume(a0, g)) < 1e-12 * volume(a0, g)
    check_bounded(a)
    ref = np.roll(a0, (8, 8, 8), axis=(0, 1, 2))
    e1 = np.abs(a - ref).sum() * h ** 3 / (4 * np.pi * R ** 2)
    print(f"sphere: L1 error / area = {e1 / h:.3e} h")
    assert e1 < 0.05 * h, e1 / h


def test_3d_slab_translation_is_exact():
    g = G3
    h = g.dx[0]
    a0 = fractions(g, lambda x, y, z: (z > 5.4 * h) & (z < 11.2 * h), sub=4)
    u = (np.zeros(g.face_shape(0)), np.zeros(g.face_shape(1)), np.full(g.face_shape(2), 1.0))
    a = run(a0, u, 0.25 * h, g, 24)[0]
    assert np.abs(a - np.roll(a0, 6, axis=2)).max() < 1e-13


# ------------------------------------------------------------------------------------------
# several components, inflow, fluxes, cut cells
# ------------------------------------------------------------------------------------------
def test_two_components_in_rotation():
    g = G64
    water = fractions(g, lambda x, y: (y < 0.45) & (x > 0.15) & (x < 0.85) & (y > 0.15))
    slide = fractions(g, lambda x, y: (y >= 0.45) & (y < 0.6) & (x > 0.3) & (x < 0.6))
    a0 = np.stack([water, slide])
    u = streamfunction_velocity(g, lambda x, y: -np.pi * ((x - 0.5) ** 2 + (y - 0.5) ** 2))
    nsteps = 180  # half a revolution at face CFL <= 0.35
    dt = 0.5 / nsteps
    a = run(a0, u, dt, g, nsteps, full=True)
    for k in range(2):
        assert abs(volume(a[k], g) - volume(a0[k], g)) < 1e-12 * volume(a0[k], g)
        check_bounded(a[k])
    # independent reconstructions overlap where the two components and the background meet
    # (the block corners); the overlap's redistribution takes most of it back (documented in
    # vof.py): measured max(sum - 1) 0.002, no cell above 0.01, excess 3.9e-5 of the volume
    # (0.039 in 2 cells, 6.9e-5 with the neighbours' room only; 0.27 in 6 cells, 7e-4 without)
    excess = a.sum(0) - 1.0
    ex_vol = np.maximum(excess, 0.0).sum() / a0.sum()
    print(f"two components: max(sum - 1) = {excess.max():.3f}, cells > 0.01: "
          f"{(excess > 0.01).sum()}, excess volume / components' volume = {ex_vol:.2e}")
    assert (excess > 0.01).sum() == 0 and ex_vol < 5e-5 and excess.max() < 0.01


def test_two_components_stirred_together_do_not_overlap():
    """A disk of slide straddling a water layer's surface, wound up by the single vortex
    psi = sin^2(pi x) sin^2(pi y) / pi for 500 steps (t = 2.3): the mixed cells of the two
    components are where their independent reconstructions overlap. With the overlap handed on
    through full neighbours to room: max(sum - 1) = 0.0010, no cell above 0.01, excess 8.3e-6
    of the components' volume; to neighbours with room only, 0.026, 6 cells, 7.1e-5; without,
    0.53, 16 cells and 1.0e-3. Each component still keeps its volume to round-off and stays in
    [0, 1]."""
    g = G64
    disk = lambda x, y: (x - 0.5) ** 2 + (y - 0.5) ** 2 < 0.15 ** 2
    slide = fractions(g, disk)
    water = fractions(g, lambda x, y: (y < 0.5) & ~disk(x, y))
    a0 = np.stack([water, slide])
    u = streamfunction_velocity(g, lambda x, y: np.sin(np.pi * x) ** 2 * np.sin(np.pi * y) ** 2 / np.pi)
    dt = 0.3 * g.dx[0] / max(np.abs(x).max() for x in u)
    a = run(a0, u, dt, g, 500, full=True)
    for k in range(2):
        assert abs(volume(a[k], g) - volume(a0[k], g)) < 1e-12 * volume(a0[k], g)
        check_bounded(a[k])
    excess = a.sum(0) - 1.0
    assert excess.max() < 0.005 and (excess > 0.01).sum() == 0
    assert np.maximum(excess, 0.0).sum() / a0.sum() < 2e-5


def _wavy_bed_channel(g, sub=64):
    """A channel periodic in x over the cut-cell bed y = 0.2 + 0.08 sin(2 pi x) (open fractions
    down to 0.0024), with the shear flow psi = (y - bed)(1 - y) that follows the bed: face
    fluxes from the node streamfunction, so the divergence vanishes to round-off whatever the
    fractions. Returns (open_frac, face_frac, u)."""
    n, h = g.shape[0], g.dx[0]
    bed = lambda x: 0.2 + 0.08 * np.sin(2 * np.pi * x)
    of = fractions(g, lambda x, y: y > bed(x), sub=sub)
    xn, yn = g.nodes(0), g.nodes(1)
    xs = g.lo[0] + (np.arange(n * sub) + 0.5) * h / sub
    ffx = np.clip((yn[1:][None, :] - bed(xn)[:, None]) / g.dx[1], 0.0, 1.0)
    ffy = (yn[None, :] > bed(xs)[:, None]).reshape(n, sub, -1).mean(1)
    X, Y = np.meshgrid(xn, yn, indexing="ij")
    p = np.where(Y > bed(X), (Y - bed(X)) * (1.0 - Y), 0.0)
    Q = (np.diff(p, axis=1), -np.diff(p, axis=0))
    u = tuple(np.where(f > 0, q / (g.face_area(d) * np.where(f > 0, f, 1.0)), 0.0)
              for d, (q, f) in enumerate(zip(Q, (ffx, ffy))))
    return of, (ffx, ffy), u


def test_periodic_transport_over_cut_cells_looks_the_same_from_any_seam():
    """Water and a slide disk that straddles the seam x = 0 carried along a periodic channel
    over a wavy cut-cell bed for 150 steps: shifting the whole set-up by 32 cells (the seam now
    mid-channel) gives the same result shifted back, to round-off; each component keeps its
    volume to 1e-13 and stays in [0, 1]. The redistributions that end a step used to run on the
    ghost-extended grid, with the cells across the seam blocked (overlap) or with wrong outer
    ghost layers (cut cells): 0.015 apart."""
    from slidewave.numerics import vof_periodic

    g = G64
    of, ff, u = _wavy_bed_channel(g)
    inside = lambda x, y: ((x - 0.05) ** 2 + (y - 0.55) ** 2 < 0.12 ** 2) | ((x - 1.05) ** 2 + (y - 0.55) ** 2 < 0.12 ** 2)
    slide = fractions(g, inside, sub=64)
    water = fractions(g, lambda x, y: (y < 0.5) & (y > 0.2 + 0.08 * np.sin(2 * np.pi * x)), sub=64)
    a0 = np.stack([np.clip(water - slide, 0.0, 1.0), slide]) / np.where(of > 0, of, 1.0)
    dt = 0.25 * g.dx[0] / max(np.abs(x).max() for x in u)
    V = of * g.cell_volume

    @jax.jit
    def steps(a, u, of, ff):
        body = lambda k, a: vof_periodic.advect(a, u, dt, g, k, (True, False), None, of, ff)[0]
        return jax.lax.fori_loop(0, 150, body, a)

    def cells(x, k):
        return np.roll(x, k, axis=-2)

    def faces(x, k):  # x faces: n unique ones, the last face is the first
        r = np.roll(x[:-1], k, axis=0)
        return np.concatenate([r, r[:1]])

    out = {}
    for k in (0, 32):
        a = steps(jnp.asarray(cells(a0, k)), (jnp.asarray(faces(u[0], k)), jnp.asarray(cells(u[1], k))),
                  jnp.asarray(cells(of, k)), (jnp.asarray(faces(ff[0], k)), jnp.asarray(cells(ff[1], k))))
        out[k] = cells(np.asarray(a), -k)
        for c in range(2):
            assert abs((out[k][c] * V).sum() - (a0[c] * V).sum()) < 1e-13 * (a0[c] * V).sum()
            check_bounded(out[k][c])
    assert np.abs(out[32] - out[0]).max() < 1e-13, np.abs(out[32] - out[0]).max()
    assert np.abs(out[0] - a0).max() > 0.5  # the disk has moved


@pytest.mark.parametrize("periodic", [None, (True, False)], ids=["walls", "periodic_x"])
def test_overlap_redistribution_keeps_each_component_bounded_and_conserved(periodic):
    """The end of a step on random overlapping fractions of three components (sums from 0 to
    1.6) in random cut cells (open fractions 0.05 ... 1, some faces closed): every component
    stays in [0, 1] and keeps its volume to round-off, the returned fluxes reproduce the
    update, and most of the excess is gone: measured 0.089 of it left, either way (the
    neighbours' room alone leaves 0.217)."""
    from slidewave.numerics import vof

    g = Grid((16, 16), (0.0, 0.0), (1.0, 1.0))
    rng = np.random.default_rng(7)
    c = rng.uniform(0.0, 0.55, (3,) + g.shape) * (rng.uniform(size=g.shape) < 0.7)[None]
    c[:, 4:9, 4:9] = rng.uniform(0.3, 0.53, (3, 5, 5))  # a block with sums 0.9 ... 1.6, no room inside
    of = rng.uniform(0.05, 1.0, g.shape)
    ff = tuple(np.where(rng.uniform(size=g.face_shape(d)) < 0.1, 0.0, rng.uniform(0.05, 1.0, g.face_shape(d)))
               for d in range(2))
    if periodic:  # the seam's two faces are one
        ff[0][-1] = ff[0][0]
    A, inv_v, is_open, _ = vof._geometry(g, jnp.asarray(of), tuple(jnp.asarray(f) for f in ff))
    zero = tuple(jnp.zeros((3,) + g.face_shape(d)) for d in range(2))
    out, flux = vof._finish(jnp.asarray(c), zero, A, inv_v[None], is_open, g, vof.CLIP_TOL, periodic)
    out = np.asarray(out)
    V = g.cell_volume * of
    for k in range(3):
        assert out[k].min() >= -1e-12 and out[k].max() <= 1 + 1e-12
        assert abs((out[k] * V).sum() - (c[k] * V).sum()) < 1e-13 * (c[k] * V).sum()
    div = sum(np.diff(np.asarray(flux[d]) * np.asarray(A[d]), axis=d + 1) for d in range(2))
    assert np.abs(out - (c - div / V)).max() < 1e-12
    excess = lambda a: (np.maximum(a.sum(0) - 1.0, 0.0) * V).sum()
    print(f"excess left: {excess(out) / excess(c):.3f}")
    assert excess(out) < 0.15 * excess(c)


def test_periodic_end_of_step_sees_no_seam_in_3d():
    """The redistributions of ``vof.finish_periodic`` on random overlapping fractions of two
    components in random cut cells of a 3D grid periodic in x and y: rolling the input by (5, 3)
    cells rolls the output (the seams are like any other face), volumes are kept to round-off
    and every component stays in [0, 1]."""
    from slidewave.numerics import vof

    g = Grid((12, 8, 8), (0.0, 0.0, 0.0), (1.5, 1.0, 1.0))
    rng = np.random.default_rng(3)
    c = rng.uniform(0.0, 0.8, (2,) + g.shape) * (rng.uniform(size=g.shape) < 0.8)[None]
    of = rng.uniform(0.05, 1.0, g.shape)
    ff = [rng.uniform(0.05, 1.0, g.face_shape(d)) for d in range(3)]
    for d in range(2):  # periodic: the last face is the first
        ff[d][(slice(None),) * d + (-1,)] = ff[d][(slice(None),) * d + (0,)]
    per = (True, True, False)
    zero = tuple(jnp.zeros((2,) + g.face_shape(d)) for d in range(3))

    def finish(c, of, ff):
        return np.asarray(vof.finish_periodic(jnp.asarray(c), zero, g, per, jnp.asarray(of),
                                              tuple(jnp.asarray(f) for f in ff))[0])

    def roll_faces(f, d, k):  # roll the n unique faces along a periodic axis d, then close again
        core = np.roll(np.take(f, range(f.shape[d] - 1), axis=d), k[d], axis=d)
        other = [a for a in range(2) if a != d]
        core = np.roll(core, k[other[0]], axis=other[0])
        return np.concatenate([core, np.take(core, [0], axis=d)], axis=d)

    k = (5, 3)
    out = finish(c, of, ff)
    rolled = finish(np.roll(c, k, axis=(1, 2)), np.roll(of, k, axis=(0, 1)),
                    [roll_faces(ff[0], 0, k), roll_faces(ff[1], 1, k), np.roll(ff[2], k, axis=(0, 1))])
    assert np.abs(np.roll(out, k, axis=(1, 2)) - rolled).max() < 1e-14
    V = of * g.cell_volume
    for m in range(2):
        assert abs((out[m] * V).sum() - (c[m] * V).sum()) < 1e-13 * (c[m] * V).sum()
        check_bounded(out[m])
    assert np.abs(out - c).max() > 0.05  # the overlap was moved


def test_two_complementary_components_keep_their_sum():
    # water below a tilted line, slide above, no background anywhere; a vortex with walls
    # (psi = 0 on the boundary): the two reconstructions are complementary, the sum stays 1
    g = G64
    water = fractions(g, lambda x, y: y < 0.45 + 0.2 * x)
    a0 = np.stack([water, 1.0 - water])
    u = streamfunction_velocity(g, lambda x, y: 0.1 * np.sin(np.pi * x) * np.sin(np.pi * y))
    dt = 0.3 * g.dx[0] / max(np.abs(x).max() for x in u)
    a = run(a0, u, dt, g, 100, full=True)
    assert np.abs(a.sum(0) - 1.0).max() < 1e-12
    for k in range(2):
        assert abs(volume(a[k], g) - volume(a0[k], g)) < 1e-12 * volume(a0[k], g)
        check_bounded(a[k])


def test_inflow_through_the_left_boundary():
    g = G64
    h = g.dx[0]
    u = (np.full(g.face_shape(0), 1.0), np.zeros(g.face_shape(1)))
    below = g.centers(1) < 0.3
    prof = jnp.asarray(np.where(below, 1.0, 0.0)[None])  # fluid enters below y = 0.3
    zero = jnp.zeros((1, g.shape[0]))
    inflow = ((prof, jnp.zeros_like(prof)), (zero, zero))
    nsteps, dt = 40, 0.25 * h
    a = run(np.zeros(g.shape), u, dt, g, nsteps, full=True, inflow=inflow)[0]
    # exactly nsteps * dt * u per unit height where fluid enters, as a sharp front
    assert abs(volume(a, g) - nsteps * dt * below.sum() * h) < 1e-15
    # full behind the front (x < 9 h), empty ahead of it and above; only the cells at the
    # front's upper corner (i = 9, 10; j = 17, 18) are rounded
    ref = np.zeros(g.shape)
    ref[:10, below] = 1.0
    err = np.abs(a - ref)
    err[9:11, 17:19] = 0.0
    assert err.max() < 1e-13


def test_returned_fluxes_reproduce_the_update():
    g = G64
    a0 = fractions(g, lambda x, y: (x - 0.4) ** 2 + (y - 0.55) ** 2 < 0.2 ** 2)[None]
    u = tuple(jnp.asarray(x) for x in
              streamfunction_velocity(g, lambda x, y: 0.3 * np.sin(np.pi * x) * np.sin(np.pi * y)))
    dt = 0.3 * g.dx[0] / max(float(jnp.abs(x).max()) for x in u)
    a1, flux = advect_vof(jnp.asarray(a0), u, dt, g, 1)
    a1 = np.asarray(a1)
    V = g.cell_volume
    cc = (a0 > 0.5).astype(float)
    delta = 0.0
    for d in range(2):
        A = g.face_area(d)
        assert flux[d].shape == (1,) + g.face_shape(d)
        # each face flux within [0, u dt] (same sign as u) and the background's the rest
        f = np.asarray(flux[d])[0]
        ud = np.asarray(u[d]) * dt
        assert np.all(f * np.sign(ud) >= -1e-16) and np.all(np.abs(f) <= np.abs(ud) + 1e-16)
        delta = delta - np.diff(A * f, axis=d) / V + cc[0] * dt * np.diff(A * np.asarray(u[d]), axis=d) / V
    assert np.abs(a1[0] - (a0[0] + delta)).max() < 1e-13


def test_cut_cell_fractions_scale_consistently():
    g = G64
    a0 = fractions(g, lambda x, y: (x - 0.4) ** 2 + (y - 0.6) ** 2 < 0.15 ** 2)
    u = streamfunction_velocity(g, lambda x, y: -np.pi * ((x - 0.5) ** 2 + (y - 0.5) ** 2))
    dt = 0.5 / 180
    ref = run(a0, u, dt, g, 20, full=True)
    # uniform half-open cells and faces: identical transport
    half = jnp.full(g.shape, 0.5)
    ff = tuple(jnp.full(g.face_shape(d), 0.5) for d in range(2))
    a = run(a0, u, dt, g, 20, full=True, open_frac=half, face_frac=ff)
    assert np.abs(a - ref).max() < 1e-13
    # a closed block (no fluid reaches it): alpha is 0 there, the rest is unchanged
    of = np.ones(g.shape)
    of[55:, 55:] = 0.0
    a0c = a0.copy()
    a0c[60, 60] = 0.7  # ignored: closed cells hold nothing
    a = run(a0c, u, dt, g, 20, full=True, open_frac=jnp.asarray(of))
    assert np.all(a[0, 55:, 55:] == 0.0)
    assert np.abs(a - ref).max() < 1e-13


def test_tiny_cut_cells_stay_bounded_and_conserve():
    """A column of cells with open fraction 0.01 but open faces (the small-cell problem of cut
    cells: a step takes in 25 times their volume at |u| dt / dx = 0.25) across a band of fluid
    moving right: each fraction stays in [0, 1], the open volume is kept to round-off, the
    returned fluxes reproduce each update, and the band passes the column as it would without
    it: the volume through the column's upstream face is that of a run without the column within
    0.1 % (measured 0.05 %: the excess of the column's cells also goes back upstream, into room
    the front cell still has). Without ``vof._redistribute`` a column cell reached 5.7."""
    g = G64
    a0 = fractions(g, lambda x, y: (x < 0.3) & (y > 0.2) & (y < 0.8))
    u = (jnp.ones(g.face_shape(0)), jnp.zeros(g.face_shape(1)))
    dt = 0.25 * g.dx[0]
    of = np.ones(g.shape)
    of[20, :] = 0.01
    ff = tuple(jnp.ones(g.face_shape(d)) for d in range(2))
    V = g.cell_volume * of
    a, a_ref = jnp.asarray(a0)[None], jnp.asarray(a0)[None]
    for k in range(20):
        a1, flux = advect_vof(a, u, dt, g, k, None, jnp.asarray(of), ff)
        a_np, a1_np = np.asarray(a)[0], np.asarray(a1)[0]
        assert a1_np.min() >= -1e-12 and a1_np.max() <= 1 + 1e-12, (a1_np.min(), a1_np.max())
        assert abs((a1_np * V).sum() - (a_np * V).sum()) < 1e-12 * (a_np * V).sum()
        cc = (a_np > 0.5).astype(float)
        delta = 0.0
        for d in range(2):
            F = g.face_area(d) * np.asarray(ff[d]) * np.asarray(flux[d])[0]
            Q = g.face_area(d) * np.asarray(ff[d]) * np.asarray(u[d]) * dt
            delta = delta + (-np.diff(F, axis=d) + cc * np.diff(Q, axis=d)) / V
        assert np.abs(a1_np - (a_np + delta)).max() < 1e-12
        a = a1
        a_ref = advect_vof(a_ref, u, dt, g, k)[0]
    up = lambda x: (np.asarray(x)[0, :20] * g.cell_volume).sum()
    total = (np.asarray(a0) * V).sum()
    crossed, crossed_ref = total - up(a), total - up(a_ref)  # through the column's upstream face
    assert crossed > 0.03 and abs(crossed - crossed_ref) < 1e-3 * crossed_ref, (crossed, crossed_ref)


def test_step_parity_alternates_sweep_order():
    g = G64
    a0 = fractions(g, lambda x, y: (x - 0.4) ** 2 + (y - 0.55) ** 2 < 0.2 ** 2)[None]
    u = tuple(jnp.asarray(x) for x in
              streamfunction_velocity(g, lambda x, y: 0.3 * np.sin(np.pi * x) * np.sin(np.pi * y)))
    f = advect_vof
    even = np.asarray(f(jnp.asarray(a0), u, 0.002, g, 0)[0])
    odd = np.asarray(f(jnp.asarray(a0), u, 0.002, g, 1)[0])
    two = np.asarray(f(jnp.asarray(a0), u, 0.002, g, 2)[0])
    assert np.abs(even - odd).max() > 1e-8
    assert np.array_equal(even, two)
