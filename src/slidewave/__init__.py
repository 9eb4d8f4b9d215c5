"""slidewave: multiphase Navier-Stokes for granular landslides and landslide tsunamis.

Numerics in JAX with float64 enabled on import (the solvers rely on it).
"""
import os

import jax

jax.config.update("jax_enable_x64", True)


def _enable_compile_cache():
    """Persistent XLA compilation cache: a case re-run with the same grid and set-up skips most of
    its compile time (dam break 32x12: 9.7 s cold, 3.0 s warm). SLIDEWAVE_JAX_CACHE=off disables
    it; SLIDEWAVE_JAX_CACHE=/path moves it (default ~/.cache/slidewave/jax)."""
    where = os.environ.get("SLIDEWAVE_JAX_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "slidewave", "jax"))
    if where.lower() in ("off", "0", "none", ""):
        return
    try:
        os.makedirs(where, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", where)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    except Exception:  # a read-only home must not stop a run
        pass


_enable_compile_cache()

__version__ = "0.1.0"


def examples_dir():
    """Folder of the example case files shipped with the package."""
    from pathlib import Path

    return Path(__file__).parent / "examples"
