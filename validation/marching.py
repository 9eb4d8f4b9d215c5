"""The time loop the validation scripts share: a jitted step marched to an end time."""
from __future__ import annotations

import time

import jax
import jax.numpy as jnp


def march(model, geom, s, t_end: float, after=None):
    """Step ``model.step`` (jitted) from state s to t_end (s). The first step is timed apart: it
    compiles. ``after(s)``, if given, sees every state after a step and may return True to stop
    early. Returns (state, step infos, compile_s, wall_s of the other steps, failed: None or why)."""
    step = jax.jit(model.step)
    stop = jnp.asarray(t_end)
    t0 = time.perf_counter()
    s, info = step(s, geom, stop)
    jax.block_until_ready(s.u)
    compile_s = time.perf_counter() - t0
    infos, failed = [jax.device_get(info)], None
    t0 = time.perf_counter()
    while not (after is not None and after(s)) and float(s.t) < t_end * (1 - 1e-12):
        s, info = step(s, geom, stop)
        info = jax.device_get(info)
        infos.append(info)
        if not bool(info.finite):
            failed = f"non-finite at t = {float(s.t):.3f} s"
            break
    return s, infos, compile_s, time.perf_counter() - t0, failed
