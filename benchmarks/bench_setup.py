"""Set-up-time geometry (NumPy, once per run): cut cells, fill fractions, initial regions.

Usage: python benchmarks/bench_setup.py [--repeat 5]

Median and minimum wall time over ``--repeat`` calls of
- ``embed`` of a 30 deg ramp polygon on 256x128 (open fractions, apertures, walls);
- ``fill_fraction`` of an L-shaped polygon on 256x128;
- ``fill_fraction`` of a tilted plane on 64^3;
- ``open_fill_fraction`` of a 4 cm layer drawn on a 35 deg ramp on 256x128 (the cut cells under
  it are sampled) and of the half-space above a tilted plane on 64^3 (every cut cell sampled).
These ran as a timed test (< 1 s) until 2026-12-18; timings belong here, not in tests.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import slidewave  # noqa: F401  (float64)
from slidewave.grid.embedded import embed, open_fill_fraction, solid_fractions
from slidewave.grid.mac import Grid
from slidewave.grid.regions import fill_fraction

T30 = np.tan(np.pi / 6)
RAMP = [[-0.5, -0.5], [2.5, -0.5], [2.5, 0.1], [1.9, 0.1], [0.1, 0.1 + 1.8 * T30], [-0.5, 0.1 + 1.8 * T30]]
L_SHAPE = [[0.1, 0.1], [1.3, 0.1], [1.3, 0.4], [0.55, 0.4], [0.55, 0.8], [0.1, 0.8]]


def timed(fn, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), float(np.min(ts))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    g2 = Grid((256, 128), (0.0, 0.0), (2.0, 1.0))
    g3 = Grid((64, 64, 64), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    ramp35 = {"shape": "polygon", "points": [[0.0, 0.0], [1.2, 0.0], [0.0, 0.84]]}
    layer = {"shape": "polygon", "points": [[0.1, 0.77], [0.9, 0.21], [0.9, 0.25], [0.1, 0.81]]}
    o2 = solid_fractions(g2, [ramp35])[0]
    f2 = fill_fraction(g2, layer)
    plane = {"shape": "plane", "point": [0.5, 0.4, 0.3], "normal": [0.3, 0.2, 1.0]}
    above = {"shape": "plane", "point": [0.5, 0.4, 0.3], "normal": [-0.3, -0.2, -1.0]}
    o3 = solid_fractions(g3, [plane])[0]
    f3 = fill_fraction(g3, above)
    cases = [
        ("embed ramp, 256x128", lambda: embed(g2, {"shape": "polygon", "points": RAMP})),
        ("fill_fraction L-shape, 256x128", lambda: fill_fraction(g2, {"shape": "polygon", "points": L_SHAPE})),
        ("fill_fraction tilted plane, 64^3", lambda: fill_fraction(g3, {"shape": "plane", "point": [0.3, 0.2, 0.25],
                                                                         "normal": [1, 2, 3]})),
        (f"open_fill_fraction layer on a ramp, 256x128 ({int(np.sum((o2 > 0) & (o2 < 1) & (f2 > 0) & (f2 < 1)))} "
         "cells cut by both)", lambda: open_fill_fraction(g2, layer, [ramp35], f2, o2)),
        (f"open_fill_fraction above a tilted plane, 64^3 ({int(np.sum((o3 > 0) & (o3 < 1) & (f3 > 0) & (f3 < 1)))} "
         "cells cut by both)", lambda: open_fill_fraction(g3, above, [plane], f3, o3)),
    ]
    print(f"{'case':<70} {'median s':>9} {'min s':>9}")
    for name, fn in cases:
        med, mn = timed(fn, args.repeat)
        print(f"{name:<70} {med:9.3f} {mn:9.3f}")


if __name__ == "__main__":
    main()
