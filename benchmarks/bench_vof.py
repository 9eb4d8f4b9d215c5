"""Timing of the geometric VOF step (``slidewave.numerics.vof.advect_vof``), CPU float64.

Usage: python benchmarks/bench_vof.py [--repeat 7] [--steps 40]

For each case: the first call (tracing + XLA compilation + one step), the median of 5 x
``--repeat`` separate calls, and the time per step of a ``lax.fori_loop`` of ``--steps`` steps
inside one jit (how a time loop uses it), median and minimum over ``--repeat`` runs, wall clock
and process CPU time (XLA may use both cores).
Cases: 256x128 planar with 1 and 2 components, 256x128 axisymmetric, 48^3 with 1 component.
The velocity is a vortex from a node streamfunction (discretely divergence-free), the field a
disk / sphere of radius a quarter of the box; dt gives a face CFL of 0.3.
On a shared machine, compare the minima.
"""
from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

import slidewave  # noqa: F401  (float64)
from slidewave.grid.mac import Grid
from slidewave.numerics.vof import advect_vof


def _case(grid: Grid, m: int):
    L = [h - l for l, h in zip(grid.lo, grid.hi)]
    ctr = [l + 0.5 * x for l, x in zip(grid.lo, L)]
    X = grid.mesh()
    r = np.sqrt(sum((x - c) ** 2 for x, c in zip(X, ctr)))
    ball = np.clip((0.25 * min(L) - r) / grid.dx[0] + 0.5, 0.0, 1.0)
    alpha = np.stack([ball * (k + 1) / (m + 1) for k in range(m)])
    # vortex in the (0, 1) plane: psi = sin(pi x / Lx) sin(pi y / Ly), uniform along axis 2
    nx, ny = (np.sin(np.pi * (grid.nodes(d) - grid.lo[d]) / L[d]) for d in (0, 1))
    psi = nx[:, None] * ny[None, :]
    u0 = np.diff(psi, axis=1) / grid.dx[1]
    u1 = -np.diff(psi, axis=0) / grid.dx[0]
    if grid.ndim == 3:
        nz = grid.shape[2]
        u = (np.repeat(u0[:, :, None], nz, 2), np.repeat(u1[:, :, None], nz, 2),
             np.zeros(grid.face_shape(2)))
    else:
        u = (u0, u1)
    umax = max(float(np.abs(x).max()) for x in u)
    dt = 0.3 * min(grid.dx) / umax
    return jnp.asarray(alpha), tuple(jnp.asarray(x) for x in u), dt


def bench(grid: Grid, m: int, repeat: int, steps: int):
    alpha, u, dt = _case(grid, m)
    t0 = time.perf_counter()
    jax.block_until_ready(advect_vof(alpha, u, dt, grid, 0))
    first = time.perf_counter() - t0
    single = []
    for i in range(5 * repeat):  # separate calls from Python (includes dispatch)
        t0 = time.perf_counter()
        jax.block_until_ready(advect_vof(alpha, u, dt, grid, i))
        single.append((time.perf_counter() - t0) * 1e3)

    @jax.jit
    def loop(a):
        return jax.lax.fori_loop(0, steps, lambda i, a: advect_vof(a, u, dt, grid, i)[0], a)

    jax.block_until_ready(loop(alpha))
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        jax.block_until_ready(loop(alpha))
        wall.append((time.perf_counter() - t0) / steps * 1e3)
        cpu.append((time.process_time() - c0) / steps * 1e3)
    name = f"{'x'.join(map(str, grid.shape))}{' axi' if grid.axisymmetric else ''} m={m}"
    print(f"{name:>16}: first call {first:5.2f} s | single calls median {np.median(single):6.2f} ms"
          f" | in a loop: wall median {np.median(wall):6.2f} min {min(wall):6.2f} ms,"
          f" cpu median {np.median(cpu):6.2f} ms")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--steps", type=int, default=40)
    a = p.parse_args()
    bench(Grid((256, 128), (0.0, 0.0), (2.0, 1.0)), 1, a.repeat, a.steps)
    bench(Grid((256, 128), (0.0, 0.0), (2.0, 1.0)), 2, a.repeat, a.steps)
    bench(Grid((256, 128), (0.0, 0.0), (2.0, 1.0), axisymmetric=True), 1, a.repeat, a.steps)
    bench(Grid((48, 48, 48), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)), 1, max(3, a.repeat // 2),
          max(4, a.steps // 8))


if __name__ == "__main__":
    main()
