"""PLIC geometry: interface normals, plane/cell volumes and their inverse (2D and 3D, JAX).

Everything here is elementwise or a fixed 3x3(x3) stencil, vectorised over all cells and over any
leading batch axes (e.g. the component axis of a multi-fluid volume-fraction array); there is no
data-dependent Python control flow, so every function is jittable.

Conventions
-----------
- A cell is the box [0, h_1] x ... x [0, h_d] in its own coordinates; by default (``h=None``) the
  unit cell, which is what the VOF transport uses (cell-index coordinates xi = (x - x_lo) / dx, so
  cell aspect ratios never enter the geometry).
- The interface is the plane ``n . x = alpha``; the fluid is the side ``n . x <= alpha``, i.e.
  ``n`` points out of the fluid (``n ~ -grad c``).
- Normal arrays have the spatial component first: ``n.shape == (ndim, *c.shape)`` (any sequence
  of ndim arrays is accepted too); ``alpha`` and volume fractions have ``c.shape``. Spatial axes
  are the last ``ndim`` axes of ``c``.
- Normals returned by :func:`interface_normal` are l1-normalised (``sum |n_i| = 1``) in
  cell-index coordinates (the physical normal is proportional to ``n_i / dx_i``); the volume
  functions accept any scale.

Volume formulae (Scardovelli & Zaleski 2000, J. Comput. Phys. 164, 228): after reflecting the
cell so that all ``M_i = |n_i| h_i >= 0``, the cut fraction is a piecewise polynomial of the
offset ``A = alpha - sum_i min(n_i, 0) h_i`` in [0, S = sum M_i] with breakpoints at the sorted
``M_i``; the symmetry f(S - A) = 1 - f(A) restricts the work to A <= S/2. The formulae are
homogeneous of degree 0, so they are evaluated on the unnormalised M (no division by S). The 3D
pieces are written so that no term is divided by a small ``M_1`` without a compensating
factor (``(A - M_2)^3 / M_1`` is evaluated as ``(A - M_2)^2 t`` with ``t = (A - M_2) / M_1`` in
[0, 1]), which keeps the round-off at ~1e-16 even for nearly axis-aligned normals.

Inverse: closed form in 2D; in 3D closed form in the cubic (A < M_1), quadratic and linear
pieces and a fixed number of bracketed Halley steps (bisection fallback) in the two genuinely
cubic middle pieces. Axisymmetric (r-weighted) areas, first moments and their inverse: see
:func:`axi_fraction` / :func:`axi_alpha`.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

_HALLEY_ITERS = 3  # from the regula-falsi point: 2 reach 1e-12, 3 round-off (6e-16)


def _safe(x):
    return jnp.where(x > 0.0, x, 1.0)


def _cbrt(x):
    """Cube root of x >= 0 without transcendental calls (on XLA:CPU float64 jnp.cbrt costs
    ~22 ns per element against 0.6 ns for sqrt, and made a 3D VOF step 3x slower): exponent / 3
    bit estimate, then three Halley steps (cubic convergence, ~3e-2 -> 1e-5 -> 1e-15 ->
    round-off). For 0 <= x < 1e250."""
    tiny = x < 2.0**-900  # subnormal range: scale by 2^999 (cube root 2^333) first
    xs = jnp.where(tiny, x * 2.0**999, x)
    bits = jax.lax.bitcast_convert_type(xs, jnp.int64)
    y = jax.lax.bitcast_convert_type(bits // 3 + 0x2A9F7893782DA1CE, jnp.float64)
    for _ in range(3):
        y3 = y * y * y
        y = y * (y3 + 2.0 * xs) / (2.0 * y3 + xs)
    return jnp.where(x > 0.0, jnp.where(tiny, y * 2.0**-333, y), 0.0)


def _comps(n):
    return [n[i] for i in range(len(n))]


def _sort2(q0, q1):
    return jnp.minimum(q0, q1), jnp.maximum(q0, q1)


def _sort3(q0, q1, q2):
    lo = jnp.minimum(jnp.minimum(q0, q1), q2)
    hi = jnp.maximum(jnp.maximum(q0, q1), q2)
    mid = jnp.maximum(jnp.minimum(q0, q1), jnp.minimum(jnp.maximum(q0, q1), q2))
    return lo, mid, hi


# --------------------------------------------------------------------------------------------
# cut fractions of a reflected box, unnormalised sorted M (M1 <= M2 [<= M3])
# --------------------------------------------------------------------------------------------
def _frac2(M1, M2, A):
    """2D fraction of the box with M.x' <= A (reflected, scaled), any A."""
    S = M1 + M2
    A = jnp.clip(A, 0.0, S)
    Ah = jnp.minimum(A, S - A)
    v = jnp.where(Ah < M1, (Ah / _safe(M1)) * Ah / (2.0 * _safe(M2)), (Ah - 0.5 * M1) / _safe(M2))
    return jnp.where(A <= 0.5 * S, v, 1.0 - v)


def _alpha2(M1, M2, c):
    """Inverse of _frac2: A in [0, M1 + M2] with _frac2(M1, M2, A) == c."""
    ch = jnp.minimum(c, 1.0 - c)
    Ah = jnp.where(2.0 * M2 * ch < M1, jnp.sqrt(2.0 * M1 * M2 * ch), ch * M2 + 0.5 * M1)
    return jnp.where(c <= 0.5, Ah, (M1 + M2) - Ah)


def _frac3_half(m1, m2, m3, a):
    """3D cut fraction for 0 <= a <= (m1 + m2 + m3) / 2 (m3 > 0)."""
    sm1, sm2 = _safe(m1), _safe(m2)
    m12 = m1 + m2
    v1 = (a / sm1) * (a / sm2) * (a / m3) / 6.0
    q = 3.0 * a * a - 3.0 * a * m1 + m1 * m1  # = (a^3 - (a - m1)^3) / m1, no cancellation
    d2 = a - m2
    t2 = jnp.clip(d2 / sm1, 0.0, 1.0)
    d3 = a - m3
    t3 = jnp.clip(d3 / sm1, 0.0, 1.0)
    den = 6.0 * sm2 * m3
    v2 = q / den
    v3 = (q - d2 * d2 * t2) / den
    v4 = (q - d2 * d2 * t2 - d3 * d3 * t3) / den
    v5 = (a - 0.5 * m12) / m3
    return jnp.where(
        a < m1, v1,
        jnp.where(a < m2, v2,
                  jnp.where(a < jnp.minimum(m3, m12), v3, jnp.where(m3 < m12, v4, v5))))


def _v34(m1, inv_m1, m2, m3, inv_den, a):
    """The cut fraction and its derivative in the two cubic middle pieces (M2 <= a <= S/2 and
    a <= M1 + M2), where (a - M2) / M1 is in [0, 1] and (a - M3) is clipped at 0.
    inv_m1 = 1 / M1 (any value if M1 = 0), inv_den = 1 / (6 M2 M3)."""
    d2 = a - m2
    t2 = jnp.clip(d2 * inv_m1, 0.0, 1.0)
    d3 = jnp.maximum(a - m3, 0.0)
    t3 = jnp.clip(d3 * inv_m1, 0.0, 1.0)
    v = (3.0 * a * a - 3.0 * a * m1 + m1 * m1 - d2 * d2 * t2 - d3 * d3 * t3) * inv_den
    dv = (6.0 * a - 3.0 * m1 - 3.0 * d2 * t2 - 3.0 * d3 * t3) * inv_den
    d2v = 6.0 * (1.0 - t2 - t3) * inv_den
    return v, dv, d2v


def _frac3(M1, M2, M3, A):
    S = M1 + M2 + M3
    A = jnp.clip(A, 0.0, S)
    Ah = jnp.minimum(A, S - A)
    v = _frac3_half(M1, M2, _safe(M3), Ah)
    return jnp.where(A <= 0.5 * S, v, 1.0 - v)


def _alpha3(M1, M2, M3, c):
    S = M1 + M2 + M3
    ch = jnp.minimum(c, 1.0 - c)
    m3 = _safe(M3)
    sm2 = _safe(M2)
    m12 = M1 + M2
    half = 0.5 * S
    b3 = jnp.minimum(M3, m12)  # end of the third piece (<= S/2)
    inv_den = 1.0 / (6.0 * sm2 * m3)
    inv_m1 = 1.0 / _safe(M1)
    vb1 = M1 * M1 * inv_den
    vb2 = (3.0 * M2 * M2 - 3.0 * M1 * M2 + M1 * M1) * inv_den
    vb3 = _v34(M1, inv_m1, M2, m3, inv_den, b3)[0]
    # closed-form pieces: cubic corner, quadratic, linear (M3 >= M1 + M2)
    a1 = _cbrt(6.0 * M1 * M2 * M3 * ch)
    a2 = 0.5 * M1 + jnp.sqrt(jnp.maximum(2.0 * M2 * M3 * ch - M1 * M1 / 12.0, 0.0))
    a5 = M3 * ch + 0.5 * m12
    # cubic middle pieces [M2, b3] and [b3, S/2] (the latter only if M3 < M1 + M2): one
    # formula (_v34); bracketed Halley steps from the regula-falsi point
    in3 = ch < vb3
    lo = jnp.where(in3, M2, b3)
    hi = jnp.where(in3, b3, half)
    flo = jnp.where(in3, vb2, vb3) - ch
    fhi = jnp.where(in3, vb3, 0.5) - ch
    dd = fhi - flo
    x = jnp.where(dd > 0.0, lo - flo * (hi - lo) / jnp.where(dd > 0.0, dd, 1.0), 0.5 * (lo + hi))
    x = jnp.clip(x, lo, hi)
    for _ in range(_HALLEY_ITERS):
        v, g, g2 = _v34(M1, inv_m1, M2, m3, inv_den, x)
        f = v - ch
        lo = jnp.where(f <= 0.0, x, lo)
        hi = jnp.where(f > 0.0, x, hi)
        den_h = 2.0 * g * g - f * g2
        xn = x - 2.0 * f * g / jnp.where(den_h > 0.0, den_h, 1.0)
        ok = (den_h > 0.0) & (xn >= lo) & (xn <= hi)
        x = jnp.where(ok, xn, 0.5 * (lo + hi))
    Ah = jnp.where(ch < vb1, a1, jnp.where(ch < vb2, a2, jnp.where(in3 | (M3 < m12), x, a5)))
    return jnp.where(c <= 0.5, Ah, S - Ah)


def _reflect(n, h):
    """|n_i| h_i and the offset shift sum_i min(n_i, 0) h_i."""
    M = [jnp.abs(n[i]) * h[i] for i in range(len(n))]
    shift = sum(jnp.minimum(n[i], 0.0) * h[i] for i in range(len(n)))
    return M, shift


TINY_NORMAL = 1e-150  #: max_i |n_i| h_i below this: no orientation, taken as e_0 (see _scaled)


def _scaled(n, h):
    """Normal scaled so that max_i |n_i| h_i = 1 (no under/overflow in the cubic formulae),
    and that scale. A zero normal (XLA:CPU flushes subnormals to zero) is taken as e_0, and so
    is one below ``TINY_NORMAL``: its plane offset alpha (of the order of that scale) would
    underflow to 0 (hypothesis found n = (0, 0, 2.2e-308), c = 0.5 giving a volume of 0)."""
    s = jnp.abs(n[0]) * h[0]
    for i in range(1, len(n)):
        s = jnp.maximum(s, jnp.abs(n[i]) * h[i])
    zero = s <= TINY_NORMAL
    s = jnp.where(zero, 1.0, s)
    out = [n[i] / s for i in range(len(n))]
    out[0] = jnp.where(zero, 1.0, out[0])
    return out, s


def _frac(M, A):
    if len(M) == 2:
        return _frac2(*_sort2(M[0], M[1]), A)
    if len(M) == 3:
        return _frac3(*_sort3(M[0], M[1], M[2]), A)
    raise ValueError("PLIC geometry is 2D or 3D")


def _alpha(M, c):
    if len(M) == 2:
        return _alpha2(*_sort2(M[0], M[1]), c)
    if len(M) == 3:
        return _alpha3(*_sort3(M[0], M[1], M[2]), c)
    raise ValueError("PLIC geometry is 2D or 3D")


# --------------------------------------------------------------------------------------------
# public volume functions
# --------------------------------------------------------------------------------------------
def _sides(ndim, h):
    if h is None:
        return (1.0,) * ndim
    if len(h) != ndim:
        raise ValueError("h must give one side length per axis")
    return tuple(h)


def _box_measure(ndim, h):
    hs = _sides(ndim, h)
    v = hs[0]
    for x in hs[1:]:
        v = v * x
    return v


def unit_fraction(m, a):
    """Fraction of the unit cell with ``m . x <= a`` for ``m_i >= 0`` (any scale)."""
    return _frac(_comps(m), a)


def unit_alpha(m, c):
    """Inverse of :func:`unit_fraction`: ``a`` in [0, sum m] with ``unit_fraction(m, a) == c``."""
    return _alpha(_comps(m), jnp.clip(c, 0.0, 1.0))


def plane_volume(n, alpha, h=None):
    """Volume of the part ``n . x <= alpha`` of the box [0, h] (unit cell if ``h`` is None).

    ``n``: (ndim, ...) any signs and scale; ``alpha``: (...); ``h``: per-axis side lengths
    (scalars or arrays broadcastable to ``alpha``). Returns an array of ``alpha``'s shape;
    divide by ``prod(h)`` for the volume fraction. A zero (or below ``TINY_NORMAL``) normal is
    taken as (1, 0[, 0])."""
    hs = _sides(len(n), h)
    n, scale = _scaled(_comps(n), hs)
    M, shift = _reflect(n, hs)
    return _frac(M, alpha / scale - shift) * _box_measure(len(n), hs)


def plane_alpha(n, c, h=None):
    """The offset ``alpha`` of the plane with normal ``n`` that cuts volume fraction ``c`` off
    the box [0, h]: ``plane_volume(n, plane_alpha(n, c, h), h) == c * prod(h)``.

    ``c`` is clipped to [0, 1]. A zero (or below ``TINY_NORMAL``) normal is taken as (1, 0[, 0])."""
    hs = _sides(len(n), h)
    n, scale = _scaled(_comps(n), hs)
    M, shift = _reflect(n, hs)
    return (_alpha(M, jnp.clip(c, 0.0, 1.0)) + shift) * scale


def box_volume(n, alpha, lo, hi):
    """Volume of the fluid ``n . x <= alpha`` inside the sub-box ``[lo, hi]`` (same coordinates as
    the plane, e.g. a cell's own). ``lo``, ``hi``: per-axis sequences (scalars or arrays).

    The volume of a unit cell's fluid in the strip of width w next to its upper face along d is
    ``box_volume(n, alpha, lo=(0,..,1-w,..0), hi=(1,..,1))``."""
    n = _comps(n)
    shift = sum(n[i] * lo[i] for i in range(len(n)))
    return plane_volume(n, alpha - shift, tuple(hi[i] - lo[i] for i in range(len(n))))


# --------------------------------------------------------------------------------------------
# interface normals
# --------------------------------------------------------------------------------------------
from .stencil import sl as _sl  # noqa: E402  (one index helper for all MAC code)


def _pad_edge(c, ndim):
    """Replicate the boundary layer once along each spatial axis (zero-gradient), by concat."""
    nd = c.ndim
    for k in range(nd - ndim, nd):
        c = jnp.concatenate([c[_sl(nd, k, slice(0, 1))], c, c[_sl(nd, k, slice(-1, None))]], axis=k)
    return c


def _lo(x, k):
    return x[_sl(x.ndim, k, slice(None, -2))]


def _mid(x, k):
    return x[_sl(x.ndim, k, slice(1, -1))]


def _hi(x, k):
    return x[_sl(x.ndim, k, slice(2, None))]


def _s3(x, k):
    return _lo(x, k) + _mid(x, k) + _hi(x, k)


def _w3(x, k):
    return _lo(x, k) + 2.0 * _mid(x, k) + _hi(x, k)


def _youngs_raw(cp, ndim, live=None):
    lead = cp.ndim - ndim
    w1 = [_w3(cp, lead + k) for k in range(ndim)]
    if ndim == 3:
        w1 = materialize(w1, live)
    g = []
    for d in range(ndim):
        others = [k for k in range(ndim) if k != d]
        w = w1[others[0]]
        for k in others[1:]:
            w = _w3(w, lead + k)
        g.append(_lo(w, lead + d) - _hi(w, lead + d))
    return g


def materialize(tree, live=None):
    """Return ``tree`` unchanged but computed once and stored: XLA:CPU otherwise fuses an
    expensive producer (a stencil, a plane offset) into each of its consumers (e.g. the cells on
    both sides of a face) and recomputes it there, and it drops ``optimization_barrier`` before
    fusion. A conditional is never fused; ``live`` is a traced predicate that is always true
    (None: no-op)."""
    if live is None:
        return tree
    return jax.lax.cond(live, lambda t: t, lambda t: jax.tree_util.tree_map(jnp.zeros_like, t), tree)


def _myc_raw(cp, ndim, live=None):
    """Unnormalised MYC normal from the once-padded field (list of ndim arrays)."""
    lead = cp.ndim - ndim
    sums = {}  # 3-sums over sets of axes, shared between candidates
    if ndim == 3 and live is not None:  # store the 1-axis sums, read by 9-point stencils
        s1 = materialize([_s3(cp, lead + k) for k in range(ndim)], live)
        for k in range(ndim):
            sums[(k,)] = s1[k]

    def box(axes):
        key = tuple(sorted(axes))
        if key not in sums:
            if len(key) == 1:
                sums[key] = _s3(cp, lead + key[0])
            else:
                sums[key] = _s3(box(key[:-1]), lead + key[-1])
        return sums[key]

    best, best_slope = None, None
    for k in range(ndim):
        others = [j for j in range(ndim) if j != k]
        comps = [None] * ndim
        P = box(others)  # plane sums over the other axes
        comps[k] = jnp.where(_lo(P, lead + k) > _hi(P, lead + k), 1.0, -1.0)
        H = box([k])  # column sums along k ("heights")
        slope = 0.0
        for i in others:
            x = H
            for j in others:
                if j != i:
                    x = _mid(x, lead + j)
            comps[i] = 0.5 * (_lo(x, lead + i) - _hi(x, lead + i))
            slope = slope + jnp.abs(comps[i])
        if best is None:
            best, best_slope = comps, slope
        else:
            take = slope < best_slope
            best = [jnp.where(take, a, b) for a, b in zip(comps, best)]
            best_slope = jnp.where(take, slope, best_slope)
    y = _youngs_raw(cp, ndim, live)
    ay = [jnp.abs(v) for v in y]
    ymax = ay[0]
    for v in ay[1:]:
        ymax = jnp.maximum(ymax, v)
    # centred major l1-component 1 / (1 + slope) > Youngs' max l1-component -> Youngs
    use_y = sum(ay) > ymax * (1.0 + best_slope)
    return [jnp.where(use_y, a, b) for a, b in zip(y, best)]


def _normal_raw(c, ndim, method, live=None):
    """l1-normalised normal as a list of ndim arrays."""
    cp = _pad_edge(c, ndim)
    if method == "myc":
        g = _myc_raw(cp, ndim, live)
    elif method == "youngs":
        g = _youngs_raw(cp, ndim, live)
    else:
        raise ValueError(f"unknown normal method {method!r} (use 'myc' or 'youngs')")
    s = sum(jnp.abs(v) for v in g)
    ok = s > 0.0
    inv = 1.0 / jnp.where(ok, s, 1.0)
    g = [v * inv for v in g]
    g[0] = jnp.where(ok, g[0], 1.0)
    return g


def interface_normal(c, ndim=None, method="myc"):
    """Interface normal (pointing out of the fluid, l1-normalised, index coordinates),
    shape (ndim, *c.shape), with zero-gradient values assumed outside the array.

    ``method="myc"``: mixed Youngs-centred (Aulisa, Manservisi, Scardovelli & Zaleski 2007,
    J. Comput. Phys. 225, 2301). Centred candidates: for each axis k, the column sums of c along
    k over 3 cells ("heights") give the other components by central differences and n_k = the
    sign of the jump across the stencil; the candidate with the smallest slope (largest
    l1-normalised major component) is kept, and Youngs' normal replaces it where Youngs' normal
    is *less* axis-aligned (there the 3-cell columns do not capture the interface). Exact for
    lines/planes whose 3-cell columns contain the interface, and at 0 and 45 degrees.
    ``method="youngs"``: -grad c from the (1,2,1)(x(1,2,1)) weighted 3x3(x3) stencil; a zero
    gradient gives (1, 0[, 0])."""
    ndim = c.ndim if ndim is None else ndim
    return jnp.stack(_normal_raw(c, ndim, method))


def myc_normal(c, ndim=None):
    return interface_normal(c, ndim, "myc")


def youngs_normal(c, ndim=None):
    return interface_normal(c, ndim, "youngs")


def reconstruct(c, ndim=None, method="myc"):
    """PLIC reconstruction in unit cells: (n, alpha) with the plane ``n . xi = alpha``
    (n l1-normalised). ``c`` is clipped to [0, 1]."""
    ndim = c.ndim if ndim is None else ndim
    cc = jnp.clip(c, 0.0, 1.0)
    n = interface_normal(cc, ndim, method)
    return n, plane_alpha(n, cc)


# --------------------------------------------------------------------------------------------
# 2D first moments (axisymmetric geometry: r-weighted volumes of PLIC polygons)
# --------------------------------------------------------------------------------------------
def _area_moment_unit(M0, M1, A):
    """Unit square reflected so that M >= 0 (unnormalised), region M.x <= A.

    Returns (f, mu0): the area and its first moment int x0 dA along axis 0. Region-wise
    formulae (corner triangle / trapezoid) with the point symmetry x -> 1 - x for A > S/2."""
    S = M0 + M1
    A = jnp.clip(A, 0.0, S)
    upper = A > 0.5 * S
    ah = jnp.where(upper, S - A, A)
    m1, m2 = _sort2(M0, M1)
    sm2 = _safe(m2)
    small0 = M0 <= M1  # axis 0 is the m1 axis
    tri = ah < m1
    l1 = ah / _safe(m1)  # triangle legs along the m1 and m2 axes
    l2 = ah / sm2
    f_t = 0.5 * l1 * l2
    h0 = ah / sm2  # trapezoid heights along the m2 axis at x_m1 = 0 and 1
    h1 = (ah - m1) / sm2
    f = jnp.where(tri, f_t, 0.5 * (h0 + h1))
    mu = jnp.where(small0,
                   jnp.where(tri, f_t * l1 / 3.0, h0 / 6.0 + h1 / 3.0),
                   jnp.where(tri, f_t * l2 / 3.0, (h0 * h0 + h0 * h1 + h1 * h1) / 6.0))
    return jnp.where(upper, 1.0 - f, f), jnp.where(upper, 0.5 - f + mu, mu)


def area_moment(n, alpha, h=None):
    """2D: area of ``n . x <= alpha`` inside [0, h0] x [0, h1] and its first moment
    ``int x0 dA`` (x0 from the box's lower corner). Returns (area, moment)."""
    n = _comps(n)
    if len(n) != 2:
        raise ValueError("area_moment is 2D")
    h0, h1 = _sides(2, h)
    n, scale = _scaled(n, (h0, h1))
    M, shift = _reflect(n, (h0, h1))
    A = alpha / scale - shift
    f, mu = _area_moment_unit(M[0], M[1], A)
    mu = jnp.where(n[0] < 0.0, f - mu, mu)
    return h0 * h1 * f, h0 * h0 * h1 * mu


def axi_fraction(n, alpha, rho0):
    """r-weighted volume fraction of the fluid ``n . xi <= alpha`` in a unit (index) cell whose
    lower r-face lies at r = rho0 * dr (axis 0 = r): ``(rho0 * area + moment) / (rho0 + 1/2)``."""
    A, M = area_moment(n, alpha)
    return (rho0 * A + M) / (rho0 + 0.5)


def axi_alpha(n, c, rho0, iters=3):
    """Inverse of :func:`axi_fraction`: the plane offset whose fluid has r-weighted fraction c.

    In the reflected unit frame the r-weight is ``beta + gamma * x0`` ((rho0, 1), or
    (rho0 + 1, -1) when the r-axis is reflected); c above the r-weighted fraction at A = S/2 is
    solved as the complement, reflected through the centre (weights (beta + gamma, -gamma)),
    with A -> S - A. For A <= S/2 the r-weighted area is a cubic of A in the corner triangle
    (A < M1), solved by ``iters`` Halley steps from an upper bound (within a factor 1.5 of the
    root; 3 steps reach ~1e-16), and linear or quadratic in the trapezoid, solved in closed
    form."""
    n, scale = _scaled(_comps(n), (1.0, 1.0))
    c = jnp.clip(c, 0.0, 1.0)
    M, shift = _reflect(n, (1.0, 1.0))
    S = M[0] + M[1]
    rc = rho0 + 0.5
    flip = n[0] < 0.0
    m1, m2 = _sort2(M[0], M[1])
    sm2 = _safe(m2)
    r_small = M[0] <= M[1]  # the r-axis is the m1 axis
    # r-weighted fraction at A = S/2 (trapezoid through the centre) decides the branch
    mu_half = jnp.where(r_small, (0.25 * S - m1 / 3.0) / sm2,
                        (0.75 * S * S - 1.5 * S * m1 + m1 * m1) / (6.0 * sm2 * sm2))
    mu_half = jnp.where(flip, 0.5 - mu_half, mu_half)
    upper = c > (0.5 * rho0 + mu_half) / rc
    ch = jnp.where(upper, 1.0 - c, c)
    gpos = flip == upper  # gamma = +1 for the figure being solved for
    gamma = jnp.where(gpos, 1.0, -1.0)
    beta = jnp.where(gpos, rho0, rho0 + 1.0)
    T = rc * ch
    qr = jnp.where(r_small, m1, m2)
    # value at the triangle/trapezoid breakpoint A = m1
    mu_b = jnp.where(r_small, m1 / (6.0 * sm2), m1 * m1 / (6.0 * sm2 * sm2))
    H1 = beta * m1 / (2.0 * sm2) + gamma * mu_b
    # triangle: x^2 (beta + gamma x / (3 qr)) = 2 m1 m2 T
    Tp = 2.0 * m1 * m2 * T
    k3 = gamma / (3.0 * _safe(qr))
    ub_sq = jnp.sqrt(Tp / jnp.where(gpos, jnp.where(beta > 0.0, beta, 1.0), beta - 1.0 / 3.0))
    ub_cb = _cbrt(3.0 * qr * Tp)
    x = jnp.where(gpos, jnp.where(beta > 0.0, jnp.minimum(ub_sq, ub_cb), ub_cb), ub_sq)
    for _ in range(iters):  # Halley
        g = x * x * (beta + k3 * x) - Tp
        dg = x * (2.0 * beta + 3.0 * k3 * x)
        den = 2.0 * dg * dg - g * (2.0 * beta + 6.0 * k3 * x)
        x = x - 2.0 * g * dg / jnp.where(den > 0.0, den, 1.0)
    x_tri = jnp.clip(x, 0.0, m1)
    # trapezoid; r along m1: linear; r along m2: 3 gamma y^2 + 6 beta m2 y + C = 0, y = x - m1/2
    x_lin = (T * m2 + m1 * (0.5 * beta + gamma / 3.0)) / rc
    B = 6.0 * beta * m2
    C = gamma * m1 * m1 / 4.0 - 6.0 * m2 * m2 * T
    den = B + jnp.sqrt(jnp.maximum(B * B - 12.0 * gamma * C, 0.0))
    y = jnp.where(den > 0.0, -2.0 * C / jnp.where(den > 0.0, den, 1.0), 0.0)
    x_trap = jnp.clip(jnp.where(r_small, x_lin, 0.5 * m1 + y), m1, 0.5 * S)
    ah = jnp.where(T < H1, x_tri, x_trap)
    a = jnp.where(upper, S - ah, ah)
    return (a + shift) * scale
