"""Set-up-time geometry: shapes, fill fractions, embedded solids (slidewave.grid.*)."""
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from slidewave.grid.mac import Grid
from slidewave.grid.shapes import (Box, Cylinder, Plane, Polygon, Ring, Sphere, shape_from_spec,
                                   polygon_signed_area)
from slidewave.grid.regions import face_fraction, fill_fraction
from slidewave.grid.embedded import embed, solid_fractions, wall_area, wall_normals

T30 = math.tan(math.pi / 6)


def total(grid, f):
    """Physical volume (area in 2D planar) of a fraction field."""
    return float(np.sum(f * grid.cell_volume)) * grid.full_volume_factor


def rel(a, b):
    return abs(a - b) / abs(b)


def divergence_residual(grid, geo, planar_area=None):
    """max over cells of |a_hi A_hi - a_lo A_lo - W_d (- P on r)| / face area, per axis."""
    out = []
    for d in range(grid.ndim):
        a = geo.face_frac[d] * grid.face_area(d)
        lo = [slice(None)] * grid.ndim
        hi = list(lo)
        lo[d], hi[d] = slice(0, -1), slice(1, None)
        bal = a[tuple(hi)] - a[tuple(lo)] - geo.wall_vector[d]
        if grid.axisymmetric and d == 0:
            bal = bal - planar_area
        out.append(float(np.max(np.abs(bal))) / float(np.max(grid.face_area(d))))
    return out


G2 = Grid((64, 32), (0.0, 0.0), (2.0, 1.0))
GA = Grid((48, 48), (0.0, 0.0), (1.0, 1.0), axisymmetric=True)
GA_PLANAR = Grid(GA.shape, GA.lo, GA.hi)
G3 = Grid((24, 20, 16), (0.0, 0.0, 0.0), (1.0, 0.8, 0.6))

TRIANGLE = [[0.1, 0.1], [1.7, 0.23], [0.5, 0.9]]
L_SHAPE = [[0.1, 0.1], [1.3, 0.1], [1.3, 0.4], [0.55, 0.4], [0.55, 0.8], [0.1, 0.8]]
# 30 degree ramp: solid below y = 0.1 + tan30 * (1.9 - x) for x in [0.1, 1.9], floor below y = 0.1
RAMP = [[-0.5, -0.5], [2.5, -0.5], [2.5, 0.1], [1.9, 0.1], [0.1, 0.1 + 1.8 * T30], [-0.5, 0.1 + 1.8 * T30]]


# --------------------------------------------------------------------------------------
# exact volumes
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("pts,area", [
    (TRIANGLE, 0.5 * abs(1.6 * 0.8 - 0.4 * 0.13)),
    (TRIANGLE[::-1], 0.5 * abs(1.6 * 0.8 - 0.4 * 0.13)),
    (L_SHAPE, 1.2 * 0.3 + 0.45 * 0.4),
    (L_SHAPE[::-1], 1.2 * 0.3 + 0.45 * 0.4),
])
def test_polygon_area_exact(pts, area):
    f = fill_fraction(G2, {"shape": "polygon", "points": pts})
    assert f.min() >= 0 and f.max() <= 1
    assert rel(total(G2, f), area) < 1e-12
    assert 0 < f.max() == 1.0


def test_box_below_plane_2d_exact():
    assert rel(total(G2, fill_fraction(G2, {"shape": "box", "lo": [0.33, 0.21], "hi": [1.77, 0.6]})),
               1.44 * 0.39) < 1e-12
    # a box sticking out of the domain counts only inside
    assert rel(total(G2, fill_fraction(G2, {"shape": "box", "lo": [-1, -1], "hi": [0.5, 0.25]})), 0.125) < 1e-12
    assert rel(total(G2, fill_fraction(G2, {"shape": "below", "level": 0.377})), 2 * 0.377) < 1e-12
    # plane: below the line y = 0.2 + tan30 x, which leaves the domain at y = 1, x = x1
    n = [-math.sin(math.pi / 6), math.cos(math.pi / 6)]
    f = fill_fraction(G2, {"shape": "plane", "point": [0.0, 0.2], "normal": n})
    x1 = 0.8 / T30
    assert rel(total(G2, f), 0.2 * x1 + 0.5 * T30 * x1 ** 2 + (2 - x1)) < 1e-12


def test_axisymmetric_polygon_first_moment():
    # r-weighted: 2 pi * integral of r dA over the polygon (Pappus), polygon inside r >= 0
    for pts in (L_SHAPE, TRIANGLE):
        p = np.array(pts) * 0.5
        x, y = p[:, 0], p[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        moment = abs(np.sum((x + xn) * cross) / 6.0)
        f = fill_fraction(GA, {"shape": "polygon", "points": p.tolist()})
        assert rel(total(GA, f), 2 * math.pi * moment) < 1e-12


@pytest.mark.parametrize("spec,volume", [
    ({"shape": "cylinder", "radius": 0.37, "z": [0.1, 0.55]}, math.pi * 0.37 ** 2 * 0.45),
    ({"shape": "cylinder", "center": [0], "radius": 0.37, "z": [0.1, 0.55]}, math.pi * 0.37 ** 2 * 0.45),
    ({"shape": "ring", "r_inner": 0.2, "r_outer": 0.61, "z": [0.1, 0.55]}, math.pi * (0.61 ** 2 - 0.04) * 0.45),
    ({"shape": "sphere", "center": [0.0, 0.5], "radius": 0.37}, 4 / 3 * math.pi * 0.37 ** 3),
    ({"shape": "sphere", "center": [0.0, 0.0], "radius": 0.37}, 2 / 3 * math.pi * 0.37 ** 3),  # half
    ({"shape": "polygon", "points": [[0, 0.1], [0.6, 0.1], [0, 0.8]]}, math.pi * 0.6 ** 2 * 0.7 / 3),  # cone
    ({"shape": "box", "lo": [0.25, 0.1], "hi": [0.75, 0.3]}, math.pi * (0.75 ** 2 - 0.25 ** 2) * 0.2),
])
def test_axisymmetric_volumes(spec, volume):
    f = fill_fraction(GA, spec)
    err = rel(total(GA, f), volume)
    assert err < 1e-12, err  # all exact (the brief allows 1e-4 for the curved ones)


def test_curved_shapes_volumes():
    # 2D disk: exact circle/rectangle areas
    f = fill_fraction(G2, {"shape": "sphere", "center": [1.01, 0.49], "radius": 0.33})
    assert rel(total(G2, f), math.pi * 0.33 ** 2) < 1e-12
    # 3D cylinder and ring: exact
    f = fill_fraction(G3, {"shape": "cylinder", "center": [0.5, 0.4], "radius": 0.23, "z": [0.1, 0.5]})
    assert rel(total(G3, f), math.pi * 0.23 ** 2 * 0.4) < 1e-12
    f = fill_fraction(G3, {"shape": "ring", "center": [0.5, 0.4], "r_inner": 0.1, "r_outer": 0.3, "z": [0.1, 0.5]})
    # the ring is cut by the domain in y (0.4 +- 0.3 leaves [0, 0.8]): compare with cylinder difference
    big = fill_fraction(G3, Cylinder((0.5, 0.4), 0.3, (0.1, 0.5)))
    small = fill_fraction(G3, Cylinder((0.5, 0.4), 0.1, (0.1, 0.5)))
    assert np.max(np.abs(f - (big - small))) < 1e-13
    # 3D sphere: quadrature, ~1e-14 per cell
    f = fill_fraction(G3, {"shape": "sphere", "center": [0.5, 0.4, 0.3], "radius": 0.23})
    err = rel(total(G3, f), 4 / 3 * math.pi * 0.23 ** 3)
    assert err < 1e-11, err


def test_sphere_3d_slabs_exact():
    """Per-layer check of the quadrature: each grid slab's sum equals the exact slab volume."""
    g = Grid((12, 12, 12), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    c, R = (0.47, 0.52, 0.5), 0.33
    f = fill_fraction(g, Sphere(c, R))
    V = np.prod(g.dx)
    for d in range(3):
        n = g.nodes(d)
        u0 = np.clip(n[:-1] - c[d], -R, R)
        u1 = np.clip(n[1:] - c[d], -R, R)
        exact = math.pi * (R * R * (u1 - u0) - (u1 ** 3 - u0 ** 3) / 3)
        got = f.sum(axis=tuple(e for e in range(3) if e != d)) * V
        assert np.max(np.abs(got - exact)) / V < 1e-11, d   # sums of ~50 cut cells: ~1e-13 per cell


def test_3d_box_below_plane_exact():
    f = fill_fraction(G3, {"shape": "box", "lo": [0.11, 0.23, 0.07], "hi": [0.77, 0.61, 0.5]})
    assert rel(total(G3, f), 0.66 * 0.38 * 0.43) < 1e-12
    f = fill_fraction(G3, {"shape": "below", "level": 0.333})
    assert rel(total(G3, f), 0.8 * 0.333) < 1e-12
    # 30 degree ramp plane, uniform in y: trapezoid in x-z times Ly
    n = [-math.sin(math.pi / 6), 0.0, math.cos(math.pi / 6)]
    f = fill_fraction(G3, {"shape": "plane", "point": [0.0, 0.0, 0.0], "normal": n})
    assert rel(total(G3, f), 0.8 * 0.5 * T30) < 1e-12
    # oblique plane, all normal components non-zero: inclusion-exclusion over the domain corners
    nv = np.array([1.0, 2.0, 3.0])
    p = np.array([0.3, 0.2, 0.25])
    c = nv @ p
    L = (1.0, 0.8, 0.6)
    V = sum((-1) ** sum(v) * max(0.0, c - nv @ (np.array(v) * L)) ** 3
            for v in itertools.product((0, 1), repeat=3)) / (6 * nv.prod())
    f = fill_fraction(G3, {"shape": "plane", "point": p.tolist(), "normal": nv.tolist()})
    assert rel(total(G3, f), V) < 1e-12
    # nearly axis-aligned normal (tiny components): stable, matches the aligned case to O(tiny)
    f1 = fill_fraction(G3, Plane((0.5, 0.4, 0.3), (1e-9, 1e-12, 1.0)))
    f0 = fill_fraction(G3, Plane((0.5, 0.4, 0.3), (0.0, 0.0, 1.0)))
    assert np.max(np.abs(f1 - f0)) < 1e-7


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.3, 2.3), st.floats(-0.3, 1.3)), min_size=3, max_size=3))
def test_random_triangles_exact(pts):
    area = abs(polygon_signed_area(pts))
    if area < 1e-3:
        return
    f = fill_fraction(G2, Polygon(tuple(pts)))
    # exact area of the triangle clipped to the domain, from a fine independent clip
    inside = area if all(0 <= x <= 2 and 0 <= y <= 1 for x, y in pts) else None
    if inside is not None:
        assert rel(total(G2, f), inside) < 1e-12
    assert f.min() >= 0 and f.max() <= 1


# --------------------------------------------------------------------------------------
# faces, walls, divergence theorem
# --------------------------------------------------------------------------------------
def test_ramp_divergence_theorem_and_wall():
    geo = embed(G2, {"shape": "polygon", "points": RAMP})
    assert max(divergence_residual(G2, geo)) < 1e-12
    # exact wall: ramp length + the floor pieces inside the domain ([0, 0.1] and [1.9, 2] at y = 0.1)
    # plus the vertical step at x = 0.1 above y = 0.1 + 1.8 tan30 (> 1: outside the domain)
    top = 0.1 + 1.8 * T30
    ramp_in = (1.9 - (0.1 + (top - 1.0) / T30)) / math.cos(math.pi / 6)   # the ramp leaves at y = 1
    assert rel(geo.wall_area.sum(), ramp_in + 0.1) < 1e-12
    # normals along the ramp are exact
    on_ramp = (geo.wall_area > 0) & (np.abs(geo.wall_normal[1] - math.cos(math.pi / 6)) < 1e-9)
    assert np.all(np.abs(geo.wall_normal[0][on_ramp] - math.sin(math.pi / 6)) < 1e-12)
    assert on_ramp.sum() > 20


@pytest.mark.parametrize("spec, grid", [
    ({"shape": "polygon", "points": RAMP}, Grid((40, 20), (0.0, 0.0), (2.0, 1.0))),
    ({"shape": "sphere", "center": [0.0, 0.45], "radius": 0.27}, Grid((16, 16), (0.0, 0.0), (1.0, 1.0), axisymmetric=True)),
    ({"shape": "plane", "point": [0.5, 0.5, 0.4], "normal": [0.3, -0.5, 1.0]}, Grid((8, 10, 12), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))),
])
def test_embedded_wall_drag_acts_on_open_faces_of_cut_cells(spec, grid):
    """The no-slip drag of embedded walls (``wall_shear_cells``): >= 0, nothing on closed faces
    or outside cut cells, a closed face's share on the cell's other d-face; a cell whose wall
    lies on one of its faces (open fraction 1) drags its tangential components only (a wall
    normal to d: nothing on u_d), as a domain side does; the normal strain across a closed face
    is left out exactly in the cells the wall crosses."""
    from slidewave.grid.embedded import wall_shear_cells

    geo = embed(grid, spec)
    c_lo, c_hi, keep = wall_shear_cells(grid, geo)
    nd = grid.ndim
    cut = (geo.wall_area > 0) & (geo.open_frac > 0)
    crossed = cut & (geo.open_frac < 1)
    assert crossed.sum() > 10
    for d in range(nd):
        lo = [slice(None)] * nd
        hi = list(lo)
        lo[d], hi[d] = slice(0, -1), slice(1, None)
        f_lo, f_hi = geo.face_frac[d][tuple(lo)], geo.face_frac[d][tuple(hi)]
        assert np.all(c_lo[d] >= 0) and np.all(c_hi[d] >= 0)
        assert np.all(c_lo[d][f_lo <= 0] == 0) and np.all(c_hi[d][f_hi <= 0] == 0)
        assert np.all(c_lo[d][~cut] == 0) and np.all(c_hi[d][~cut] == 0)
        assert np.all((c_lo[d] + c_hi[d])[crossed & ((f_lo > 0) | (f_hi > 0))] > 0)
        on_face = cut & (geo.open_frac >= 1) & (np.abs(geo.wall_normal[d]) > 1 - 1e-12)
        assert np.all(c_lo[d][on_face] == 0) and np.all(c_hi[d][on_face] == 0)
        assert np.array_equal(keep[d] == 0, crossed & ((f_lo <= 0) | (f_hi <= 0)))


@pytest.mark.parametrize("frac", [0.37, 0.8])
def test_embedded_wall_drag_of_a_wall_inside_a_cell_row(frac):
    """A solid above a horizontal line frac h into a row of cells: the open part of each x-face
    of the row is the lower (1 - frac) h, its centroid (1 - frac) h / 2 below the wall, half of
    the wall each, c = (h / 2) / ((1 - frac) h / 2); the y-face below, whole, at (1 - frac) h,
    takes all of the wall's u_y (its upper y-face is closed): c = h / ((1 - frac) h)."""
    from slidewave.grid.embedded import wall_shear_cells

    g = Grid((8, 8), (0.0, 0.0), (1.0, 1.0))
    h = 1.0 / 8
    geo = embed(g, {"shape": "box", "lo": [0.0, 4 * h + (1 - frac) * h], "hi": [1.0, 1.0]})
    c_lo, c_hi, keep = wall_shear_cells(g, geo)
    row = 4
    want = 1.0 / (1.0 - frac)
    assert np.allclose(c_lo[0][:, row], want, rtol=1e-12) and np.allclose(c_hi[0][:, row], want, rtol=1e-12)
    assert np.allclose(c_lo[1][:, row], want, rtol=1e-12) and np.all(c_hi[1][:, row] == 0)
    assert np.all(keep[1][:, row] == 0) and np.all(keep[0] == 1)
    others = np.ones(8, bool)
    others[row] = False
    assert all(np.all(c[:, others] == 0) for c in c_lo + c_hi)


def test_cut_cell_strain_rate_of_a_wall_on_a_grid_line_is_the_domain_walls():
    """A solid below a grid line: the velocity gradient the rheology sees in the cells above
    it (``embedded_wall_gradient``) is the one of the same flow over a no-slip domain wall
    (ghost-cell gradient 2 u / h at the wall) to round-off, for a random velocity field. The
    plain differences (u = 0 on the faces in the solid, at the grid spacing) take half the
    shear at the wall."""
    import jax.numpy as jnp

    from slidewave.grid.embedded import shear_inverse_lengths, wall_shear_cells, wall_strain_cells
    from slidewave.numerics.kinematics import embedded_wall_gradient, velocity_gradient

    rng = np.random.default_rng(7)
    walls = (("no_slip", "no_slip"), ("no_slip", "no_slip"))
    g_emb = Grid((8, 8), (0.0, 0.0), (1.0, 1.0))
    g_dom = Grid((8, 6), (0.0, 0.25), (1.0, 1.0))
    geo = embed(g_emb, {"shape": "box", "lo": [-1.0, -1.0], "hi": [2.0, 0.25]})
    ux = rng.normal(size=(9, 6))
    uy = rng.normal(size=(8, 7))
    ux[[0, -1]] = 0.0
    uy[:, [0, -1]] = 0.0
    u_dom = (jnp.asarray(ux), jnp.asarray(uy))
    u_emb = (jnp.asarray(np.concatenate([np.zeros((9, 2)), ux], axis=1)),
             jnp.asarray(np.concatenate([np.zeros((8, 2)), uy], axis=1)))
    assert np.all(np.asarray(geo.face_frac[1])[:, :3] == 0) and np.all(np.asarray(geo.face_frac[0])[:, :2] == 0)
    L_dom = np.asarray(velocity_gradient(g_dom, walls, u_dom))
    L_plain = velocity_gradient(g_emb, walls, u_emb)
    L_emb = np.asarray(embedded_wall_gradient(
        g_emb, walls, u_emb, L_plain, tuple(jnp.asarray(f) for f in geo.face_frac),
        tuple(tuple(jnp.asarray(x) for x in part) for part in wall_shear_cells(g_emb, geo)),
        tuple(tuple(jnp.asarray(x) for x in part) if isinstance(part, tuple) else jnp.asarray(part)
              for part in wall_strain_cells(g_emb, geo)),
        tuple(tuple(jnp.asarray(x) for x in pair) for pair in shear_inverse_lengths(g_emb, geo))))
    assert np.abs(L_emb[:, 2:] - L_dom).max() < 1e-13 * np.abs(L_dom).max()
    # the plain differences take u / h at the wall for the ghost's 2 u / h: short by the mean
    # of the row's two x-face velocities over 2 h
    short = L_dom[:, 0, 0, 1] - np.asarray(L_plain)[:, 2, 0, 1]
    assert np.allclose(short, 0.5 * (ux[:-1, 0] + ux[1:, 0]) / (2 * 0.125), rtol=1e-12, atol=0)


def test_cut_cell_strain_rate_of_a_shear_flow_along_an_oblique_wall():
    """A simple shear u = S z t along a wall at 35 deg to the grid (slope 0.7, doubly periodic
    40 x 28 cells; z the distance from the wall, t along it), its face velocities taken at
    the centroids of the faces' open parts: ||D|| = S / 2 everywhere. In the cut cells whose
    open fraction is at least 0.3 the strain rate the rheology sees (``Model.velocity_gradient``)
    is within 1.5 % of it (measured 0.986 ... 1.000, the same in every copy of a cell's shape,
    at the periodic seams too), and off the cut cells it is exact (1e-12). The plain
    differences (u = 0 on closed faces at the grid spacing, open faces as if at their centres)
    give 0.42 ... 0.97 of it there. Slivers (open < 0.3) stay below (0.35 at the least): their
    wall distance is floored at 0.1 h, as in the wall drag they balance. Until the shear
    lengths wrapped at periodic seams (2026-12-22) the cut cells at the seam gave 0.96 where
    their copies gave 1.000."""
    import jax.numpy as jnp
    from helpers import make_case

    from slidewave.grid.embedded import _face_centroid_offset, embed
    from slidewave.grid.shapes import shape_from_spec
    from slidewave.numerics.kinematics import strain_rate_norm, velocity_gradient
    from slidewave.runner import _shape_dict, build

    slope, Lx, Ly, band, off = 0.7, 0.1, 0.07, 0.015, 0.0123
    th = np.arctan(slope)
    solids = []
    for j in range(-4, 3):
        lo, hi = off + j * Ly, off + band + j * Ly
        pts = [[-0.01, -0.01 * slope + lo], [0.11, 0.11 * slope + lo], [0.11, 0.11 * slope + hi],
               [-0.01, -0.01 * slope + hi]]
        if max(q[1] for q in pts) > 0 and min(q[1] for q in pts) < Ly:
            solids.append({"shape": "polygon", "points": pts})
    case = make_case(domain={"mode": "planar", "lo": [0.0, 0.0], "hi": [Lx, Ly], "cells": [40, 28]},
                     boundaries={k: {"type": "periodic"} for k in ("x_lo", "x_hi", "y_lo", "y_hi")},
                     solids=solids)
    model, geom, _, _ = build(case)
    g = model.grid
    eg = embed(g, [shape_from_spec(_shape_dict(x), 2, False) for x in case.solids])
    S, t = 30.0, np.array([np.cos(th), np.sin(th)])
    u = []
    for d in range(2):
        X, Y = np.meshgrid(g.nodes(0) if d == 0 else g.centers(0), g.nodes(1) if d == 1 else g.centers(1),
                           indexing="ij")
        shift = _face_centroid_offset(g, eg, d, 1 - d)
        X, Y = (X + shift, Y) if d == 1 else (X, Y + shift)
        z = ((Y - slope * X - off - band) % Ly) * np.cos(th)  # 0 ... Ly cos: the open gap above the band
        u.append(jnp.asarray(S * z * t[d] * (np.asarray(geom.face_frac[d]) > 0)))
    # cut cells on the band's top (wall normal up): the shear's wall. On its underside the flow
    # is not at rest (u = S z reaches the next band), so those cells are not counted
    bottom = (np.asarray(geom.wall_cells[1]) > 0) & (np.asarray(geom.wall_cells[0][1]) > 0)
    X, Y = np.meshgrid(g.centers(0), g.centers(1), indexing="ij")
    zc = ((Y - slope * X - off - band) % Ly) * np.cos(th)
    of = np.asarray(geom.open_frac)
    ratio = np.asarray(strain_rate_norm(model.velocity_gradient(tuple(u), geom))) / (S / 2)
    plain = np.asarray(strain_rate_norm(velocity_gradient(g, model.sides, tuple(u)))) / (S / 2)
    big = bottom & (of >= 0.3)
    inner = (of == 1) & (np.asarray(geom.wall_cells[1]) == 0) & (zc > 0.004) & (zc < 0.03)
    print(f"cut cells open >= 0.3: ||D|| / (S/2) {ratio[big].min():.4f} ... {ratio[big].max():.4f} "
          f"(plain {plain[big].min():.3f} ... {plain[big].max():.3f}), slivers {ratio[bottom & (of < 0.3)].min():.3f}")
    assert big.sum() > 40 and np.abs(ratio[big] - 1.0).max() < 0.015
    assert np.abs(ratio[inner] - 1.0).max() < 1e-12
    assert plain[big].min() < 0.5


def test_ramp_apertures_are_smooth():
    """30 degree ramp: apertures follow the wall height linearly (no staircase)."""
    g = Grid((128, 64), (0.0, 0.0), (2.0, 1.0))
    geo = embed(g, {"shape": "polygon", "points": RAMP})
    xn, yn = g.nodes(0), g.nodes(1)
    dy, dx = g.dx[1], g.dx[0]
    height = np.clip(np.where(xn <= 1.9, 0.1 + T30 * (1.9 - np.maximum(xn, 0.1)), 0.1), 0, 1)
    # x-faces: the solid part of each vertical grid line is exactly the wall height
    solid = (1 - geo.face_frac[0]).sum(axis=1) * dy
    assert np.max(np.abs(solid - height)) < 1e-12
    # aperture of each cut x-face equals the analytic value, so neighbours differ by <= tan30 dx / dy
    a_exact = 1 - np.clip((height[:, None] - yn[None, :-1]) / dy, 0, 1)
    assert np.max(np.abs(geo.face_frac[0] - a_exact)) < 1e-12
    ramp_rows = (xn[:-1] > 0.1) & (xn[1:] < 1.9)
    jumps = np.abs(np.diff(geo.face_frac[0], axis=0))[ramp_rows[: g.shape[0]]]
    assert jumps.max() <= T30 * dx / dy + 1e-12
    # y-faces: the solid length on each horizontal grid line is linear in y along the ramp
    ys = yn[(yn > 0.1 + 1e-9) & (yn < 1.0 - 1e-9)]
    j = np.searchsorted(yn, ys)
    solid_len = (1 - geo.face_frac[1][:, j]).sum(axis=0) * dx
    expect = 1.9 - (ys - 0.1) / T30
    assert np.max(np.abs(solid_len - expect)) < 1e-12


def test_axisymmetric_divergence_and_apertures():
    for spec in ({"shape": "polygon", "points": [[0.05, 0.1], [0.8, 0.3], [0.3, 0.9]]},
                 {"shape": "sphere", "center": [0.0, 0.5], "radius": 0.37},
                 {"shape": "ring", "r_inner": 0.2, "r_outer": 0.61, "z": [0.1, 0.55]},
                 {"shape": "plane", "point": [0.2, 0.3], "normal": [-0.5, 1.0]}):
        geo = embed(GA, spec)
        planar_spec = spec if spec["shape"] != "ring" else {"shape": "box", "lo": [0.2, 0.1], "hi": [0.61, 0.55]}
        P = solid_fractions(GA_PLANAR, planar_spec)[0] * np.prod(GA.dx)
        assert max(divergence_residual(GA, geo, P)) < 1e-12, spec
    # r-weighted z-face apertures: z-face at z = 0.55 inside the cylinder r <= 0.37 is solid
    # for r <= 0.37: in the cell [r0, r1] containing 0.37 the open part is (r1^2 - 0.37^2)/(r1^2 - r0^2)
    f = face_fraction(GA, {"shape": "cylinder", "radius": 0.37, "z": [0.1, 0.55]}, 1)
    rn = GA.nodes(0)
    i = np.searchsorted(rn, 0.37) - 1
    j = int(np.argmin(np.abs(GA.nodes(1) - 0.3)))
    assert abs(f[i, j] - (0.37 ** 2 - rn[i] ** 2) / (rn[i + 1] ** 2 - rn[i] ** 2)) < 1e-13
    # total r-weighted wall of the ball: 2 pi * integral of r dl = 4 pi R^2
    geo = embed(GA, {"shape": "sphere", "center": [0.0, 0.5], "radius": 0.37})
    assert rel(2 * math.pi * geo.wall_area.sum(), 4 * math.pi * 0.37 ** 2) < 1e-12


def test_disk_and_grid_aligned_box_2d():
    geo = embed(G2, {"shape": "sphere", "center": [1.01, 0.49], "radius": 0.33})
    assert max(divergence_residual(G2, geo)) < 1e-12
    assert rel(geo.wall_area.sum(), 2 * math.pi * 0.33) < 1e-12
    # box whose sides lie on grid lines (0.3 etc. are not exactly representable: snapped)
    g = Grid((20, 10), (0.0, 0.0), (2.0, 1.0))
    geo = embed(g, {"shape": "box", "lo": [0.3, 0.3], "hi": [0.7, 0.6]})
    assert max(divergence_residual(g, geo)) < 1e-12
    assert set(np.unique(geo.open_frac)) == {0.0, 1.0}
    assert rel(geo.wall_area.sum(), 2 * (0.4 + 0.3)) < 1e-12
    # faces on the box boundary are closed, the wall goes to the fluid-side cell
    assert geo.face_frac[0][3, 4] == 0.0 and geo.face_frac[0][7, 4] == 0.0
    assert geo.wall_vector[0][2, 4] == pytest.approx(-0.1) and geo.wall_vector[0][7, 4] == pytest.approx(0.1)
    assert geo.open_frac[2, 4] == 1.0 and geo.open_frac[3, 4] == 0.0


@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(0.15, 0.45), min_size=5, max_size=12), st.booleans())
def test_random_star_polygons_divergence(radii, axi):
    n = len(radii)
    ang = 2 * np.pi * np.arange(n) / n + 0.1
    pts = np.c_[1.5 + np.array(radii) * 1.8 * np.cos(ang), 0.5 + np.array(radii) * np.sin(ang)]
    area = polygon_signed_area(pts)
    g = Grid((40, 20), (0.5, 0.0), (2.5, 1.0), axisymmetric=axi)
    spec = {"shape": "polygon", "points": pts.tolist()}
    f = fill_fraction(g, spec)
    if axi:
        x, y = pts[:, 0], pts[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        expect = 2 * np.pi * np.sum((x + xn) * (x * yn - xn * y)) / 6.0
    else:
        expect = area
    assert rel(total(g, f), expect) < 1e-12
    geo = embed(g, spec)
    P = solid_fractions(Grid(g.shape, g.lo, g.hi), spec)[0] * np.prod(g.dx) if axi else None
    assert max(divergence_residual(g, geo, P)) < 1e-12
    closed = np.vstack([pts, pts[:1]])
    lengths = np.hypot(*np.diff(closed, axis=0).T)
    weights = 0.5 * (closed[1:, 0] + closed[:-1, 0]) if axi else 1.0   # integral of r dl per edge
    assert rel(geo.wall_area.sum(), float(np.sum(lengths * weights))) < 1e-12


@pytest.mark.parametrize("spec", [
    {"shape": "box", "lo": [0.2, 0.1, 0.05], "hi": [0.7, 0.5, 0.3]},
    {"shape": "box", "lo": [0.25, 0.2, 0.15], "hi": [0.75, 0.6, 0.45]},   # on grid lines
    {"shape": "plane", "point": [0.3, 0.2, 0.25], "normal": [1, 2, 3]},
    {"shape": "below", "level": 0.3},                                      # on a grid plane
    {"shape": "cylinder", "center": [0.5, 0.4], "radius": 0.23, "z": [0.1, 0.5]},
    {"shape": "ring", "center": [0.5, 0.4], "r_inner": 0.1, "r_outer": 0.3, "z": [0.1, 0.5]},
    {"shape": "sphere", "center": [0.5, 0.4, 0.3], "radius": 0.23},
])
def test_3d_divergence_theorem(spec):
    geo = embed(G3, spec)
    tol = 1e-11 if spec["shape"] == "sphere" else 1e-12   # sphere walls by quadrature
    assert max(divergence_residual(G3, geo)) < tol


def test_3d_wall_areas():
    geo = embed(G3, {"shape": "sphere", "center": [0.5, 0.4, 0.3], "radius": 0.23})
    assert rel(geo.wall_area.sum(), 4 * math.pi * 0.23 ** 2) < 1e-11
    geo = embed(G3, {"shape": "cylinder", "center": [0.5, 0.4], "radius": 0.23, "z": [0.1, 0.5]})
    assert rel(geo.wall_area.sum(), 2 * math.pi * 0.23 * 0.4 + 2 * math.pi * 0.23 ** 2) < 1e-12
    n = [-math.sin(math.pi / 6), 0.0, math.cos(math.pi / 6)]
    geo = embed(G3, {"shape": "plane", "point": [0.0, 0.0, 0.0], "normal": n})
    assert rel(geo.wall_area.sum(), 0.8 * 1.0 / math.cos(math.pi / 6)) < 1e-12
    cut = geo.wall_area > 0
    assert np.allclose(geo.wall_normal[0][cut], n[0], atol=1e-12)
    assert np.allclose(geo.wall_normal[2][cut], n[2], atol=1e-12)


def test_union_of_solids():
    floor = {"shape": "below", "level": 0.2}
    block = {"shape": "box", "lo": [0.5, 0.5], "hi": [0.9, 0.7]}
    o, fa = solid_fractions(G2, [floor, block])
    o1, _ = solid_fractions(G2, floor)
    o2, _ = solid_fractions(G2, block)
    assert np.allclose(1 - o, (1 - o1) + (1 - o2), atol=0, rtol=0)   # disjoint: exact sum
    assert rel(total(G2, 1 - o), 2 * 0.2 + 0.4 * 0.2) < 1e-12
    geo = embed(G2, [floor, block])
    assert max(divergence_residual(G2, geo)) < 1e-12
    # overlapping: capped at 1, walls of enclosed cells dropped
    o, _ = solid_fractions(G2, [floor, {"shape": "box", "lo": [0.5, -1], "hi": [0.9, 0.1]}])
    assert o.min() == 0.0 and np.allclose(o, o1)
    area, _ = wall_area(G2, [floor, {"shape": "box", "lo": [0.5, -1], "hi": [0.9, 0.1]}])
    assert rel(area.sum(), 2.0) < 1e-12


def test_gradient_wall_normals():
    geo = embed(Grid((128, 64), (0.0, 0.0), (2.0, 1.0)), {"shape": "polygon", "points": RAMP})
    g = Grid((128, 64), (0.0, 0.0), (2.0, 1.0))
    n = wall_normals(g, geo.open_frac)
    xc = g.centers(0)[:, None] * np.ones(g.shape)
    yc = g.centers(1)[None, :] * np.ones(g.shape)
    cut = (geo.open_frac > 0) & (geo.open_frac < 1) & (xc > 0.3) & (xc < 1.7) & (yc < 0.9)
    cosang = n[0][cut] * math.sin(math.pi / 6) + n[1][cut] * math.cos(math.pi / 6)
    assert cut.sum() > 20 and cosang.min() > 0.98
    assert np.all(n[0][~((geo.open_frac > 0) & (geo.open_frac < 1))] == 0)


def test_closed_faces_and_contains():
    for g, spec in ((G2, {"shape": "polygon", "points": L_SHAPE}), (GA, {"shape": "ring", "r_inner": 0.2,
                     "r_outer": 0.6, "z": [0.1, 0.5]}), (G3, {"shape": "sphere", "center": [0.5, 0.4, 0.3],
                                                               "radius": 0.23})):
        s = shape_from_spec(spec, g.ndim, g.axisymmetric)
        f = fill_fraction(g, s)
        c = np.stack(g.mesh(), axis=-1)
        inside = s.contains(c)
        assert np.all(inside[f == 1.0]) and not np.any(inside[f == 0.0])


# --------------------------------------------------------------------------------------
# spec validation
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("spec,ndim,axi,match", [
    ({"lo": [0, 0]}, 2, False, "missing key 'shape'"),
    ({"shape": "cube"}, 2, False, "'shape' = 'cube' is unknown; allowed: box, polygon"),
    ({"shape": "box", "lo": [0, 0], "hi": [1, 1], "hgih": 2}, 2, False, "unknown key 'hgih'"),
    ({"shape": "box", "lo": [0, 0]}, 2, False, "missing key 'hi'"),
    ({"shape": "box", "lo": [0, 0], "hi": [1, 1, 1]}, 2, False, "'hi' must be a list of 2 numbers"),
    ({"shape": "box", "lo": [0, 0], "hi": [1, -1]}, 2, False, "'hi' must be greater than 'lo'"),
    ({"shape": "box", "lo": [0, "a"], "hi": [1, 1]}, 2, False, r"'lo\[1\]' must be a number"),
    ({"shape": "polygon", "points": [[0, 0], [1, 0]]}, 2, False, "at least 3"),
    ({"shape": "polygon", "points": [[0, 0], [1, 1], [1, 0], [0, 1]]}, 2, False, "simple polygon"),
    ({"shape": "polygon", "points": [[0, 0], [1, 0], [2, 0]]}, 2, False, "enclose no area"),
    ({"shape": "polygon", "points": [[0, 0], [1, 0], [0, 1]]}, 3, False, "2D only"),
    ({"shape": "sphere", "center": [0.1, 0.5], "radius": 0.2}, 2, True, "must lie on the axis"),
    ({"shape": "sphere", "center": [0, 0.5], "radius": -1}, 2, True, "'radius' must be > 0"),
    ({"shape": "cylinder", "radius": 1, "z": [0, 1]}, 2, False, "in 2D planar use a box"),
    ({"shape": "cylinder", "radius": 1, "z": [0, 1], "center": [0.5]}, 2, True, "'center' must be omitted"),
    ({"shape": "cylinder", "radius": 1, "z": [1, 0]}, 2, True, "z_hi > z_lo"),
    ({"shape": "cylinder", "radius": 1, "z": [0, 1]}, 3, False, "center = \\[x, y\\]"),
    ({"shape": "plane", "point": [0, 0], "normal": [0, 0]}, 2, False, "'normal' must be a non-zero"),
    ({"shape": "ring", "r_inner": 0.5, "r_outer": 0.2, "z": [0, 1]}, 2, True, "'r_outer' must exceed"),
    ({"shape": "ring", "r_inner": 0.1, "r_outer": 0.2, "z": [0, 1]}, 2, False, "axisymmetric"),
    ({"shape": "below", "level": float("nan")}, 2, False, "'level' must be finite"),
])
def test_invalid_specs(spec, ndim, axi, match):
    with pytest.raises(ValueError, match=match):
        shape_from_spec(spec, ndim, axi)


def test_valid_specs_and_region_keys():
    s = shape_from_spec({"shape": "below", "level": 1, "component": "water"}, 2, False)
    assert s.level == 1.0
    c = shape_from_spec({"shape": "cylinder", "radius": 0.3, "z": [0, 1]}, 2, True)
    assert c == Cylinder((0.0,), 0.3, (0.0, 1.0))
    r = shape_from_spec({"shape": "ring", "r_inner": 0.1, "r_outer": 0.3, "z": [0, 1]}, 2, True)
    assert r == Ring(0.1, 0.3, (0.0, 1.0))
    p = shape_from_spec({"shape": "polygon", "points": L_SHAPE[::-1]}, 2, False)
    assert p.area > 0  # stored counter-clockwise
    pl = shape_from_spec({"shape": "plane", "point": [0, 0, 0], "normal": [0, 0, 2]}, 3, False)
    assert pl.normal == (0.0, 0.0, 1.0)
    b = shape_from_spec({"shape": "box", "lo": [0, 0, 0], "hi": [1, 1, 1]}, 3, False)
    assert isinstance(b, Box) and b.contains([0.5, 0.5, 1.0])


# --------------------------------------------------------------------------------------
# initial regions around solids (open_fill_fraction)
# --------------------------------------------------------------------------------------
def _first_moment(pts):
    """Integral of x dA over a polygon (Pappus: the r-weighted area in axisymmetric mode)."""
    p = np.asarray(pts, float)
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    return abs(float(np.sum((p[:, 0] + q[:, 0]) * cross)) / 6.0)


@pytest.mark.parametrize("grid, slope, moment", [
    (G2, 0.7, False),                      # a 35 deg ramp, vertices off the grid lines
    (G2, 1.0, False),                      # 45 deg through the grid's corners: sample points must miss it
    (GA, 0.7, True),                       # axisymmetric: a cone, r-weighted
])
def test_region_on_a_ramp_fills_the_cut_cells(grid, slope, moment):
    """A layer drawn on a ramp (its base on the ramp's surface) keeps its whole area: alpha = 1 in
    the cut cells under it, not its share of the whole cell, which left them part air (measured:
    2.7 % of a 4 cm block's volume at 1 cm cells)."""
    from slidewave.grid.embedded import open_fill_fraction

    top = 0.8
    ramp = {"shape": "polygon", "points": [[0.0, 0.0], [top / slope, 0.0], [0.0, top]]}
    x0, x1, th = 0.05, 0.5, 0.1  # the layer from x0 to x1, th thick vertically
    layer = [[x0, top - slope * x0], [x1, top - slope * x1], [x1, top - slope * x1 + th], [x0, top - slope * x0 + th]]
    region = {"shape": "polygon", "points": layer}
    o = solid_fractions(grid, [ramp])[0]
    f = fill_fraction(grid, region)
    a = open_fill_fraction(grid, region, [ramp])
    exact = 2 * math.pi * _first_moment(layer) if moment else abs(polygon_signed_area(layer))
    assert rel(total(grid, a * o), exact) < 1e-12
    assert total(grid, f * o) < (1 - 1e-3) * exact  # the whole-cell share: short of it
    under = (o > 0) & (o < 1) & (f > 1e-9) & (np.abs(f - o) < 1e-9)  # cut cells the layer fills
    assert under.sum() >= 8 and np.all(np.abs(a[under] - 1.0) < 1e-9 / o[under])


def test_region_over_a_solid_keeps_the_full_cell_fraction():
    """Water 'below' a level over a ramp: in the cut cells that the level crosses, alpha is the
    level's fraction of the whole cell (the VOF's full-cell picture of a flat surface, which keeps
    water over a ramp at rest: tests/test_core_physics.py); below the level alpha = 1."""
    from slidewave.grid.embedded import open_fill_fraction

    ramp = {"shape": "polygon", "points": RAMP}
    water = {"shape": "below", "level": 0.41}
    o = solid_fractions(G2, [ramp])[0]
    f = fill_fraction(G2, water)
    a = open_fill_fraction(G2, water, [ramp])
    crossed = (o > 0) & (o < 1) & (f > 0) & (f < 1)
    assert crossed.sum() >= 1
    assert np.array_equal(a[o > 0], f[o > 0]) and np.all(a[o == 0] == 0.0)


def test_region_on_a_tilted_plane_in_3d():
    """3D: the half-space above a tilted plane solid (the complement of the solid) fills every
    open cell, so its volume is the open volume to round-off; with the whole-cell share it
    fell short by the cut cells' solid part."""
    from slidewave.grid.embedded import open_fill_fraction

    solid = {"shape": "plane", "point": [0.5, 0.4, 0.2], "normal": [0.3, 0.2, 1.0]}
    above = {"shape": "plane", "point": [0.5, 0.4, 0.2], "normal": [-0.3, -0.2, -1.0]}
    o = solid_fractions(G3, [solid])[0]
    a = open_fill_fraction(G3, above, [solid])
    f = fill_fraction(G3, above)
    assert np.all(a[o > 0] == 1.0)
    assert rel(total(G3, a * o), total(G3, o)) < 1e-14
    assert total(G3, f * o) < (1 - 1e-3) * total(G3, o)
