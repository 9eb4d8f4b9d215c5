"""Linear solvers: symmetry of the operators, GMG-PCG against a direct sparse solve."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import slidewave  # noqa: F401  (float64)
from slidewave.grid.mac import Grid
from slidewave.numerics import pressure as P
from slidewave.numerics import stencil as st
from slidewave.numerics import viscous as V
from slidewave.numerics.momentum import face_density

N = (32, 16)


def _dense(apply, shape):
    n = int(np.prod(shape))
    cols = jax.vmap(lambda e: apply(e.reshape(shape)).ravel())(jnp.eye(n))
    return np.asarray(cols).T


@pytest.mark.parametrize("axisym", [False, True])
def test_pressure_gmg_pcg_matches_direct_at_1e6_jump(axisym):
    g = Grid(N, (0.0, 0.0), (1.0, 0.5), axisym)
    sides = (("axis" if axisym else "no_slip", "no_slip"), ("no_slip", "open"))
    X, Y = g.mesh()
    rho = jnp.asarray(np.where((X - 0.5) ** 2 + (Y - 0.25) ** 2 < 0.02, 1e6, 1.0))
    ap = tuple(jnp.ones(g.face_shape(d)) for d in range(2))
    T = P.face_conductance(g, sides, face_density(rho), ap, 1.0)
    solver = P.PressureSolver(g, sides, 1e-12, 300)
    b = jnp.asarray(np.cos(3 * X) * np.sin(5 * Y) * g.cell_volume)
    solid = jnp.zeros(g.shape, bool)
    x, info = jax.jit(solver.solve)(T, solid, b)
    lv = solver.levels(T, solid)
    A = _dense(lambda v: P._apply(lv[0], v), g.shape)
    assert np.allclose(A, A.T, rtol=0, atol=1e-12 * np.abs(A).max())
    xd = np.linalg.solve(A, np.asarray(b).ravel())
    assert bool(info.converged)
    assert int(info.iterations) < 40
    assert np.max(np.abs(np.asarray(x).ravel() - xd)) / np.max(np.abs(xd)) < 1e-7


def test_float32_preconditioner_keeps_float64_accuracy_at_1e6_jump():
    """The V-cycle in float32 inside the float64 CG: same iterations (+-1), same answer."""
    g = Grid(N, (0.0, 0.0), (1.0, 0.5))
    sides = (("no_slip", "no_slip"), ("no_slip", "open"))
    X, Y = g.mesh()
    rho = jnp.asarray(np.where((X - 0.5) ** 2 + (Y - 0.25) ** 2 < 0.02, 1e6, 1.0))
    ap = tuple(jnp.ones(g.face_shape(d)) for d in range(2))
    # dt = 1e-36 puts the conductances (1e-36 ... 1e-42) below float32's normal range: the
    # scaling before the cast must bring them back
    T = P.face_conductance(g, sides, face_density(rho), ap, 1e-36)
    b = jnp.asarray(np.cos(3 * X) * np.sin(5 * Y) * g.cell_volume)
    solid = jnp.zeros(g.shape, bool)
    out = {}
    for pc in ("float32", "float64"):
        solver = P.PressureSolver(g, sides, 1e-12, 300, precond_dtype=pc)
        x, info = jax.jit(solver.solve)(T, solid, b)
        r = b - P._apply(solver.levels(T, solid)[0], x)
        assert bool(info.converged)
        assert float(jnp.linalg.norm(r) / jnp.linalg.norm(b)) < 1e-10
        out[pc] = (np.asarray(x), int(info.iterations))
    assert abs(out["float32"][1] - out["float64"][1]) <= 1
    x32, x64 = out["float32"][0], out["float64"][0]
    assert np.max(np.abs(x32 - x64)) / np.max(np.abs(x64)) < 1e-9


def test_pressure_closed_box_singular_consistent():
    g = Grid(N, (0.0, 0.0), (1.0, 0.5))
    sides = (("no_slip", "no_slip"), ("no_slip", "no_slip"))
    X, Y = g.mesh()
    ap = tuple(jnp.ones(g.face_shape(d)) for d in range(2))
    T = P.face_conductance(g, sides, face_density(jnp.ones(g.shape)), ap, 1.0)
    solver = P.PressureSolver(g, sides, 1e-12, 300)
    b = jnp.asarray(np.cos(np.pi * X) * np.cos(2 * np.pi * Y))  # zero mean
    x, info = jax.jit(solver.solve)(T, jnp.zeros(g.shape, bool), b)
    lv = solver.levels(T, jnp.zeros(g.shape, bool))
    r = b - P._apply(lv[0], x)
    assert bool(info.converged) and float(jnp.abs(jnp.sum(x))) < 1e-9
    assert float(jnp.linalg.norm(r) / jnp.linalg.norm(b)) < 1e-10


@pytest.mark.parametrize("axisym", [False, True])
def test_viscous_operator_spd_and_solves_1e8_contrast(axisym):
    g = Grid(N, (0.0, 0.0), (0.5, 0.25), axisym)
    sides = (("axis" if axisym else "no_slip", "no_slip"), ("no_slip", "free_slip"))
    X, Y = g.mesh()
    slide = (X < 0.2) & (Y < 0.1)
    rho = jnp.asarray(np.where(slide, 1430.0, 1.0))
    eta = jnp.asarray(np.where(slide, 1430.0, 1.5e-5))
    solver = V.ViscousSolver(g, sides, 1e-11, 300)
    mask = []
    for d in range(2):
        m = np.ones(g.face_shape(d))
        m[st.sl(2, d, 0)] = m[st.sl(2, d, -1)] = 0
        mask.append(jnp.asarray(m))
    mask = tuple(mask)
    rf = face_density(rho)
    dt = 1e-3
    lv = solver.levels(rf, eta, dt, mask)
    # assembled operator on the unknowns is symmetric positive definite
    n0 = int(np.prod(g.face_shape(0)))
    shapes = [g.face_shape(0), g.face_shape(1)]

    def flat_apply(v):
        u = (v[:n0].reshape(shapes[0]), v[n0:].reshape(shapes[1]))
        y = solver.op.apply(lv[0], u)
        return jnp.concatenate([y[0].ravel(), y[1].ravel()])

    ntot = n0 + int(np.prod(shapes[1]))
    A = np.asarray(jax.vmap(flat_apply)(jnp.eye(ntot))).T
    asym = np.abs(A - A.T).max() / np.abs(A).max()
    assert asym < 1e-14
    assert np.linalg.eigvalsh(0.5 * (A + A.T)).min() > 0
    rhs = (jnp.zeros(shapes[0]), -9.81 * rf[1] * jnp.asarray(solver.face_volume(1)) * mask[1])
    z = tuple(jnp.zeros(s) for s in shapes)
    u, info = jax.jit(solver.solve)(rf, eta, dt, mask, rhs, z, z)
    ud = np.linalg.solve(A, np.concatenate([np.asarray(r).ravel() for r in rhs]))
    uu = np.concatenate([np.asarray(x).ravel() for x in u])
    assert bool(info.converged) and int(info.iterations) < 30
    assert np.abs(uu - ud).max() / np.abs(ud).max() < 1e-8


def _slide_in_air(inside):
    """A slide (rho 1430 kg/m3, eta 1430 Pa s) where ``inside(X, Y)`` in air (rho 1, eta 1.5e-5)
    on the 0.5 x 0.25 m box, walls fixed: (grid, sides, eta, mask, face density)."""
    g = Grid(N, (0.0, 0.0), (0.5, 0.25))
    sides = (("no_slip", "no_slip"), ("no_slip", "free_slip"))
    slide = inside(*g.mesh())
    rho = jnp.asarray(np.where(slide, 1430.0, 1.0))
    eta = jnp.asarray(np.where(slide, 1430.0, 1.5e-5))
    mask = []
    for d in range(2):
        m = np.ones(g.face_shape(d))
        m[st.sl(2, d, 0)] = m[st.sl(2, d, -1)] = 0
        mask.append(jnp.asarray(m))
    return g, sides, eta, tuple(mask), face_density(rho)


def test_viscous_float32_preconditioner_keeps_float64_accuracy_at_1e8_contrast():
    g, sides, eta, mask, rf = _slide_in_air(lambda X, Y: (X < 0.2) & (Y < 0.1))
    out = {}
    for pc in ("float32", "float64"):
        solver = V.ViscousSolver(g, sides, 1e-11, 300, precond_dtype=pc)
        rhs = (jnp.zeros(g.face_shape(0)), -9.81 * rf[1] * jnp.asarray(solver.face_volume(1)) * mask[1])
        z = tuple(jnp.zeros(g.face_shape(d)) for d in range(2))
        u, info = jax.jit(solver.solve)(rf, eta, 1e-3, mask, rhs, z, z)
        assert bool(info.converged)
        out[pc] = (np.concatenate([np.asarray(x).ravel() for x in u]), int(info.iterations))
    assert abs(out["float32"][1] - out["float64"][1]) <= 1
    assert np.abs(out["float32"][0] - out["float64"][0]).max() / np.abs(out["float64"][0]).max() < 1e-9


def test_pressure_large_coarsest_grid_falls_back_to_smoothing():
    """100x70 stops coarsening at 50x35 (1750 cells > the dense limit): the smoothed coarsest
    level still gives a converging, symmetric preconditioner."""
    from slidewave.numerics.multigrid import DENSE_MAX_UNKNOWNS

    g = Grid((100, 70), (0.0, 0.0), (1.0, 0.7))
    sides = (("no_slip", "no_slip"), ("no_slip", "open"))
    solver = P.PressureSolver(g, sides, 1e-10, 300)
    assert np.prod(np.array(g.shape) // 2 ** (solver.nlev - 1)) > DENSE_MAX_UNKNOWNS
    X, Y = g.mesh()
    rho = jnp.asarray(np.where(Y < 0.3, 1000.0, 1.0))
    ap = tuple(jnp.ones(g.face_shape(d)) for d in range(2))
    T = P.face_conductance(g, sides, face_density(rho), ap, 1.0)
    b = jnp.asarray(np.sin(4 * X) * np.cos(3 * Y))
    solid = jnp.zeros(g.shape, bool)
    x, info = jax.jit(solver.solve)(T, solid, b)
    r = b - solver.ops.apply(solver.levels(T, solid)[0], x)
    assert bool(info.converged) and int(info.iterations) < 100
    assert float(jnp.linalg.norm(r) / jnp.linalg.norm(b)) < 1e-9


def test_wall_edge_viscosity_side_mean():
    """With side_mean the edges on a wall take the arithmetic mean of the two cells beside
    them (a granular cell next to an air cell keeps half its wall shear, not ~2 x air's);
    interior edges stay harmonic; periodic axes have no wall edges."""
    eta = jnp.asarray(np.array([[1.0, 1.0, 1.0], [1e-5, 1e-5, 1e-5]]))  # axis 0: sand | air
    h = V._edge_eta(eta, 0, 1)
    a = V._edge_eta(eta, 0, 1, side_mean=True)
    assert h.shape == a.shape == (3, 4)
    # the edge between the two cells on the wall axis-1 = 0: harmonic ~ 2e-5, mean ~ 0.5
    assert float(h[1, 0]) < 3e-5 and abs(float(a[1, 0]) - 0.5 * (1.0 + 1e-5)) < 1e-12
    assert np.allclose(np.asarray(a[1, 1:-1]), np.asarray(h[1, 1:-1]))  # interior: unchanged
    assert np.allclose(np.asarray(a[0]), 1.0) and np.allclose(np.asarray(a[-1]), 1e-5)  # corners / side
    p = V._edge_eta(eta, 0, 1, periodic=(True, False), side_mean=True)
    assert np.allclose(np.asarray(p[:, 1:-1]), np.asarray(V._edge_eta(eta, 0, 1, periodic=(True, False))[:, 1:-1]))


def test_layered_edge_mean_values():
    """The "layered" shear-edge mean: the arithmetic mean on a flat interface (a layer's top, so
    partly filled surface cells keep their shear), about twice the weak viscosity where only one
    of the four cells is stiff (arithmetic: a quarter of the stiff one), 0 next to a solid."""
    s, a = 1.0, 1e-5
    # axis 0 x axis 1 cells; the interior edge (1, 1) sees cells [0:2, 0:2]
    cases = {
        "uniform": ([[s, s, s], [s, s, s]], s, s),
        "flat top": ([[s, a, a], [s, a, a]], 0.5 * (s + a), 0.5 * (s + a)),
        "one stiff corner": ([[s, a, a], [a, a, a]], None, 0.25 * s + 0.75 * a),
        "diagonal": ([[s, a, a], [a, s, s]], 0.5 * (s + a), 0.5 * (s + a)),
        "solid corner": ([[0.0, s, s], [s, s, s]], 0.0, 0.0),
    }
    for name, (cells, want, arith) in cases.items():
        eta = jnp.asarray(np.array(cells))
        lay = float(V._edge_eta(eta, 0, 1, mean="layered")[1, 1])
        ari = float(V._edge_eta(eta, 0, 1, mean="arithmetic")[1, 1])
        assert ari == pytest.approx(arith, rel=1e-12, abs=1e-300), name
        if want is None:  # two layers (s + a) / 2 and a in series, either way: ~2a
            assert 1.9 * a < lay < 2.1 * a, name
        else:
            assert lay == pytest.approx(want, rel=1e-12, abs=1e-300), name


@pytest.mark.parametrize("mean", ["arithmetic", "layered"])
def test_staircase_surface_edges_and_viscous_conditioning(mean):
    """A slide (eta 1430 Pa s) under a staircase surface in air at dt = 1e-3 s. Arithmetic edge
    means make each convex stair corner's edge stiff while two of its faces lie between air cells:
    those two can move at zero shear on it, a mode held only by air's mass (Jacobi-scaled
    eigenvalue ~ rho_air V / dt over the edge's stiffness). Measured: smallest scaled eigenvalue
    6.8e-4 (arithmetic), 5.4e-2 (layered; harmonic 5.7e-2), multigrid CG 23 and 9 iterations.
    At C4 288x112 at rest the same mode took the final viscous solve from 14 to 183 iterations."""
    g, sides, eta, mask, rf = _slide_in_air(lambda X, Y: Y < 0.15 - 0.3 * X)
    dt = 1e-3
    solver = V.ViscousSolver(g, sides, 1e-9, 500, edge_mean=mean)
    lv = solver.levels(rf, eta, dt, mask)
    shapes = [g.face_shape(0), g.face_shape(1)]
    n0 = int(np.prod(shapes[0]))

    def flat_apply(v):
        y = solver.op.apply(lv[0], (v[:n0].reshape(shapes[0]), v[n0:].reshape(shapes[1])))
        return jnp.concatenate([y[0].ravel(), y[1].ravel()])

    ntot = n0 + int(np.prod(shapes[1]))
    A = np.asarray(jax.vmap(flat_apply)(jnp.eye(ntot))).T
    unknown = np.concatenate([np.asarray(m).ravel() for m in mask]) > 0
    A = A[np.ix_(unknown, unknown)]
    dinv = 1.0 / np.sqrt(np.diag(A))
    lam_min = np.linalg.eigvalsh(dinv[:, None] * A * dinv[None, :])[0]
    rhs = (jnp.zeros(shapes[0]), -9.81 * rf[1] * jnp.asarray(solver.face_volume(1)) * mask[1])
    z = tuple(jnp.zeros(s) for s in shapes)
    _, info = jax.jit(solver.solve)(rf, eta, dt, mask, rhs, z, z)
    print(f"{mean}: smallest Jacobi-scaled eigenvalue {lam_min:.2e}, CG iterations {int(info.iterations)}")
    assert bool(info.converged)
    if mean == "arithmetic":
        # the mode's eigenvalue is about M_air / (the edge's stiffness): rho_air h^2 / dt / (eta_s / 4)
        assert lam_min < 2e-3 and int(info.iterations) > 15
    else:
        assert lam_min > 2e-2 and int(info.iterations) <= 12
