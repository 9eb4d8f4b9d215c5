"""PLIC geometry (slidewave.numerics.plic): cut volumes, their inverse, sub-boxes, normals,
r-weighted (axisymmetric) areas and moments. Numbers are checked against independent
computations (polygon clipping in 2D, semi-analytic quadrature in 3D)."""
import numpy as np
import jax
import jax.numpy as jnp
import pytest
from hypothesis import example, given, settings, strategies as st

import slidewave  # noqa: F401  (float64)
from slidewave.numerics import plic

RNG = np.random.default_rng(20240601)


def _random_normals(ndim, n):
    """Random normals plus the hard cases: axis-aligned, nearly aligned, 45 degrees, signs."""
    m = RNG.normal(size=(ndim, n))
    k = n // 10
    for d in range(ndim):  # exactly axis-aligned, both signs
        m[:, d * k:(d + 1) * k] = 0.0
        m[d, d * k:(d + 1) * k] = RNG.choice([-1.0, 1.0], size=k) * RNG.uniform(0.1, 3, size=k)
    o = ndim * k
    m[1:, o:o + k] *= 1e-9  # nearly aligned with axis 0
    m[0, o + k:o + 2 * k] *= 1e-14
    if ndim == 3:
        m[2, o + 2 * k:o + 3 * k] = 0.0  # in-plane (2D-like) normals
        m[1, o + 3 * k:o + 4 * k] = m[0, o + 3 * k:o + 4 * k]  # equal components
    else:
        m[1, o + 2 * k:o + 3 * k] = m[0, o + 2 * k:o + 3 * k]
    return m


def _random_fractions(n):
    c = RNG.uniform(size=n)
    k = n // 20
    c[:k] = 0.0
    c[k:2 * k] = 1.0
    c[2 * k:3 * k] = 0.5
    c[3 * k:4 * k] = RNG.uniform(size=k) * 1e-10
    c[4 * k:5 * k] = 1.0 - RNG.uniform(size=k) * 1e-10
    return RNG.permutation(c)


roundtrip = jax.jit(lambda n, c, h: plic.plane_volume(n, plic.plane_alpha(n, c, h), h))
normal = jax.jit(plic.interface_normal, static_argnames=("ndim", "method"))
volume = jax.jit(plic.plane_volume)
box_volume = jax.jit(plic.box_volume)


@pytest.mark.parametrize("ndim", [2, 3])
@pytest.mark.parametrize("unit", [True, False])
def test_volume_of_alpha_is_c(ndim, unit):
    n = 40000
    m = _random_normals(ndim, n)
    c = _random_fractions(n)
    h = None if unit else tuple(RNG.uniform(0.3, 3.0, size=n) for _ in range(ndim))
    v = np.asarray(roundtrip(jnp.asarray(m), jnp.asarray(c), h))
    cell = 1.0 if unit else np.prod(h, axis=0)
    err = np.abs(v / cell - c)
    assert err.max() < 1e-12, err.max()
    # the empty and the full cell to round-off
    assert np.all(err[c == 0.0] <= 1e-15) and np.all(err[c == 1.0] <= 1e-15)


def _clip_square(n, alpha, w=1.0, h=1.0):
    """Exact polygon {x in [0,w]x[0,h]: n.x <= alpha} by Sutherland-Hodgman; (area, int x dA)."""
    pts = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
    out = []
    g = lambda p: n[0] * p[0] + n[1] * p[1] - alpha
    for i in range(4):
        p, q = pts[i], pts[(i + 1) % 4]
        gp, gq = g(p), g(q)
        if gp <= 0:
            out.append(p)
        if gp * gq < 0:
            t = gp / (gp - gq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    if len(out) < 3:
        return 0.0, 0.0
    a = mx = 0.0
    for i in range(len(out)):
        (x0, y0), (x1, y1) = out[i], out[(i + 1) % len(out)]
        cr = x0 * y1 - x1 * y0
        a += cr
        mx += (x0 + x1) * cr
    return a / 2.0, mx / 6.0


def test_plane_volume_2d_matches_polygon_clipping():
    k = 300
    nrm = RNG.normal(size=(2, k))
    w, h = RNG.uniform(0.2, 2.0, size=(2, k))
    alpha = (RNG.uniform(-0.2, 1.2, size=k) * (np.abs(nrm[0]) * w + np.abs(nrm[1]) * h)
             + np.minimum(nrm[0], 0) * w + np.minimum(nrm[1], 0) * h)
    f = jax.jit(lambda n, a, w, h: (plic.plane_volume(n, a, (w, h)),) + plic.area_moment(n, a, (w, h)))
    v, A, M = (np.asarray(x) for x in f(jnp.asarray(nrm), jnp.asarray(alpha), jnp.asarray(w), jnp.asarray(h)))
    for i in range(k):
        area, mom = _clip_square(nrm[:, i], alpha[i], w[i], h[i])
        assert abs(v[i] - area) < 1e-13 * w[i] * h[i]
        assert abs(A[i] - area) < 1e-13 * w[i] * h[i]
        assert abs(M[i] - mom) < 1e-13 * w[i] ** 2 * h[i]


def test_plane_volume_3d_matches_quadrature():
    # exact along z, midpoint rule (1000^2 points) over x, y: error ~1e-6
    k = 1000
    x = (np.arange(k) + 0.5) / k
    X, Y = np.meshgrid(x, x, indexing="ij")
    for _ in range(6):
        nrm = RNG.normal(size=3)
        nrm[2] = np.sign(nrm[2]) * max(abs(nrm[2]), 0.3)
        alpha = RNG.uniform(0.1, 0.9) * np.abs(nrm).sum() + np.minimum(nrm, 0).sum()
        zlen = np.clip((alpha - nrm[0] * X - nrm[1] * Y) / nrm[2], 0.0, 1.0)
        if nrm[2] < 0:
            zlen = 1.0 - np.clip((alpha - nrm[0] * X - nrm[1] * Y) / nrm[2], 0.0, 1.0)
        ref = zlen.mean()
        v = float(plic.plane_volume(jnp.asarray(nrm), jnp.asarray(alpha)))
        assert abs(v - ref) < 1e-5, (v, ref)


@pytest.mark.parametrize("ndim", [2, 3])
def test_sub_boxes_partition_the_cell(ndim):
    n = 2000
    m = jnp.asarray(_random_normals(ndim, n))
    c = jnp.asarray(_random_fractions(n))
    alpha = plic.plane_alpha(m, c)
    # split each axis at two random points: 3^ndim sub-boxes
    cuts = [np.sort(RNG.uniform(size=(2, n)), axis=0) for _ in range(ndim)]
    edges = [[np.zeros(n), cu[0], cu[1], np.ones(n)] for cu in cuts]
    fluid = 0.0
    boxes = 0.0
    for idx in np.ndindex(*(3,) * ndim):
        lo = tuple(jnp.asarray(edges[d][idx[d]]) for d in range(ndim))
        hi = tuple(jnp.asarray(edges[d][idx[d] + 1]) for d in range(ndim))
        v = box_volume(m, alpha, lo, hi)
        meas = np.prod([edges[d][idx[d] + 1] - edges[d][idx[d]] for d in range(ndim)], axis=0)
        assert np.all(np.asarray(v) >= 0.0) and np.all(np.asarray(v) <= meas + 1e-15)
        fluid = fluid + np.asarray(v)
        boxes = boxes + meas
    assert np.abs(boxes - 1.0).max() < 1e-14
    assert np.abs(fluid - np.asarray(c)).max() < 1e-13  # fluid in the pieces = cell's fluid
    assert np.abs((boxes - fluid) - (1.0 - np.asarray(c))).max() < 1e-13  # and the rest


def test_strip_next_to_face():
    # strip of width w at the upper x-face of a unit cell cut by the vertical plane x = 0.7
    n = jnp.asarray([1.0, 0.0])
    v = plic.box_volume(n, jnp.asarray(0.7), (0.75, 0.0), (1.0, 1.0))
    assert float(v) == 0.0
    v = plic.box_volume(n, jnp.asarray(0.7), (0.6, 0.0), (1.0, 1.0))
    assert abs(float(v) - 0.1) < 1e-15


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3), st.floats(0.0, 1.0))
@example([0.0, 0.0, 2.2250738585072014e-308], 0.5)  # found by hypothesis: alpha underflowed to 0
def test_roundtrip_property_3d(nv, c):
    nv = np.asarray(nv)
    if np.abs(nv).sum() == 0.0:
        nv[0] = 1.0
    v = float(roundtrip(jnp.asarray(nv), jnp.asarray(c), None))
    assert abs(v - c) < 1e-12


def _line_fractions(nrm, offset, shape):
    """Exact cell fractions of the half-plane nrm.x <= offset (index coordinates)."""
    I, J = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    alpha = offset - nrm[0] * I - nrm[1] * J
    n = jnp.broadcast_to(jnp.asarray(nrm).reshape(2, 1, 1), (2,) + shape)
    return np.asarray(volume(n, jnp.asarray(alpha)))


@pytest.mark.parametrize("nrm", [(0.3, 1.0), (1.0, 0.45), (-0.2, 1.0), (1.0, 1.0), (1.0, 0.0)])
def test_myc_exact_for_lines(nrm):
    nrm = np.asarray(nrm) / np.abs(nrm).sum()
    c = _line_fractions(nrm, 7.3 * np.abs(nrm).sum() + 0.1, (16, 16))
    n = np.asarray(normal(jnp.asarray(c), method="myc"))
    inner = (c > 0) & (c < 1)
    inner[[0, -1], :] = False
    inner[:, [0, -1]] = False
    assert inner.sum() > 5
    err = np.abs(n[:, inner] - nrm[:, None]).max()
    assert err < 1e-12, err


def test_youngs_exact_at_45_degrees_and_plane_in_3d():
    nrm = np.asarray([0.5, 0.5])
    c = _line_fractions(nrm, 6.2, (16, 16))
    n = np.asarray(normal(jnp.asarray(c), method="youngs"))
    inner = (c > 0) & (c < 1)
    inner[[0, -1], :] = False
    inner[:, [0, -1]] = False
    assert np.abs(n[:, inner] - nrm[:, None]).max() < 1e-12
    # 3D plane with a small slope: MYC exact in the interior
    nrm3 = np.asarray([0.2, -0.1, 1.0])
    nrm3 = nrm3 / np.abs(nrm3).sum()
    I = np.meshgrid(*[np.arange(10)] * 3, indexing="ij")
    alpha = 4.4 * np.abs(nrm3).sum() - sum(nrm3[k] * I[k] for k in range(3))
    nb = jnp.broadcast_to(jnp.asarray(nrm3).reshape(3, 1, 1, 1), (3, 10, 10, 10))
    c3 = np.asarray(volume(nb, jnp.asarray(alpha)))
    n3 = np.asarray(normal(jnp.asarray(c3), method="myc"))
    inner = (c3 > 0) & (c3 < 1)
    for k in range(3):
        sl = [slice(None)] * 3
        sl[k] = [0, -1]
        inner[tuple(sl)] = False
    assert inner.sum() > 20
    assert np.abs(n3[:, inner] - nrm3[:, None]).max() < 1e-12


def test_normals_batch_axis():
    c = RNG.uniform(size=(3, 8, 9))
    n = normal(jnp.asarray(c), ndim=2)
    assert n.shape == (2, 3, 8, 9)
    n1 = normal(jnp.asarray(c[1]), ndim=2)
    assert np.array_equal(np.asarray(n[:, 1]), np.asarray(n1))
    assert np.allclose(np.abs(np.asarray(n)).sum(0), 1.0)


def test_axi_fraction_roundtrip_and_reference():
    n = 40000
    m = _random_normals(2, n)
    c = _random_fractions(n)
    rho0 = RNG.choice([0.0, 0.5, 1.0, 3.0, 40.0, 1e4], size=n)
    f = jax.jit(lambda m, c, r: (lambda a: (a, plic.axi_fraction(m, a, r)))(plic.axi_alpha(m, c, r)))
    a, v = (np.asarray(x) for x in f(jnp.asarray(m), jnp.asarray(c), jnp.asarray(rho0)))
    assert np.abs(v - c).max() < 1e-12
    # against polygon clipping: (rho0 * area + first moment) / (rho0 + 1/2)
    for i in range(300):
        area, mom = _clip_square(m[:, i], a[i])
        assert abs((rho0[i] * area + mom) / (rho0[i] + 0.5) - c[i]) < 1e-12
