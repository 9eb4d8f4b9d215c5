"""Probes against analytic fields, spec validation, and the CSV writer."""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from slidewave.grid.mac import Grid
from slidewave.probes import ProbeWriter, make_probe, read_probe_csv

COMPS = ["water", "slide", "air"]
G2 = Grid((20, 16), (0.0, 0.0), (1.0, 0.4))          # dx 0.05, dz 0.025
G3 = Grid((8, 6, 10), (0.0, -0.3, 0.0), (0.8, 0.3, 0.5))  # dx 0.1 dy 0.1 dz 0.05
GA = Grid((20, 10), (0.0, 0.0), (0.5, 0.2), axisymmetric=True)


def smeared(surface, z, width):
    """Volume fraction linear across the interface (so linear interpolation is exact)."""
    return np.clip(0.5 + (surface - z) / width, 0.0, 1.0)


# ---------------------------------------------------------------------------------- point
@pytest.mark.parametrize("grid", [G2, G3, GA], ids=["2d", "3d", "axisym"])
def test_point_probe_linear_field_exact(grid):
    mesh = grid.mesh()
    coef = np.array([1.5, -2.0, 0.75][: grid.ndim])
    lin = 3.0 + sum(c * m for c, m in zip(coef, mesh))
    u = np.stack([2.0 * m - 1.0 for m in mesh])
    # a point strictly inside the centre lattice, not on a centre
    at = [lo + (0.37 + 0.13 * d) * (hi - lo) + 0.31 * dx
          for d, (lo, hi, dx) in enumerate(zip(grid.lo, grid.hi, grid.dx))]
    p = make_probe({"type": "point", "name": "pt", "at": at, "fields": ["p", "u"]}, grid, COMPS)
    names = ("r", "z") if grid.axisymmetric else (("x", "z") if grid.ndim == 2 else ("x", "y", "z"))
    assert p.columns == ["p"] + [f"u_{a}" for a in names]
    (row,) = p.sample({"p": lin, "u": u}, 0.5)
    assert row[0] == 0.5
    assert row[1] == pytest.approx(3.0 + float(coef @ np.array(at)), abs=1e-12)
    assert np.allclose(row[2:], 2.0 * np.array(at) - 1.0, atol=1e-12, rtol=0)
    assert p.final_value == row[1:]


def test_point_probe_near_wall_uses_nearest_layer():
    X, Z = G2.mesh()
    f = {"p": X + 10 * Z}
    p = make_probe({"type": "point", "name": "w", "at": [0.01, 0.2], "fields": ["p"]}, G2, COMPS)
    (row,) = p.sample(f, 0.0)
    assert row[1] == pytest.approx(G2.centers(0)[0] + 10 * 0.2, abs=1e-12)  # x clamped to 1st centre


# ---------------------------------------------------------------------------------- gauge
@pytest.mark.parametrize("h", [0.2371, 0.2375, 0.25])  # inside a cell, on a centre, on a face
def test_gauge_flat_surface_subcell(h):
    X, Z = G2.mesh()
    f = {"alpha.water": smeared(h, Z, 2 * G2.dx[1])}
    g = make_probe({"type": "gauge", "name": "P1", "x": 0.43, "component": "water", "level": 0.2},
                   G2, COMPS)
    (row,) = g.sample(f, 1.0)
    assert row[1] == pytest.approx(h - 0.2, abs=1e-12)
    # a sharp step whose edge is a cell face is found exactly too
    sharp = {"alpha.water": (Z < 0.25).astype(float)}
    assert g.sample(sharp, 1.0)[0][1] == pytest.approx(0.05, abs=1e-12)


def test_gauge_tilted_surface_2d_and_3d():
    X, Z = G2.mesh()
    zs = lambda x: 0.21 + 0.03 * x  # noqa: E731
    f = {"alpha.water": smeared(zs(X), Z, 3 * G2.dx[1])}
    for x in (0.137, 0.5, 0.8613):
        g = make_probe({"type": "gauge", "name": "g", "x": x, "level": 0.2}, G2, COMPS)
        assert g.sample(f, 0.0)[0][1] == pytest.approx(zs(x) - 0.2, abs=1e-12)
    X, Y, Z = G3.mesh()
    zs3 = lambda x, y: 0.27 + 0.02 * x - 0.03 * y  # noqa: E731
    f3 = {"alpha.water": smeared(zs3(X, Y), Z, 3 * G3.dx[2])}
    g = make_probe({"type": "gauge", "name": "g", "x": [0.333, 0.071], "level": 0.25}, G3, COMPS)
    assert g.sample(f3, 0.0)[0][1] == pytest.approx(zs3(0.333, 0.071) - 0.25, abs=1e-12)


def test_gauge_ignores_droplets_and_handles_dry_and_layers():
    X, Z = G2.mesh()
    h = 0.2137
    a = smeared(h, Z, 2 * G2.dx[1])
    g = make_probe({"type": "gauge", "name": "g", "x": 0.5, "level": 0.2}, G2, COMPS)
    base = g.sample({"alpha.water": a}, 0)[0][1]
    drop = a.copy()
    drop[:, 13] = 1.0  # a one-cell wet layer well above the surface (separated by dry cells)
    assert g.sample({"alpha.water": drop}, 0)[0][1] == pytest.approx(base, abs=1e-15)
    drop[:, 14] = 0.9  # two cells thick: still a droplet with the default max_droplet_cells=2
    assert g.sample({"alpha.water": drop}, 0)[0][1] == pytest.approx(base, abs=1e-15)
    thick = a.copy()
    thick[:, 11:14] = 1.0  # three cells: water above an air pocket counts (max z rule)
    assert g.sample({"alpha.water": thick}, 0)[0][1] == pytest.approx(G2.nodes(1)[14] - 0.2, abs=1e-12)
    strict = make_probe({"type": "gauge", "name": "g", "x": 0.5, "level": 0.2, "max_droplet_cells": 0},
                        G2, COMPS)
    assert strict.sample({"alpha.water": drop}, 0)[0][1] > base  # no droplet filter
    # water standing on a slide layer: the body need not touch the bottom
    over_slide = a.copy()
    over_slide[:, :3] = 0.0
    assert g.sample({"alpha.water": over_slide}, 0)[0][1] == pytest.approx(base, abs=1e-15)
    assert math.isnan(g.sample({"alpha.water": np.zeros(G2.shape)}, 0)[0][1])
    full = np.ones(G2.shape)
    assert g.sample({"alpha.water": full}, 0)[0][1] == pytest.approx(0.4 - 0.2, abs=1e-12)


# ---------------------------------------------------------------------------------- extent
def test_extent_of_box_is_its_edge():
    X, Z = G2.mesh()
    box = ((X > 0.2) & (X < 0.65) & (Z < 0.1)).astype(float)  # edges on faces
    f = {"alpha.slide": box}

    def val(**kw):
        return make_probe({"type": "extent", "name": "e", "component": "slide", **kw}, G2, COMPS).sample(f, 0)[0][1]

    assert val(axis="x", mode="max") == pytest.approx(0.65, abs=1e-12)
    assert val(axis="x", mode="min") == pytest.approx(0.2, abs=1e-12)
    assert val(axis="z") == pytest.approx(0.1, abs=1e-12)  # pile height
    assert val(axis="z", mode="min") == pytest.approx(0.0, abs=1e-12)  # touches the bottom wall
    assert val(axis="x", at=0.05) == pytest.approx(0.65, abs=1e-12)
    assert math.isnan(val(axis="x", at=0.3))  # above the box
    assert val(axis="z", at=0.4) == pytest.approx(0.1, abs=1e-12)
    p = make_probe({"type": "extent", "name": "e", "component": "slide", "axis": "x"}, G2, COMPS)
    assert p.columns == ["x_max"]


def test_extent_subcell_and_3d_and_axisym():
    X, Z = G2.mesh()
    front = 0.6137
    f = {"alpha.slide": smeared(front, X, 2 * G2.dx[0]) * (Z < 0.1)}
    p = make_probe({"type": "extent", "name": "front", "component": "slide", "axis": "x"}, G2, COMPS)
    assert p.sample(f, 0)[0][1] == pytest.approx(front, abs=1e-12)
    X, Y, Z = G3.mesh()
    box = ((X < 0.5) & (np.abs(Y) < 0.2) & (Z < 0.15)).astype(float)
    for axis, mode, expect in [("x", "max", 0.5), ("y", "min", -0.2), ("y", "max", 0.2), ("z", "max", 0.15)]:
        p = make_probe({"type": "extent", "name": "e", "component": "slide", "axis": axis, "mode": mode}, G3, COMPS)
        assert p.sample({"alpha.slide": box}, 0)[0][1] == pytest.approx(expect, abs=1e-12)
    R, Z = GA.mesh()
    cyl = ((R < 0.2) & (Z < 0.1)).astype(float)
    p = make_probe({"type": "extent", "name": "runout", "component": "slide", "axis": "r"}, GA, COMPS)
    assert p.columns == ["r_max"]
    assert p.sample({"alpha.slide": cyl}, 0)[0][1] == pytest.approx(0.2, abs=1e-12)


# ---------------------------------------------------------------------------------- integral
def test_integral_box_and_cylinder():
    X, Z = G2.mesh()
    box = ((X < 0.4) & (Z < 0.2)).astype(float)
    p = make_probe({"type": "integral", "name": "V", "component": "water"}, G2, COMPS)
    assert p.units == ["m^2"]
    assert p.sample({"alpha.water": box}, 0)[0][1] == pytest.approx(0.4 * 0.2, rel=1e-12)
    X, Y, Z = G3.mesh()
    box3 = ((X < 0.4) & (Y > -0.1) & (Z < 0.2)).astype(float) * 0.5
    p3 = make_probe({"type": "integral", "name": "V", "component": "water"}, G3, COMPS)
    assert p3.sample({"alpha.water": box3}, 0)[0][1] == pytest.approx(0.5 * 0.4 * 0.4 * 0.2, rel=1e-12)
    R, Z = GA.mesh()
    r0, h0 = 0.2, 0.1
    cyl = ((R < r0) & (Z < h0)).astype(float)
    pa = make_probe({"type": "integral", "name": "V", "component": "slide"}, GA, COMPS)
    assert pa.units == ["m^3"]
    assert pa.sample({"alpha.slide": cyl}, 0)[0][1] == pytest.approx(math.pi * r0 ** 2 * h0, rel=1e-12)


def test_integral_weighs_cut_cells_by_their_open_volume():
    """Around an embedded ramp alpha is a fraction of each cell's open volume: water filling
    every open cell integrates to the open area (the triangle's complement), not to the domain's."""
    from slidewave.grid.embedded import solid_fractions

    ramp = {"shape": "polygon", "points": [[0.0, 0.0], [0.7, 0.0], [0.0, 0.3]]}
    o = solid_fractions(G2, [ramp])[0]
    full = (o > 0).astype(float)
    p = make_probe({"type": "integral", "name": "V", "component": "water"}, G2, COMPS, open_frac=o)
    assert p.sample({"alpha.water": full}, 0)[0][1] == pytest.approx(1.0 * 0.4 - 0.5 * 0.7 * 0.3, rel=1e-12)


def test_integral_kinetic_energy_against_analytic_fields():
    """0.5 rho_c sum(alpha |u|^2 dV): a uniform stream over a box (2D), and a linear radial
    velocity u_r = r over a cylinder (axisymmetric: pi rho h0 int_0^r0 r^3 dr; the cells sum
    r_c^3 dr, the midpoint rule, whose error for a cubic is exactly dr^2 r0^2 / 8)."""
    X, Z = G2.mesh()
    box = ((X < 0.4) & (Z < 0.2)).astype(float)
    u = np.stack([np.full(G2.shape, 2.0), np.full(G2.shape, -1.0)])
    p = make_probe({"type": "integral", "name": "E", "component": "water", "quantity": "kinetic_energy"},
                   G2, COMPS, {"water": 1000.0, "slide": 1500.0, "air": 1.0})
    assert p.columns == ["kinetic_energy"] and p.units == ["J/m"]
    assert p.sample({"alpha.water": box, "u": u}, 0)[0][1] == pytest.approx(0.5 * 1000.0 * 5.0 * 0.4 * 0.2, rel=1e-12)
    R, Z = GA.mesh()
    r0, h0 = 0.2, 0.1
    cyl = ((R < r0) & (Z < h0)).astype(float)
    pa = make_probe({"type": "integral", "name": "E", "component": "slide", "quantity": "kinetic_energy"},
                    GA, COMPS, {"slide": 1500.0})
    assert pa.units == ["J"]
    e = pa.sample({"alpha.slide": cyl, "u": np.stack([R, np.zeros_like(R)])}, 0)[0][1]
    dr = GA.dx[0]
    assert e == pytest.approx(math.pi * 1500.0 * h0 * (r0 ** 4 / 4 - dr ** 2 * r0 ** 2 / 8), rel=1e-12)
    # the volume default is unchanged by the new key
    pv = make_probe({"type": "integral", "name": "V", "component": "slide", "quantity": "volume"}, GA, COMPS)
    assert pv.columns == ["volume"] and pv.sample({"alpha.slide": cyl}, 0)[0][1] == pytest.approx(math.pi * r0 ** 2 * h0, rel=1e-12)


def test_integral_of_several_components_sums_them_each_with_its_density():
    """Water (1000 kg/m3) in a box and a slide (1500 kg/m3) beside it, both moving at (2, -1)
    m/s: the volume, kinetic and potential energy of ["water", "slide"] are those of the two
    boxes, each component with its own density; one component alone is unchanged."""
    X, Z = G2.mesh()
    water = ((X < 0.4) & (Z < 0.2)).astype(float)
    slide = ((X >= 0.4) & (X < 0.6) & (Z < 0.1)).astype(float)
    f = {"alpha.water": water, "alpha.slide": slide, "u": np.stack([np.full(G2.shape, 2.0), np.full(G2.shape, -1.0)])}
    dens = {"water": 1000.0, "slide": 1500.0, "air": 1.0}
    spec = {"type": "integral", "name": "I", "component": ["water", "slide"]}
    make = lambda q: make_probe({**spec, "quantity": q}, G2, COMPS, dens, (0.0, -9.81))
    Vw, Vs = 0.4 * 0.2, 0.2 * 0.1
    assert make("volume").sample(f, 0)[0][1] == pytest.approx(Vw + Vs, rel=1e-12)
    assert make("kinetic_energy").sample(f, 0)[0][1] == pytest.approx(0.5 * 5.0 * (1000.0 * Vw + 1500.0 * Vs), rel=1e-12)
    assert make("potential_energy").sample(f, 0)[0][1] == pytest.approx(9.81 * (1000.0 * Vw * 0.1 + 1500.0 * Vs * 0.05), rel=1e-12)
    one = make_probe({"type": "integral", "name": "I", "component": "slide", "quantity": "kinetic_energy"}, G2, COMPS, dens)
    assert one.sample(f, 0)[0][1] == pytest.approx(0.5 * 5.0 * 1500.0 * Vs, rel=1e-12)


def test_integral_potential_energy_against_analytic_fields():
    """-rho_c sum(alpha (g . x_c) dV): rho g V z_centroid for a box (2D) and a cylinder
    (axisymmetric); cell-centre heights are exact for fractions that are 0 or 1 per cell."""
    X, Z = G2.mesh()
    box = ((X < 0.4) & (Z < 0.2)).astype(float)
    p = make_probe({"type": "integral", "name": "P", "component": "water", "quantity": "potential_energy"},
                   G2, COMPS, {"water": 1000.0}, (0.0, -9.81))
    assert p.columns == ["potential_energy"] and p.units == ["J/m"]
    assert p.sample({"alpha.water": box}, 0)[0][1] == pytest.approx(1000.0 * 9.81 * 0.4 * 0.2 * 0.1, rel=1e-12)
    R, Z = GA.mesh()
    r0, h0 = 0.2, 0.1
    cyl = ((R < r0) & (Z < h0)).astype(float)
    pa = make_probe({"type": "integral", "name": "P", "component": "slide", "quantity": "potential_energy"},
                    GA, COMPS, {"slide": 1500.0}, (0.0, -9.81))
    assert pa.sample({"alpha.slide": cyl}, 0)[0][1] == pytest.approx(1500.0 * 9.81 * math.pi * r0 ** 2 * h0 * h0 / 2, rel=1e-12)


@pytest.mark.parametrize("quantity", ["kinetic_energy", "potential_energy"])
def test_integral_energy_needs_the_density(quantity):
    with pytest.raises(ValueError, match="'quantity'.*density"):
        make_probe({"type": "integral", "name": "E", "component": "water", "quantity": quantity}, G2, COMPS)


# ---------------------------------------------------------------------------------- line
def test_line_probe_profile():
    X, Z = G2.mesh()
    f = {"p": 2.0 * X + Z, "u": np.stack([X, -Z])}
    p = make_probe({"type": "line", "name": "S1", "start": [0.1, 0.05], "end": [0.7, 0.35], "n": 7,
                    "fields": ["p", "u"]}, G2, COMPS)
    assert p.columns == ["s", "p", "u_x", "u_z"]
    rows = np.array(p.sample(f, 0.25))
    assert rows.shape == (7, 5) and np.all(rows[:, 0] == 0.25)
    lam = np.linspace(0, 1, 7)
    x, z = 0.1 + 0.6 * lam, 0.05 + 0.3 * lam
    assert np.allclose(rows[:, 1], lam * math.hypot(0.6, 0.3), atol=1e-14)
    assert np.allclose(rows[:, 2], 2 * x + z, atol=1e-12)
    assert np.allclose(rows[:, 3], x, atol=1e-12) and np.allclose(rows[:, 4], -z, atol=1e-12)
    assert len(p.final_value) == 7 and p.final_value[0][0] == 0.0


def test_gauge_and_extent_of_several_components_see_them_together():
    """Fractions summed over the listed components. A slide layer lying on the water (water up
    to 0.2137 m, slide from there to 0.2612 m): a gauge of ["water", "slide"] reads the slide's
    top, a gauge of water alone the water's. A water column (x < 0.3) pushing a slide block
    (0.3 < x < 0.6): the extent of both reaches the block's front, of water alone 0.3."""
    X, Z = G2.mesh()
    w = smeared(0.2137, Z, 2 * G2.dx[1])
    f = {"alpha.water": w, "alpha.slide": smeared(0.2612, Z, 2 * G2.dx[1]) - w}
    both = make_probe({"type": "gauge", "name": "g", "x": 0.3, "component": ["water", "slide"],
                       "level": 0.2}, G2, COMPS)
    water = make_probe({"type": "gauge", "name": "g", "x": 0.3, "level": 0.2}, G2, COMPS)
    assert both.sample(f, 0.0)[0][1] == pytest.approx(0.2612 - 0.2, abs=1e-12)
    assert water.sample(f, 0.0)[0][1] == pytest.approx(0.2137 - 0.2, abs=1e-12)
    front = lambda x0: np.clip(0.5 + (x0 - X) / G2.dx[0], 0.0, 1.0)  # linear across x = x0
    low = Z < 0.1
    f = {"alpha.water": front(0.3) * low, "alpha.slide": (front(0.6) - front(0.3)) * low}
    spec = {"type": "extent", "name": "e", "axis": "x", "at": G2.centers(1)[2]}
    assert make_probe({**spec, "component": ["slide", "water"]}, G2, COMPS).sample(f, 0.0)[0][1] == \
        pytest.approx(0.6, abs=1e-12)
    assert make_probe({**spec, "component": "water"}, G2, COMPS).sample(f, 0.0)[0][1] == \
        pytest.approx(0.3, abs=1e-12)


# ---------------------------------------------------------------------------------- specs
@pytest.mark.parametrize("spec,key", [
    ({"type": "point", "name": "a", "at": [0.5]}, "at"),
    ({"type": "point", "name": "a", "at": [0.5, 9.0]}, "at"),
    ({"type": "point", "name": "a", "at": [0.5, 0.1], "fields": ["alpha.mud"]}, "fields"),
    ({"type": "point", "name": "a", "at": [0.5, 0.1], "fields": []}, "fields"),
    ({"type": "gauge", "name": "g"}, "x"),
    ({"type": "gauge", "name": "g", "x": 0.5, "component": "oil"}, "component"),
    ({"type": "gauge", "name": "g", "x": 0.5, "level": "deep"}, "level"),
    ({"type": "gauge", "name": "g", "x": 0.5, "component": ["water", "oil"]}, "component"),
    ({"type": "gauge", "name": "g", "x": 0.5, "component": ["water", "water"]}, "component"),
    ({"type": "extent", "name": "e", "component": [], "axis": "x"}, "component"),
    ({"type": "integral", "name": "i", "component": ["water", "mud"]}, "component"),
    ({"type": "line", "name": "l", "start": [0, 0], "end": [1, 0.4], "n": 1}, "n"),
    ({"type": "extent", "name": "e", "component": "slide", "axis": "w"}, "axis"),
    ({"type": "extent", "name": "e", "component": "slide", "axis": "x", "mode": "mean"}, "mode"),
    ({"type": "integral", "name": "i", "component": "water", "colour": "red"}, "colour"),
    ({"type": "integral", "name": "bad name"}, "name"),
    ({"type": "integral", "name": "i", "component": "water", "quantity": "mass"}, "quantity"),
    ({"type": "spectrum", "name": "s"}, "type"),
])
def test_bad_specs_raise_one_line_naming_the_key(spec, key):
    with pytest.raises(ValueError) as e:
        make_probe(spec, G2, COMPS)
    msg = str(e.value)
    assert f"'{key}'" in msg and "\n" not in msg


def test_missing_field_at_sample_time():
    p = make_probe({"type": "point", "name": "a", "at": [0.5, 0.1], "fields": ["nu"]}, G2, COMPS)
    with pytest.raises(ValueError, match="'nu'"):
        p.sample({"p": np.zeros(G2.shape)}, 0.0)


# ---------------------------------------------------------------------------------- writer
def _probes():
    return [make_probe({"type": "gauge", "name": "P1", "x": 0.5, "level": 0.2}, G2, COMPS),
            make_probe({"type": "integral", "name": "V", "component": "water"}, G2, COMPS),
            make_probe({"type": "line", "name": "S1", "start": [0.2, 0.0], "end": [0.2, 0.4], "n": 4,
                        "fields": ["alpha.water"]}, G2, COMPS)]


def _fields_at(t):
    X, Z = G2.mesh()
    return {"alpha.water": smeared(0.2 + 0.01 * t, Z, 2 * G2.dx[1])}


def test_probe_writer_csv_flush_and_restart(tmp_path):
    times = [0.0, 0.1, 0.2, 0.30000000000000004, 0.4]
    with ProbeWriter(tmp_path, _probes()) as pw:
        for t in times[:3]:
            pw.sample(_fields_at(t), t)
        assert read_probe_csv(tmp_path / "probes" / "P1.csv")[1] == []  # buffered, not yet flushed
        pw.flush()
        for t in times[3:]:
            pw.sample(_fields_at(t), t)
        finals = pw.final_values()
    with open(tmp_path / "probes" / "P1.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["t", "eta"]
    assert [float(r[0]) for r in rows[1:]] == times
    assert np.allclose([float(r[1]) for r in rows[1:]], 0.01 * np.array(times), atol=1e-12)
    header, lrows = read_probe_csv(tmp_path / "probes" / "S1.csv")
    assert header == ["t", "s", "alpha.water"] and len(lrows) == 4 * len(times)
    assert finals["P1"] == pytest.approx(0.004, abs=1e-12)
    assert isinstance(finals["V"], float) and len(finals["S1"]) == 4

    # simulate a torn last line (OS crash mid-append), then restart at t = 0.2
    with open(tmp_path / "probes" / "P1.csv", "a") as f:
        f.write("0.5,0.00")
    probes = _probes()
    pw = ProbeWriter(tmp_path, probes, restart_time=0.2)
    h, kept = read_probe_csv(tmp_path / "probes" / "P1.csv")
    assert [r[0] for r in kept] == [0.0, 0.1, 0.2]
    assert (tmp_path / "probes" / "P1.csv").read_text().endswith("\n")
    assert probes[0].final_value == pytest.approx(0.002, abs=1e-12)  # restored from the CSV
    assert len(probes[2].final_value) == 4
    assert len(read_probe_csv(tmp_path / "probes" / "S1.csv")[1]) == 12
    pw.sample(_fields_at(0.25), 0.25)
    pw.close()
    assert [r[0] for r in read_probe_csv(tmp_path / "probes" / "P1.csv")[1]] == [0.0, 0.1, 0.2, 0.25]

    # changed columns refuse to restart; duplicate names are refused
    changed = [make_probe({"type": "point", "name": "P1", "at": [0.5, 0.1], "fields": ["p"]}, G2, COMPS)]
    with pytest.raises(ValueError, match="columns"):
        ProbeWriter(tmp_path, changed, restart_time=0.1)
    with pytest.raises(ValueError, match="unique"):
        ProbeWriter(tmp_path, _probes() + _probes()[:1])


def test_extent_contiguous_ignores_detached_blobs():
    """A pile from x = 0 to 0.3 m and a detached blob near 0.45 m on the base: the plain extent
    reports the blob, contiguous = true the pile's edge (interpolated in the partial cell)."""
    from slidewave.grid.mac import Grid
    from slidewave.probes.core import ExtentProbe, longest_run_only

    g = Grid((50, 10), (0.0, 0.0), (0.5, 0.1))
    a = np.zeros(g.shape)
    a[:30, :3] = 1.0
    a[30, :3] = 0.5  # the crossing is at the centre of cell 30: x = 0.305
    a[44:46, 0] = 0.8  # the blob
    plain = ExtentProbe("r", g, "sand", 0, "max", at=(0.005,))
    main = ExtentProbe("r", g, "sand", 0, "max", at=(0.005,), contiguous=True)
    assert plain.value(a) > 0.45
    assert abs(main.value(a) - 0.305) < 1e-12
    line = np.array([[0.0, 0.9, 0.9, 0.2, 0.0, 0.7, 0.0]])
    assert np.array_equal(longest_run_only(line, 0.5), [[0.0, 0.9, 0.9, 0.2, 0.0, 0.0, 0.0]])
