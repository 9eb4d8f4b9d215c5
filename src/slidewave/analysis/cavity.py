"""Lid-driven cavity: centre-line profiles and the reference table of Ghia, Ghia & Shin (1982).

The cavity is the unit square with the lid at the top moving at U along +x; u lives on the
x-faces, v on the y-faces of the MAC grid (m/s).
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline


def centre_lines(grid, u, lid: float = 1.0):
    """(u_of_y, v_of_x): cubic splines of u on the vertical centre line x = 1/2 (through the face
    values at the cell centres' heights and the walls: 0 below, the lid speed above) and of v on
    the horizontal centre line y = 1/2. Needs an even cell count along each axis."""
    nx, ny = grid.shape
    if nx % 2 or ny % 2:
        raise ValueError(f"centre lines need even cell counts, got {grid.shape}")
    uu = np.asarray(u[0])[nx // 2]
    vv = np.asarray(u[1])[:, ny // 2]
    y0, y1 = grid.lo[1], grid.hi[1]
    x0, x1 = grid.lo[0], grid.hi[0]
    su = CubicSpline(np.r_[y0, grid.centers(1), y1], np.r_[0.0, uu, lid])
    sv = CubicSpline(np.r_[x0, grid.centers(0), x1], np.r_[0.0, vv, 0.0])
    return su, sv


def extrema(su, sv, n: int = 2001):
    """(min u on x = 1/2, max v on y = 1/2, min v on y = 1/2) of the splines (m/s)."""
    s = np.linspace(0.0, 1.0, n)
    return float(su(s).min()), float(sv(s).max()), float(sv(s).min())


def read_ghia(path: Path, re: int) -> dict:
    """{"u": (y, u), "v": (x, v)} of Ghia et al.'s Tables I and II at Reynolds number ``re``,
    walls included, from ``validation/data/ghia_1982.csv``."""
    rows = [r for r in csv.DictReader(line for line in Path(path).read_text().splitlines()
                                      if not line.startswith("#")) if int(r["re"]) == re]
    if not rows:
        raise ValueError(f"no Ghia et al. data for Re = {re} in {path}")
    out = {}
    for line in ("u", "v"):
        pts = sorted((float(r["pos"]), float(r["value"])) for r in rows if r["line"] == line)
        out[line] = (np.array([p for p, _ in pts]), np.array([v for _, v in pts]))
    return out


def ghia_errors(su, sv, table: dict):
    """(u errors at Ghia's points, v errors at Ghia's points), walls excluded (m/s)."""
    (y, ug), (x, vg) = table["u"], table["v"]
    iu = (y > 0) & (y < 1)
    iv = (x > 0) & (x < 1)
    return su(y[iu]) - ug[iu], sv(x[iv]) - vg[iv]
