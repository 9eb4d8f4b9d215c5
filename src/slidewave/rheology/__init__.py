"""Granular rheology library (M2, M3 closures of the thesis): pure JAX functions, float64.

- ``kinematics``: strain rate, invariants, norm (I.8), Lode angle (I.12)
- ``yield_surfaces``: Drucker-Prager, Mohr-Coulomb, Matsuoka-Nakai as Lode-angle factors
- ``friction``: mu(I), mu(J), Barker & Gray regularised mu(I)
- ``viscosity``: the viscosity models (truncated to [nu_min, nu_max]), nu_max estimate (II.28)
- ``particle_pressure``: critical state line, phi(I), phi(J) (II.37-II.44)
- ``drag``: Kozeny-Carman drag and permeability (II.45-II.48)
- ``reference_stress``: Barodesy and the associated flow rule (I.17-I.20)
- ``registry``: models by name from case-file tables (``make_viscosity`` ...)
- ``element_test``: Table I.1; ``plots`` and ``cli``: figures and ``slidewave rheology``
"""
from .registry import RheologyError, make_drag, make_particle_pressure, make_viscosity

__all__ = ["RheologyError", "make_viscosity", "make_particle_pressure", "make_drag"]
