"""Small array helpers shared by the MAC operators (pads, differences, transfers).

All are shape-generic (any axis, 2D or 3D) and use zero padding or explicit slices, which XLA
on CPU handles far better than edge padding or linear transposes (NUMERICS-NOTES).
"""
from __future__ import annotations

import jax.numpy as jnp


def sl(ndim: int, axis: int, s) -> tuple:
    idx = [slice(None)] * ndim
    idx[axis] = s
    return tuple(idx)


def pad0(x, axis: int, lo: int = 1, hi: int = 1):
    w = [(0, 0)] * x.ndim
    w[axis] = (lo, hi)
    return jnp.pad(x, w)


def diff(x, axis: int):
    n = x.ndim
    return x[sl(n, axis, slice(1, None))] - x[sl(n, axis, slice(None, -1))]


def ghost_pad(x, axis: int, s_lo, s_hi, wall=None):
    """Append one ghost layer at each end along ``axis``: ghost = sign * adjacent value.

    A sign of None means periodic: the ghost is the value from the other end.
    ``wall``: optional (lo, hi) values on the two ends (None: 0), each broadcastable to one
    layer; the ghost is then sign * adjacent + 2 * value, so with sign -1 the mean of ghost and
    adjacent value, the value on the wall, is the given one (a moving wall, an oblique inlet).
    """
    n = x.ndim
    first = x[sl(n, axis, slice(0, 1))]
    last = x[sl(n, axis, slice(-1, None))]
    if s_lo is None:
        return jnp.concatenate([last, x, first], axis=axis)
    lo, hi = s_lo * first, s_hi * last
    if wall is not None:
        if wall[0] is not None:
            lo = lo + 2.0 * wall[0]
        if wall[1] is not None:
            hi = hi + 2.0 * wall[1]
    return jnp.concatenate([lo, x, hi], axis=axis)


def ghost_pad_t(z, axis: int, s_lo, s_hi):
    """Transpose of ``ghost_pad``."""
    n = z.ndim
    inner = z[sl(n, axis, slice(1, -1))]
    if s_lo is None:
        inner = inner.at[sl(n, axis, -1)].add(z[sl(n, axis, 0)])
        return inner.at[sl(n, axis, 0)].add(z[sl(n, axis, -1)])
    inner = inner.at[sl(n, axis, 0)].add(s_lo * z[sl(n, axis, 0)])
    inner = inner.at[sl(n, axis, -1)].add(s_hi * z[sl(n, axis, -1)])
    return inner


def edge_pad(x, axis: int):
    """One replicated (zero-gradient) layer at each end along ``axis``."""
    n = x.ndim
    return jnp.concatenate([x[sl(n, axis, slice(0, 1))], x, x[sl(n, axis, slice(-1, None))]], axis=axis)


def wrap_pad(x, axis: int):
    """One periodic ghost layer at each end (cell fields)."""
    return ghost_pad(x, axis, None, None)


def face_mean(x, axis: int, periodic: bool = False):
    """Mean of the two cells beside each face along ``axis`` (cell field -> faces): the end
    cell's value on the domain's end faces, or on a periodic axis the mean of the last and the
    first cell on both seam faces (which are one face)."""
    return avg(wrap_pad(x, axis) if periodic else edge_pad(x, axis), axis)


def sync_faces(x, axis: int):
    """Periodic face arrays: the last face is the first one again."""
    n = x.ndim
    return x.at[sl(n, axis, -1)].set(x[sl(n, axis, 0)])


def fold_faces(x, axis: int):
    """Transpose of ``sync_faces`` restricted to the first face: add the last face onto it."""
    n = x.ndim
    return x.at[sl(n, axis, 0)].add(x[sl(n, axis, -1)])


def diff_t(y, axis: int):
    """Transpose of ``diff``: maps n values back to n + 1."""
    return -diff(pad0(y, axis), axis)


def avg(x, axis: int):
    n = x.ndim
    return 0.5 * (x[sl(n, axis, slice(1, None))] + x[sl(n, axis, slice(None, -1))])


def avg_t(y, axis: int):
    """Transpose of ``avg``."""
    z = pad0(y, axis)
    n = z.ndim
    return 0.5 * (z[sl(n, axis, slice(1, None))] + z[sl(n, axis, slice(None, -1))])


def block_sum(x):
    """Sum over 2x2(x2) blocks of a cell field (restriction of integrated quantities)."""
    s = x.shape
    if x.ndim == 2:
        return x.reshape(s[0] // 2, 2, s[1] // 2, 2).sum(axis=(1, 3))
    return x.reshape(s[0] // 2, 2, s[1] // 2, 2, s[2] // 2, 2).sum(axis=(1, 3, 5))


def block_mean(x):
    return block_sum(x) / (2 ** x.ndim)


def repeat2(x):
    """Piecewise-constant prolongation of a cell field."""
    for a in range(x.ndim):
        x = jnp.repeat(x, 2, axis=a)
    return x


def pair_sum(x, axis: int):
    """Sum neighbouring pairs along ``axis`` (length must be even)."""
    s = list(x.shape)
    s[axis : axis + 1] = [s[axis] // 2, 2]
    return x.reshape(s).sum(axis=axis + 1)


def parity(shape, axes=None):
    """Sum of indices (mod 2) over the given axes as an integer array."""
    import numpy as np

    axes = range(len(shape)) if axes is None else axes
    p = np.zeros(shape, dtype=np.int64)
    for a in axes:
        idx = np.arange(shape[a]).reshape([-1 if k == a else 1 for k in range(len(shape))])
        p = p + idx
    return p % 2
