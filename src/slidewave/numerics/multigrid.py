"""One generic geometric-multigrid V-cycle; operators are passed in (Basilisk's idea).

A problem supplies, per level, a coefficient pytree and four functions:
``apply(c, x)`` (the operator), ``smooth(c, x, b, reverse)`` (one smoothing sweep; ``reverse`` runs the colours backwards),
``restrict(c_fine, r)`` and ``prolong(c_fine, e)`` (transfers between a level and the next
coarser one). The coarsest level is solved directly with a dense Cholesky factorisation of
the assembled operator (a few hundred unknowns at most), which keeps the cycle robust at
coefficient jumps of 1e6-1e8 (NUMERICS-NOTES).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import jax
import jax.numpy as jnp
from jax import lax


@dataclass(frozen=True)
class MGOps:
    apply: Callable
    smooth: Callable
    restrict: Callable
    prolong: Callable
    pre: int = 2
    post: int = 2


def _flatten(x):
    leaves, treedef = jax.tree_util.tree_flatten(x)
    shapes = [l.shape for l in leaves]
    flat = jnp.concatenate([l.ravel() for l in leaves])
    return flat, (treedef, shapes)


def _unflatten(flat, meta):
    treedef, shapes = meta
    out, k = [], 0
    for s in shapes:
        n = 1
        for d in s:
            n *= d
        out.append(flat[k:k + n].reshape(s))
        k += n
    return jax.tree_util.tree_unflatten(treedef, out)


def dense_factor(apply: Callable, coeffs: Any, like: Any, singular: bool = False):
    """Assemble the coarsest operator densely and return a solve function ``b -> x``.

    ``like`` is a pytree of zeros with the unknowns' shapes. With ``singular`` the constant
    null space (all-Neumann pressure) is removed by adding the projector onto constants.
    """
    flat0, meta = _flatten(like)
    n = flat0.size
    eye = jnp.eye(n, dtype=flat0.dtype)
    cols = jax.vmap(lambda e: _flatten(apply(coeffs, _unflatten(e, meta)))[0])(eye)
    a = cols.T
    a = 0.5 * (a + a.T)
    if singular:
        scale = jnp.maximum(jnp.max(jnp.abs(jnp.diag(a))), 1e-300)
        a = a + scale * jnp.ones((n, n)) / n
    # tiny relative shift keeps Cholesky alive for round-off-level indefiniteness
    a = a + 1e-14 * jnp.max(jnp.abs(jnp.diag(a))) * eye
    chol = jax.scipy.linalg.cho_factor(a, lower=True)

    def solve(b):
        fb, _ = _flatten(b)
        return _unflatten(jax.scipy.linalg.cho_solve(chol, fb), meta)

    return solve


DENSE_MAX_UNKNOWNS = 1500  # above this the coarsest grid is smoothed instead (cost n^3 / 3 per step)


def coarse_solver(ops: MGOps, apply, coarsest, like, singular: bool = False, sweeps: int = 40):
    """Dense Cholesky on a small coarsest grid; many symmetric smoothing sweeps on a large one
    (grids whose cell counts have few factors of 2 stop coarsening early)."""
    n = sum(x.size for x in jax.tree_util.tree_leaves(like))
    if n <= DENSE_MAX_UNKNOWNS:
        return dense_factor(apply, coarsest, like, singular=singular)

    def smooth_solve(b):
        x = jax.tree_util.tree_map(jnp.zeros_like, b)
        x = _sweeps(ops, coarsest, x, b, sweeps // 2, False)
        return _sweeps(ops, coarsest, x, b, sweeps // 2, True)

    return smooth_solve


def _sweeps(ops: MGOps, c, x, b, n, reverse):
    # each sweep is its own loop body: fusing consecutive sweeps was 3-4x slower on CPU
    return lax.fori_loop(0, n, lambda _, xx: ops.smooth(c, xx, b, reverse), x)


def low_precision(ops: MGOps, levels: list, coarse_solve: Callable, dtype=jnp.float32) -> Callable:
    """The V-cycle as a preconditioner ``r -> z`` run in ``dtype`` (float32 by default).

    ``levels`` must already be scaled to O(1) coefficients (the caller knows which leaves are
    coefficients and which are masks). The coarsest solve stays in float64 (its Cholesky
    would lose too much at 1e6 coefficient jumps in float32); the CG around it runs in float64,
    so the solution's accuracy is unchanged: measured on the 256x128 dam break, the same CG
    iteration count and true residual as the float64 cycle, the solve about 40 % faster.
    The residual is scaled to unit max norm before the cast (no under/overflow).
    """
    # plain Python numbers in a level (grid spacings) stay as they are: weakly typed in JAX
    lo = jax.tree_util.tree_map(lambda a: a.astype(dtype) if hasattr(a, "astype") else a, levels)

    def coarse(b):
        return jax.tree_util.tree_map(lambda x: x.astype(dtype),
                                      coarse_solve(jax.tree_util.tree_map(lambda x: x.astype(jnp.float64), b)))

    def precond(r):
        leaves = jax.tree_util.tree_leaves(r)
        s = jnp.max(jnp.stack([jnp.max(jnp.abs(x)) for x in leaves]))
        s = jnp.where(s > 0, s, 1.0)
        z = vcycle(ops, lo, coarse, jax.tree_util.tree_map(lambda x: (x / s).astype(dtype), r))
        return jax.tree_util.tree_map(lambda x: x.astype(jnp.float64) * s, z)

    return precond


def preconditioner(ops: MGOps, apply: Callable, levels: list, like: Any, dtype: str = "float64",
                   scale_level: Callable | None = None, s=1.0, singular: bool = False) -> Callable:
    """One V-cycle as the CG preconditioner ``r -> z``: in float64 on ``levels`` as they are, or
    in ``dtype`` (float32) on the levels scaled by ``scale_level(level, s)`` (coefficients / s,
    masks untouched), the result scaled back by 1/s. ``apply`` assembles the coarsest operator."""
    if dtype == "float64":
        coarse = coarse_solver(ops, apply, levels[-1], like, singular=singular)
        return lambda r: vcycle(ops, levels, coarse, r)
    scaled = [scale_level(c, s) for c in levels]
    coarse = coarse_solver(ops, apply, scaled[-1], like, singular=singular)
    cycle = low_precision(ops, scaled, coarse, getattr(jnp, dtype))
    return lambda r: jax.tree_util.tree_map(lambda z: z / s, cycle(r))


def vcycle(ops: MGOps, levels: list, coarse_solve: Callable, b, level: int = 0):
    """One V-cycle for A x = b starting from x = 0 (a linear, symmetric preconditioner)."""
    c = levels[level]
    if level == len(levels) - 1:
        return coarse_solve(b)
    x = jax.tree_util.tree_map(jnp.zeros_like, b)
    x = _sweeps(ops, c, x, b, ops.pre, False)
    r = jax.tree_util.tree_map(jnp.subtract, b, ops.apply(c, x))
    ec = vcycle(ops, levels, coarse_solve, ops.restrict(c, r), level + 1)
    x = jax.tree_util.tree_map(jnp.add, x, ops.prolong(c, ec))
    # post-smoothing in reverse colour order keeps the cycle symmetric (a valid CG preconditioner)
    x = _sweeps(ops, c, x, b, ops.post, True)
    return x
