"""Boundary kinds per domain side and what each implies for the discrete operators.

``Sides`` is a tuple over axes of (lo_kind, hi_kind) strings, static under jit.
Kinds: ``no_slip``, ``free_slip``, ``open`` (atmosphere: p = 0, in/outflow, stress free),
``inlet`` (a no-slip wall through which a prescribed normal velocity enters), ``axis``
(r = 0 of an axisymmetric grid: u_r = 0, symmetric u_z), ``periodic`` (both sides of an
axis; the last face along that axis is the first one again), ``friction`` (a wall with Coulomb
friction: no viscous shear through the wall edge, a friction drag on the adjacent faces instead).
"""
from __future__ import annotations

KINDS = ("no_slip", "free_slip", "open", "inlet", "axis", "periodic", "friction")

Sides = tuple[tuple[str, str], ...]


def tangential_sign(kind: str):
    """Ghost = sign * interior for the tangential velocity: -1 makes it vanish on the wall;
    None: periodic (ghost from the other end)."""
    if kind == "periodic":
        return None
    return -1.0 if kind in ("no_slip", "inlet") else 1.0


def wall_pair(wall, d: int, e: int):
    """(lo, hi) tangential velocity u_d (m/s) on the two sides of axis e, from ``wall``: None (every
    side at rest) or a per-component tuple of per-axis entries, each None or (lo, hi) with None or
    a value broadcastable to one layer of u_d across axis e."""
    return None if wall is None else wall[d][e]


def periodic_axes(sides: "Sides") -> tuple[bool, ...]:
    return tuple(lo == "periodic" for lo, _ in sides)


def pressure_dirichlet(kind: str) -> bool:
    return kind == "open"


def all_neumann(sides: Sides) -> bool:
    return not any(pressure_dirichlet(k) for pair in sides for k in pair)


def default_sides(ndim: int, axisymmetric: bool = False, lo0: float = 1.0) -> Sides:
    s = [("no_slip", "no_slip") for _ in range(ndim)]
    if axisymmetric and lo0 == 0.0:
        s[0] = ("axis", "no_slip")
    return tuple(s)
