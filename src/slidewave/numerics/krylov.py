"""Preconditioned conjugate gradients on pytrees (arrays or tuples of arrays), fully jittable.

Used by every implicit solve (pressure projection, viscous stress); operators and
preconditioners are passed in as functions.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
from jax import lax

tmap = jax.tree_util.tree_map


def tdot(a, b):
    return sum(jnp.vdot(x, y) for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)))


def taxpy(alpha, x, y):
    """alpha * x + y on pytrees."""
    return tmap(lambda xi, yi: alpha * xi + yi, x, y)


class SolveInfo(NamedTuple):
    iterations: jnp.ndarray
    residual: jnp.ndarray  # recursive relative residual |r| / |b| at exit
    converged: jnp.ndarray


def pcg(apply_a: Callable, b, x0, precond: Callable, tol: float, max_iter: int, atol: float = 0.0):
    """Solve A x = b for SPD A by preconditioned CG.

    Stops on the recursive residual |r|_2 <= max(tol |b|_2, atol) (at very large coefficient
    jumps the true residual cannot go below ~1e-8 relative in float64, see NUMERICS-NOTES).
    Returns (x, SolveInfo).
    """
    bnorm = jnp.sqrt(tdot(b, b))
    thresh = jnp.maximum(tol * bnorm, atol)
    r = tmap(jnp.subtract, b, apply_a(x0))
    z = precond(r)
    rz = tdot(r, z)
    rr = tdot(r, r)

    def cond(s):
        _, _, _, _, rr, k = s
        return (jnp.sqrt(rr) > thresh) & (k < max_iter)

    def body(s):
        x, r, z_p, rz, _, k = s
        az = apply_a(z_p)
        paz = tdot(z_p, az)
        # guards: an exactly zero residual (b = 0, e.g. a flow already divergence-free) gives 0/0
        alpha = jnp.where(paz != 0, rz / jnp.where(paz != 0, paz, 1.0), 0.0)
        x = taxpy(alpha, z_p, x)
        r = taxpy(-alpha, az, r)
        z = precond(r)
        rz_new = tdot(r, z)
        beta = jnp.where(rz != 0, rz_new / jnp.where(rz != 0, rz, 1.0), 0.0)
        p = taxpy(beta, z_p, z)
        return x, r, p, rz_new, tdot(r, r), k + 1

    x, r, _, _, rr, k = lax.while_loop(cond, body, (x0, r, z, rz, rr, jnp.asarray(0)))
    res = jnp.sqrt(rr) / jnp.where(bnorm > 0, bnorm, 1.0)
    return x, SolveInfo(k, res, jnp.sqrt(rr) <= thresh)
