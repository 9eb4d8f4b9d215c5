"""slidewave: multiphase Navier-Stokes for granular landslides and landslide tsunamis.

Numerics in JAX with float64 enabled on import (the solvers rely on it).
"""
import jax

jax.config.update("jax_enable_x64", True)

__version__ = "0.1.0"


def examples_dir():
    """Folder of the example case files shipped with the package."""
    from pathlib import Path

    return Path(__file__).parent / "examples"
