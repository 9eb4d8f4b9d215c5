"""Uniform Cartesian staggered (MAC) grid: 2D planar, 2D axisymmetric (r, z) and 3D.

Layout (the whole code base relies on it):
- cell-centred scalars have shape ``grid.shape`` = (nx, ny) or (nx, ny, nz);
- the velocity component along axis ``d`` lives on the faces normal to ``d`` and has
  shape ``grid.face_shape(d)`` (one more entry along ``d``);
- the last axis is vertical (gravity acts along it); in axisymmetric mode axis 0 is the
  radius r (lo[0] >= 0) and axis 1 is z.

Geometric weights are per radian in axisymmetric mode (cell volume r dr dz, face area r dz
or r dr); ``full_volume_factor`` (2 pi or 1) turns them into physical volumes for reports.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Grid:
    shape: tuple[int, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    axisymmetric: bool = False

    def __post_init__(self):
        if len(self.shape) not in (2, 3):
            raise ValueError("grid must be 2D or 3D")
        if not (len(self.shape) == len(self.lo) == len(self.hi)):
            raise ValueError("shape, lo, hi must have the same length")
        if self.axisymmetric and (len(self.shape) != 2 or self.lo[0] < 0):
            raise ValueError("axisymmetric grids are 2D (r, z) with r >= 0")

    def __hash__(self):  # usable as a static jit argument
        return hash((self.shape, self.lo, self.hi, self.axisymmetric))

    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def ncells(self) -> int:
        return int(np.prod(self.shape))

    @property
    def dx(self) -> tuple[float, ...]:
        return tuple((h - l) / n for l, h, n in zip(self.lo, self.hi, self.shape))

    @property
    def full_volume_factor(self) -> float:
        return 2.0 * np.pi if self.axisymmetric else 1.0

    def face_shape(self, d: int) -> tuple[int, ...]:
        s = list(self.shape)
        s[d] += 1
        return tuple(s)

    # --- coordinates (numpy, 1D per axis) -------------------------------------------
    def centers(self, d: int) -> np.ndarray:
        return self.lo[d] + (np.arange(self.shape[d]) + 0.5) * self.dx[d]

    def nodes(self, d: int) -> np.ndarray:
        return self.lo[d] + np.arange(self.shape[d] + 1) * self.dx[d]

    def mesh(self) -> tuple[np.ndarray, ...]:
        """Cell-centre coordinates as full arrays of ``shape``."""
        return tuple(np.meshgrid(*[self.centers(d) for d in range(self.ndim)], indexing="ij"))

    def face_mesh(self, d: int) -> tuple[np.ndarray, ...]:
        """Coordinates of the faces normal to axis d, arrays of ``face_shape(d)``."""
        axes = [self.nodes(k) if k == d else self.centers(k) for k in range(self.ndim)]
        return tuple(np.meshgrid(*axes, indexing="ij"))

    # --- geometric weights (numpy, broadcastable to the field shapes) ---------------
    def _expand(self, v: np.ndarray, d: int) -> np.ndarray:
        sh = [1] * self.ndim
        sh[d] = v.size
        return v.reshape(sh)

    @cached_property
    def cell_volume(self) -> np.ndarray:
        """Cell volume (m^3, per radian if axisymmetric), broadcastable to ``shape``."""
        v = float(np.prod(self.dx))
        if self.axisymmetric:
            return self._expand(self.centers(0), 0) * v * np.ones((1, 1))
        return np.full((1,) * self.ndim, v)

    def face_area(self, d: int) -> np.ndarray:
        """Area of faces normal to d (m^2, per radian if axisymmetric), broadcastable to face_shape(d)."""
        a = float(np.prod([h for k, h in enumerate(self.dx) if k != d]))
        if self.axisymmetric:
            r = self.nodes(0) if d == 0 else self.centers(0)
            return self._expand(r, 0) * a
        return np.full((1,) * self.ndim, a)

    def coarsen(self) -> "Grid":
        return Grid(tuple(n // 2 for n in self.shape), self.lo, self.hi, self.axisymmetric)

    def can_coarsen(self, min_cells: int = 4) -> bool:
        return all(n % 2 == 0 and n // 2 >= min_cells for n in self.shape)
