"""Granular analysis (Paper I, Figs. I.7-I.17): per-cell fields, dissipation histogram, pile
profiles, CSV and figures. One small (8, 4) field holds all deformation types so that
granular_fields compiles once."""
import math

import jax
import numpy as np
import pytest

from slidewave.analysis.granular import (dissipation_by_lode, granular_fields, pressure_roughness,
                                         stress_ratio_extremes)
from slidewave.analysis.profile import (pile_profile, read_profile_csv, runout_and_height,
                                        write_profile_csv)
from slidewave.rheology.element_test import element_test

PHI = 36.5
MU = math.sin(math.radians(PHI))  # as the element test (Table I.1): mu = sin(phi)
NX, NZ = 8, 4

fields_j = jax.jit(granular_fields)


def shear(g, angle=0.0):
    """Planar simple shear with rate g (||D|| = g / 2), rotated by ``angle`` in the x-z plane."""
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return R @ np.array([[0, g / 2, 0], [g / 2, 0, 0], [0, 0, 0]]) @ R.T


# axes (r, z, hoop): radial spreading and hoop stretching, vertical squeezing
AXI_COMPRESSION = np.diag([1.0, -2.0, 1.0])    # one negative, two equal positive: -30 deg
EXTENSION = np.diag([-1.0, 2.0, -1.0])         # two negative, one positive: +30 deg

CELLS = {  # (i, k): (D, alpha)
    (0, 0): (shear(4.0), 1.0),                 # ||D|| = 2: shear band, Lode 0
    (0, 1): (shear(0.5, 0.7), 1.0),            # rotated, ||D|| = 0.25: Lode 0, no band
    (0, 2): (0.1 * AXI_COMPRESSION, 1.0),      # ||D|| = 0.173
    (0, 3): (EXTENSION, 1.0),                  # ||D|| = 1.73: band, Lode 30
    (1, 0): (np.zeros((3, 3)), 1.0),           # at rest
    (1, 1): (shear(1e-8), 1.0),                # below d_floor
    (1, 2): (AXI_COMPRESSION, 0.3),            # outside the slide
}


@pytest.fixture(scope="module")
def case():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(NX, NZ, 3, 3))
    D = 0.5 * (A + np.swapaxes(A, -1, -2))
    D -= np.trace(D, axis1=-2, axis2=-1)[..., None, None] / 3 * np.eye(3)
    alpha = np.where(rng.uniform(size=(NX, NZ)) > 0.2, 1.0, 0.0)
    for (i, k), (d, a) in CELLS.items():
        D[i, k], alpha[i, k] = d, a
    eta = rng.uniform(0.5, 3.0, size=(NX, NZ))
    out = {k: np.asarray(v) for k, v in fields_j(D, eta, alpha, MU).items()}
    return D, eta, alpha, out


@pytest.fixture(scope="module")
def table():
    return {(r["lode_deg"], r["model"]): r["Tdev_rel"] for r in element_test(PHI)}


def test_simple_shear_is_isochoric_with_equal_stresses(case):
    _, _, _, f = case
    for c in ((0, 0), (0, 1)):
        assert abs(f["lode_angle"][c]) < 1e-13
        assert f["stress_ratio_mc_dp"][c] == pytest.approx(1.0, abs=1e-15)
        assert f["stress_ratio_mn_dp"][c] == pytest.approx(1.0, abs=1e-15)
    assert f["D_norm"][0, 0] == pytest.approx(2.0, rel=1e-15)  # ||D|| = gamma_dot / 2 (I.8)
    assert f["D_norm"][0, 1] == pytest.approx(0.25, rel=1e-14)


def test_triaxial_compression_matches_element_test(case, table):
    _, _, _, f = case
    c = (0, 2)
    assert f["lode_angle"][c] == pytest.approx(-30.0, abs=1e-9)
    assert f["stress_ratio_mc_dp"][c] == pytest.approx(table[(-30, "MC")], rel=1e-9)
    assert f["stress_ratio_mn_dp"][c] == pytest.approx(table[(-30, "MN")], rel=1e-9)
    assert f["stress_ratio_mc_dp"][c] == pytest.approx(1.44, abs=0.01)  # Table I.1
    assert f["stress_ratio_mn_dp"][c] == pytest.approx(1.28, abs=0.01)


def test_triaxial_extension(case, table):
    _, _, _, f = case
    c = (0, 3)
    assert f["lode_angle"][c] == pytest.approx(30.0, abs=1e-9)
    assert f["stress_ratio_mc_dp"][c] == pytest.approx(table[(30, "MC")], rel=1e-9)
    assert f["stress_ratio_mn_dp"][c] == pytest.approx(table[(30, "MN")], rel=1e-9)
    assert f["stress_ratio_mc_dp"][c] == pytest.approx(0.96, abs=0.01)
    assert f["stress_ratio_mn_dp"][c] == pytest.approx(0.89, abs=0.01)


def test_rest_and_outside_slide(case):
    _, _, _, f = case
    for c in ((1, 0), (1, 1)):  # at rest / below d_floor: angle undefined -> 0, ratios 1
        assert f["lode_angle"][c] == 0.0
        assert f["stress_ratio_mc_dp"][c] == 1.0
        assert f["stress_ratio_mn_dp"][c] == 1.0
        assert f["lode_near_zero"][c] == 0.0
    assert f["dissipation"][1, 0] == 0.0
    for name, v in f.items():  # outside the slide everything is 0
        assert v[1, 2] == 0.0, name


def test_dissipation_is_deviatoric_stress_power(case):
    D, eta, alpha, f = case
    Tdev = 2 * eta[..., None, None] * D  # D is traceless here: T_dev = 2 eta D (I.16)
    by_hand = np.where(alpha > 0.5, np.sum(Tdev * D, axis=(-2, -1)), 0.0)
    np.testing.assert_allclose(f["dissipation"], by_hand, rtol=1e-13, atol=0)
    # simple shear g = 4: T_dev:D = eta g^2 = 4 eta ||D||^2, not 2 eta ||D||^2
    assert f["dissipation"][0, 0] == pytest.approx(16.0 * eta[0, 0], rel=1e-14)


def test_shear_band_flags_fig_I16(case):
    _, _, _, f = case
    # (0,0): ||D|| 2, Lode 0 -> both; (0,1): ||D|| 0.25, Lode 0 -> Lode only;
    # (0,2): ||D|| 0.17, -30 -> neither; (0,3): ||D|| 1.73, +30 -> band only
    np.testing.assert_array_equal(f["shear_band"][0], [1, 0, 0, 1])
    np.testing.assert_array_equal(f["lode_near_zero"][0], [1, 1, 0, 0])
    np.testing.assert_array_equal(f["band_class"][0], [3, 2, 0, 1])
    slide = case[2] > 0.5
    np.testing.assert_array_equal(f["shear_band"] > 0, slide & (f["D_norm"] > 1.0))


def test_dissipation_histogram_sums_to_total(case):
    _, _, alpha, f = case
    vol = 1e-3 * (1.0 + np.arange(NX))[:, None] * np.ones((1, NZ))  # axisymmetric-like r dr dz
    mask = alpha > 0.5
    edges, e = dissipation_by_lode(f["lode_angle"], f["dissipation"], vol, mask)
    np.testing.assert_allclose(edges, np.linspace(-30, 30, 13), atol=1e-12)
    total = np.sum(np.where(mask, f["dissipation"] * vol, 0.0))
    assert float(np.sum(e)) == pytest.approx(total, rel=1e-13)
    # +-30 deg cells land in the outer bins, the two shear cells in [0, 5)
    i0 = np.argwhere(np.isclose(np.asarray(edges), 0.0))[0, 0]
    assert float(e[i0]) >= float(np.sum(f["dissipation"][0, :2] * vol[0, :2]))
    assert float(e[0]) >= float(f["dissipation"][0, 2] * vol[0, 2]) > 0
    assert float(e[-1]) >= float(f["dissipation"][0, 3] * vol[0, 3]) > 0
    # additive over time steps: two steps of dt = 0.25 equal one of dt = 0.5
    _, e1 = dissipation_by_lode(f["lode_angle"], f["dissipation"], vol, mask, dt=0.25)
    _, e2 = dissipation_by_lode(f["lode_angle"], f["dissipation"], vol, mask, dt=0.5)
    np.testing.assert_allclose(2 * np.asarray(e1), e2, rtol=1e-14)


def test_stress_ratio_extremes(case, table):
    _, _, alpha, f = case
    row = np.zeros((NX, NZ), bool)
    row[0] = True  # shear, compression, extension
    for name, model in (("stress_ratio_mc_dp", "MC"), ("stress_ratio_mn_dp", "MN")):
        lo, hi = stress_ratio_extremes(f[name], row)
        assert float(lo) == pytest.approx(table[(30, model)], rel=1e-9)
        assert float(hi) == pytest.approx(table[(-30, model)], rel=1e-9)
        lo, hi = stress_ratio_extremes(f[name], alpha > 0.5)
        assert float(hi) == pytest.approx(table[(-30, model)], rel=1e-9)
    # MC is not monotone in theta: its minimum is the side of the hexagon, not the extension
    # corner: g = sqrt3 / sqrt(3 + mu^2) = 0.946 at tan(theta) = mu / sqrt3 (18.9 deg) < 0.964
    lo, _ = stress_ratio_extremes(f["stress_ratio_mc_dp"], alpha > 0.5)
    assert math.sqrt(3) / math.sqrt(3 + MU ** 2) - 1e-12 <= float(lo) < table[(30, "MC")]
    lo, _ = stress_ratio_extremes(f["stress_ratio_mn_dp"], alpha > 0.5)
    assert float(lo) == pytest.approx(table[(30, "MN")], rel=1e-9)  # MN is monotone
    lo, hi = stress_ratio_extremes(f["stress_ratio_mc_dp"], np.zeros((NX, NZ), bool))
    assert math.isnan(float(lo)) and math.isnan(float(hi))


# --- pile profiles -----------------------------------------------------------------------

DZ = 0.025  # nodes 0, 0.025, 0.05, 0.075, 0.1
X = (np.arange(NX) + 0.5) * 0.0125


def box():
    a = np.zeros((NX, NZ))
    a[:3, :2] = 1.0                    # alpha 1 below z = 0.05
    a[3, :] = 1.0                      # full column up to the top node 0.1
    a[4, :2], a[4, 2] = 1.0, 0.5       # half cell: surface at its centre 0.0625
    a[5, 0], a[5, 1] = 1.0, 0.5        # 0.0375
    a[6, 0] = 0.25                     # thin smear, never reaches 0.5
    return a                           # column 7 empty


H = [0.05, 0.05, 0.05, 0.1, 0.0625, 0.0375, 0.00625, 0.0]
ZS = [0.05, 0.05, 0.05, 0.1, 0.0625, 0.0375, np.nan, np.nan]


def test_pile_profile_of_a_box():
    p = pile_profile(X, DZ, box())
    np.testing.assert_array_equal(p["x"], X)
    np.testing.assert_allclose(p["h"], H, rtol=0, atol=1e-16)
    np.testing.assert_allclose(p["z_surface"], ZS, rtol=0, atol=1e-16)
    # same with explicit nodes, a 3D slice, and cut cells (alpha is per open volume)
    p2 = pile_profile(X, np.arange(NZ + 1) * DZ, np.stack([0 * box(), box()], axis=1),
                      y_index=1)
    np.testing.assert_allclose(p2["h"], H, rtol=0, atol=1e-16)
    np.testing.assert_allclose(p2["z_surface"], ZS, rtol=0, atol=1e-16)
    opn = np.ones((NX, NZ))
    opn[0, 0] = 0.5
    p3 = pile_profile(X, DZ, box(), open_frac=opn)
    assert p3["h"][0] == pytest.approx(0.05 - 0.0125, abs=1e-16)
    assert p3["z_surface"][0] == pytest.approx(0.05, abs=1e-16)
    # linear interpolation between centres: 1 then 0.25 -> 2/3 of the way to the next centre
    a = np.zeros((NX, NZ))
    a[:, 0], a[:, 1] = 1.0, 0.25
    assert pile_profile(X, DZ, a)["z_surface"][0] == pytest.approx(0.0125 + DZ / 1.5, abs=1e-16)
    with pytest.raises(ValueError):
        pile_profile(X, DZ, np.zeros((NX, 2, NZ)))


def test_runout_and_height():
    r, h = runout_and_height(pile_profile(X, DZ, box()))
    assert r == X[6] and h == pytest.approx(0.1, abs=1e-16)
    r, h = runout_and_height(pile_profile(X, DZ, box()), h_min_rel=0.1)
    assert r == X[5]


def test_front_at_thickness():
    """On a cone h = 0.1 (1 - x / 0.2) sampled at 1 mm, the front at thickness t is 0.2 (1 - t / 0.1)
    exactly (h is linear between centres); a film of constant thickness beyond the cone moves the
    front only for thresholds below the film."""
    from slidewave.analysis.profile import front_at_thickness

    x = (np.arange(400) + 0.5) * 1e-3
    h = np.clip(0.1 * (1 - x / 0.2), 0.0, None)
    prof = {"x": x, "h": h, "z_surface": h}
    for t in (0.002, 0.005, 0.05):
        assert front_at_thickness(prof, t) == pytest.approx(0.2 * (1 - t / 0.1), rel=1e-12)
    film = h.copy()
    film[(x > 0.15) & (x < 0.3)] = np.maximum(h[(x > 0.15) & (x < 0.3)], 0.003)  # 3 mm to x = 0.3 m
    pf = {"x": x, "h": film, "z_surface": film}
    assert front_at_thickness(pf, 0.005) == pytest.approx(0.2 * (1 - 0.005 / 0.1), rel=1e-12)
    assert front_at_thickness(pf, 0.002) == pytest.approx(0.2995 + 0.001 / 0.003 * 1e-3, rel=1e-12)
    assert np.isnan(front_at_thickness(prof, 0.2))
    assert front_at_thickness({"x": x, "h": np.full_like(x, 0.01)}, 0.005) == x[-1]


def test_shape_difference_measures():
    """Two cones of height 0.1 m and radius 0.2 / 0.22 m (h = 0.1 (1 - r / R)) on 1 mm columns:
    the largest local difference, L1(h) and the volume between them, each against its closed form
    (volumes pi h R^2 / 3, r-weighted for the axisymmetric measure), plus a detached drop that
    the main-body filter leaves out and the film-free variant."""
    from slidewave.analysis.profile import film_free_difference, shape_difference

    x = (np.arange(400) + 0.5) * 1e-3
    cone = lambda R: np.clip(0.1 * (1 - x / R), 0.0, None)  # noqa: E731
    prof = lambda h: {"x": x, "h": h, "z_surface": np.where(h > 0, h, np.nan)}  # noqa: E731
    a, b = cone(0.22), cone(0.2)
    b_drop = b.copy()
    b_drop[350:353] = 0.01  # a drop far beyond the pile: not part of the main body
    dz, l1, vol = shape_difference(prof(a), prof(b_drop), 0.1, axisymmetric=True)
    # largest |dz| where ref's pile has ended (its surface counts as 0) and a's is highest: the
    # centre 0.1995 m just past ref's last column with h > 1 % of its max: 0.1 (1 - 0.1995 / 0.22)
    assert dz == pytest.approx(1 - 0.1995 / 0.22, rel=1e-12)
    # L1: (areas 0.1 R / 2) difference over the smaller area, to the midpoint rule's O(dx^2)
    assert l1 == pytest.approx((0.22 - 0.2) / 0.2, rel=1e-3)
    # volume: (R2^2 - R1^2) / R1^2 for cones of equal height, also to O(dx^2)
    assert vol == pytest.approx((0.22 ** 2 - 0.2 ** 2) / 0.2 ** 2, rel=1e-3)
    assert shape_difference(prof(a), prof(b), 0.1)[2] == shape_difference(prof(a), prof(b), 0.1)[1]  # planar: V = L1
    # film-free: only columns where both are >= 2 cm thick (x <= 0.16 m, the last centre 0.1595 m),
    # where |dz| = x (0.1 / 0.2 - 0.1 / 0.22) grows with x
    assert film_free_difference(prof(a), prof(b), 0.1, film=0.02) == pytest.approx(
        0.1595 * (1 / 0.2 - 1 / 0.22), rel=1e-9)


def test_profile_csv_round_trip(tmp_path):
    p = pile_profile(X, DZ, box())
    path = write_profile_csv(tmp_path / "out" / "profile.csv", p)
    assert path.read_text().splitlines()[0] == "x,h,z_surface"
    q = read_profile_csv(path)
    for k in ("x", "h", "z_surface"):
        np.testing.assert_array_equal(q[k], p[k])  # bit-exact, nan included


def test_figures(tmp_path, case):
    from slidewave.analysis import plots

    _, _, alpha, f = case
    edges, e = dissipation_by_lode(f["lode_angle"], f["dissipation"], 1.0, alpha > 0.5)
    xn, zn = np.linspace(0, 0.1, NX + 1), np.linspace(0, 0.1, NZ + 1)
    p = pile_profile(X, DZ, box())
    out = [plots.plot_dissipation_histogram(tmp_path / "d.png", edges, {"run": e}),
           plots.plot_field_map(tmp_path / "lode.png", xn, zn, f["lode_angle"], "Lode angle",
                                "coolwarm", vmin=-30, vmax=30, label="deg"),
           plots.plot_profile(tmp_path / "p.png", p, reference=(X, np.array(H)))]
    for path in out:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_pressure_roughness_is_zero_for_hydrostatic_and_counts_a_checkerboard():
    """Hydrostatic (linear) pressure: 0 to round-off. A checkerboard of amplitude A on top adds
    second differences of 4 ndim A: 8 A / (rho g dz) in 2D. Cells next to air (alpha < 0.999) or
    the boundary are left out, so the air's pressure does not count."""
    rho, g, dz = 1430.0, 9.81, 2e-3
    nx, nz = 20, 16
    z = (np.arange(nz) + 0.5) * dz
    p = np.broadcast_to(rho * g * (nz * dz - z), (nx, nz)).copy()
    alpha = np.ones((nx, nz))
    alpha[:, 12:] = 0.0
    assert float(pressure_roughness(p, alpha, rho, g, dz)) < 1e-12
    A = 3.0
    i, j = np.indices((nx, nz))
    noisy = p + A * (-1.0) ** (i + j)
    noisy[:, 12:] = 1e6 * np.random.default_rng(0).random((nx, 4))  # air: ignored
    assert float(pressure_roughness(noisy, alpha, rho, g, dz)) == pytest.approx(8 * A / (rho * g * dz), rel=1e-12)
    assert np.isnan(float(pressure_roughness(p, np.zeros((nx, nz)), rho, g, dz)))


def test_slip_line_cells_counts_a_one_cell_diagonal_line_only():
    """A linear ||D|| field has no slip-line cell; a one-cell line along the diagonal, 5x its
    surroundings, has each of its cells counted where all face neighbours are in the slide; a
    band three cells wide (its face neighbours on the band too) has none; only full cells whose
    face neighbours are full count."""
    from slidewave.analysis.granular import slip_line_cells

    i, k = np.meshgrid(np.arange(20), np.arange(16), indexing="ij")
    smooth = 1.0 + 0.1 * i + 0.05 * k
    alpha = np.ones((20, 16))
    assert slip_line_cells(smooth, alpha) == (0, 18 * 14)
    line = np.where(i == k, 5.0 * smooth, smooth)
    assert slip_line_cells(line, alpha) == (14, 18 * 14)  # the diagonal's interior cells 1 ... 14
    band = np.where(np.abs(i - k) <= 1, 5.0 * smooth, smooth)
    assert slip_line_cells(band, alpha)[0] == 0
    alpha[10:] = 0.5  # only i <= 8 keeps full face neighbours
    assert slip_line_cells(line, alpha) == (8, 8 * 14)


def test_slide_velocity_gradient_is_one_sided_at_the_surface():
    """A sand layer (z < 0.5) sheared at rate g under air sheared 50x faster (x periodic,
    no-slip floor, u_x = g z in the sand). The plain cell gradient of the top sand cell mixes in
    the air's shear across the interface: (g + (g + 50 g) / 2) / 2; the slide-side one keeps the
    sand's g. Interior sand cells and air cells (no sand edges: the plain average) are unchanged,
    and with sand everywhere the two agree to round-off on a random field (2D and 3D)."""
    import jax.numpy as jnp

    from slidewave.grid.mac import Grid
    from slidewave.numerics.kinematics import slide_velocity_gradient, velocity_gradient

    g, ga, h = 2.0, 100.0, 0.5
    grid = Grid((8, 8), (0.0, 0.0), (1.0, 1.0))
    sides = (("periodic", "periodic"), ("no_slip", "open"))
    z = grid.centers(1)
    ux = np.where(z < h, g * z, g * h + ga * (z - h))
    u = (jnp.asarray(np.tile(ux, (9, 1))), jnp.zeros((8, 9)))
    alpha = jnp.asarray(np.tile((z < h).astype(float), (8, 1)))
    plain = np.asarray(velocity_gradient(grid, sides, u))[..., 0, 1]
    side = np.asarray(slide_velocity_gradient(grid, sides, u, alpha))[..., 0, 1]
    np.testing.assert_allclose(plain[:, 3], (g + (g + ga) / 2) / 2, rtol=1e-12)
    np.testing.assert_allclose(side[:, 3], g, rtol=1e-12)
    np.testing.assert_allclose(side[:, :3], g, rtol=1e-12)  # the floor's ghost edge gives g too
    np.testing.assert_allclose(side[:, 5:], plain[:, 5:], rtol=0, atol=0)
    np.testing.assert_allclose(side[:, 5:7], ga, rtol=1e-12)  # (the top cell: open side, zero gradient)

    rng = np.random.default_rng(3)
    for grid, sides in ((Grid((6, 4), (0.0, 0.0), (1.2, 0.8), axisymmetric=True), (("axis", "no_slip"), ("no_slip", "open"))),
                        (Grid((4, 6, 5), (0.0,) * 3, (1.0, 1.5, 1.0)), (("no_slip", "free_slip"), ("periodic", "periodic"),
                                                                          ("no_slip", "open")))):
        u = tuple(jnp.asarray(rng.standard_normal(tuple(n + (k == d) for k, n in enumerate(grid.shape))))
                  for d in range(grid.ndim))
        full = jnp.ones(grid.shape)
        np.testing.assert_allclose(np.asarray(slide_velocity_gradient(grid, sides, u, full)),
                                   np.asarray(velocity_gradient(grid, sides, u)), rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------------- waves
def test_first_crest_is_the_first_maximum_that_stands_out_of_its_window():
    """III.3.3: ripples of 0.02 m peak to trough before the wave do not count (below the 0.04 m
    rise), the first crest does although a larger one follows; a dry gauge (NaN) is skipped."""
    from slidewave.analysis.waves import first_crest

    t = np.arange(0.0, 3.0, 1e-3)
    eta = 0.08 * np.exp(-(((t - 1.2) / 0.1) ** 2)) + 0.12 * np.exp(-(((t - 2.2) / 0.1) ** 2))
    eta += np.where(t < 0.8, 0.01 * np.sin(2 * np.pi * 5 * t), 0.0)
    a, ta = first_crest(t, eta)
    assert a == pytest.approx(0.08, abs=1e-12) and ta == pytest.approx(1.2, abs=1e-9)
    wet = eta.copy()
    wet[:300] = np.nan
    assert first_crest(t, wet) == (a, ta)
    assert np.isnan(first_crest(t, eta, rise=0.2)[0])
    assert first_crest(t, eta, rise=0.1) == pytest.approx((0.12, 2.2), abs=1e-9)


def test_impulse_parameters_and_crest_scaling_follow_the_thesis_definitions():
    """III.13-III.16 for an inlet of s = 0.04 m, v = 2 m/s, dt = 0.5 s into h0 = 0.3 m (the
    inlet_slide example, one of the runs of Table III.5): M is the inflow's volume per width
    s v dt over h0^2; the fits III.34-III.38 have the thesis' prefactors and powers."""
    from slidewave.analysis.waves import crest_scaling, impulse_parameters

    p = impulse_parameters(0.04, 2.0, 0.5, 0.3)
    assert p["F"] == pytest.approx(2.0 / np.sqrt(9.81 * 0.3), rel=1e-14)
    assert p["S"] == pytest.approx(0.04 / 0.3, rel=1e-14)
    assert p["dT"] == pytest.approx(0.5 * np.sqrt(9.81 / 0.3), rel=1e-14)
    assert p["M"] == pytest.approx(0.04 * 2.0 * 0.5 / 0.3 ** 2, rel=1e-14)
    one = crest_scaling(1.0, 1.0, 1.0, 1.0, 0.0)
    assert one == pytest.approx({"A_M1": 0.45, "A_M2": 1.3, "A_M2.2": 1.0, "A_M3": 0.83, "A_M4": 0.89}, rel=1e-14)
    two = crest_scaling(2.0, 1.0, 1.0, 1.0, 60.0)
    assert two["A_M2"] == pytest.approx(1.3 * 2 ** 1.25, rel=1e-14)
    assert two["A_M4"] == pytest.approx(0.89 * 2 ** 0.8 * 0.5 ** 0.57, rel=1e-14)
    with pytest.raises(ValueError, match="must be positive"):
        impulse_parameters(0.04, 2.0, 0.0, 0.3)


# --- steady layers on an incline (analysis.incline) ----------------------------------------
MU_I = dict(mu1=0.595, mu2=0.895, I0=0.25, d=1e-3, rho_s=1430.0, nu_min=1e-7, nu_max=1.0)


def test_steady_inertial_number_inverts_mu_I_and_its_regularised_form():
    """mu(I_theta) = tan(theta): for plain mu(I) the closed form I0 (t - mu1) / (mu2 - t) (II.30);
    for Barker & Gray's regularised law (mu_inf 0.3) at tan(theta) = 0.7 on its low-I branch
    (I_theta < I_1^N), where the plain curve's value would be wrong; outside mu1 ... mu2 refused."""
    from slidewave.analysis.incline import steady_inertial_number
    from slidewave.rheology.registry import make_viscosity

    fr = make_viscosity({"model": "mu_I", **MU_I}).friction
    for t in (0.6, 0.7, 0.85):
        exact = MU_I["I0"] * (t - MU_I["mu1"]) / (MU_I["mu2"] - t)
        assert steady_inertial_number(fr, t) == pytest.approx(exact, rel=1e-10)
    with pytest.raises(ValueError, match="no steady uniform layer"):
        steady_inertial_number(fr, 0.5)  # below mu1: the layer stops
    with pytest.raises(ValueError, match="no steady uniform layer"):
        steady_inertial_number(fr, 0.9)  # above mu2: it accelerates
    reg = make_viscosity({"model": "mu_I_regularised", "mu_inf": 0.3, **MU_I}).friction
    I = steady_inertial_number(reg, 0.7)
    S = I / (2 * reg.d * math.sqrt(reg.rho_s))  # I = 2 d ||S|| sqrt(rho_s / p) at p = 1 Pa
    assert float(reg(S, 1.0)) == pytest.approx(0.7, abs=1e-12)
    assert I < reg.I1N
    assert I == pytest.approx(0.11561, rel=1e-4)  # plain mu(I) with mu_inf 0.3 would give 0.1145


def test_bagnold_flux_is_the_integral_of_the_profile_and_wall_distance_is_normal():
    from slidewave.analysis.incline import bagnold_flux, bagnold_velocity, wall_distance

    h, I, d, gn = 0.02, 0.25 * 0.105 / 0.195, 1e-3, 8.036665
    z = np.linspace(0.0, h, 20001)
    u = bagnold_velocity(z, h, I, d, gn)
    trap = np.sum(0.5 * (u[1:] + u[:-1]) * np.diff(z))
    assert bagnold_flux(h, I, d, gn) == pytest.approx(trap, rel=1e-7)
    assert u[0] == 0.0 and u[-1] == pytest.approx(0.71959, rel=1e-5)  # incline_bagnold.toml's 0.719 m/s
    assert bagnold_velocity(2 * h, h, I, d, gn) == pytest.approx(u[-1])  # the surface speed above it
    slope, b, period = 0.7, 0.0273, 0.07
    n = np.array([-slope, 1.0]) / math.hypot(1.0, slope)
    x0, y0 = 0.03, slope * 0.03 + b
    for delta in (1e-6, 0.004, 0.031):  # (on the wall itself round-off may put it a period away)
        x, y = np.array([x0, y0]) + delta * n
        assert wall_distance(x, y, slope, b, period) == pytest.approx(delta, abs=1e-15)
        assert wall_distance(x, y + period, slope, b, period) == pytest.approx(delta, abs=1e-14)


def test_whitham_froude_is_where_the_kinematic_wave_meets_the_dynamic_one():
    """Threshold Froude numbers of the depth-averaged equations: the root of (1 + n) u =
    beta u + sqrt(g h + beta (beta - 1) u^2), found here by bisection, and the literature values
    2/3 (Bagnold, plug profile; Forterre & Pouliquen 2003) and 1/2 (laminar film, plug)."""
    from scipy.optimize import brentq

    from slidewave.analysis.incline import whitham_froude

    assert whitham_froude(1.5) == pytest.approx(2.0 / 3.0, rel=1e-14)
    assert whitham_froude(2.0) == pytest.approx(0.5, rel=1e-14)
    for n, beta in ((1.5, 1.25), (2.0, 1.2), (0.5, 1.0), (1.5, 1.1)):
        root = brentq(lambda F: (1 + n) * F - beta * F - math.sqrt(1 + beta * (beta - 1) * F * F), 1e-6, 50.0,
                      xtol=1e-15)
        assert whitham_froude(n, beta) == pytest.approx(root, rel=1e-12)
    assert whitham_froude(1.5, 1.25) == pytest.approx(math.sqrt(0.8), rel=1e-14)
    assert whitham_froude(0.1, 1.2) == math.inf  # the kinematic wave never catches up


def test_long_wave_growth_rate_changes_sign_at_the_benjamin_yih_threshold():
    """First term of the film's growth rate: zero at R = U_s h / nu = (5/4) cot(theta) (Re on the
    mean speed 5/6 cot(theta)), negative below, positive above, and ~ k^2."""
    from scipy.optimize import brentq

    from slidewave.analysis.film_stability import long_wave_growth_rate

    g, h, theta = 9.81, 0.02, math.atan(0.7)
    u_s = lambda nu: g * math.sin(theta) * h * h / (2 * nu)  # noqa: E731
    nu_c = brentq(lambda nu: u_s(nu) * h / nu - 1.25 / math.tan(theta), 1e-4, 1e-1, xtol=1e-16)
    assert nu_c == pytest.approx(3.5499e-3, rel=1e-4)
    k = 2 * math.pi / 0.4
    scale = k * k * h * u_s(nu_c)
    assert abs(long_wave_growth_rate(k, h, nu_c, g, theta)) < 1e-12 * scale
    assert long_wave_growth_rate(k, h, 1.2 * nu_c, g, theta) < 0 < long_wave_growth_rate(k, h, 0.8 * nu_c, g, theta)
    nu = 2.5e-3
    assert long_wave_growth_rate(2 * k, h, nu, g, theta) == pytest.approx(
        4 * long_wave_growth_rate(k, h, nu, g, theta), rel=1e-14)


def _shoot_surface_mode(alpha, R, cot, c):
    """The film's surface mode by shooting (an independent check of the collocation): two
    solutions of Orr-Sommerfeld from the base, the surface conditions' determinant zeroed in c
    by a complex secant."""
    from scipy.integrate import solve_ivp

    def rhs(y, Y, c):
        phi, d1, d2, d3 = Y
        U = 2 * y - y * y
        d4 = 2 * alpha**2 * d2 - alpha**4 * phi + 1j * alpha * R * ((U - c) * (d2 - alpha**2 * phi) + 2 * phi)
        return [d1, d2, d3, d4]

    def det(c):
        cols = []
        for y0 in ([0, 0, 1, 0], [0, 0, 0, 1]):
            phi, d1, d2, d3 = solve_ivp(rhs, (0, 1), np.array(y0, complex), args=(c,), method="DOP853",
                                        rtol=1e-12, atol=1e-14).y[:, -1]
            eta = phi / (c - 1)
            cols.append((d2 + alpha**2 * phi - 2 * eta,
                         d3 - (3 * alpha**2 + 1j * alpha * R * (1 - c)) * d1 - 2j * alpha * cot * eta))
        return (cols[0][0] * cols[1][1] - cols[1][0] * cols[0][1]) * (c - 1) ** 2

    c0, c1 = c * (1 + 1e-4), c
    f0, f1 = det(c0), det(c1)
    for _ in range(40):
        c0, c1, f0 = c1, c1 - f1 * (c1 - c0) / (f1 - f0), f1
        if abs(c1 - c0) < 1e-13:
            break
        f1 = det(c1)
    return c1


def test_film_surface_mode_against_shooting_and_its_long_wave_limit():
    """The collocated Orr-Sommerfeld surface mode: converged in the number of points, equal to an
    independent shooting solution at the roll-wave validation's k h = 0.314, and tending to the
    long-wave first term (error ~ (k h)^2) and its threshold (5/4) cot(theta) as k h -> 0."""
    from scipy.optimize import brentq

    from slidewave.analysis.film_stability import film_wave, long_wave_growth_rate, surface_mode

    cot = 0.7 ** -1
    alpha = 2 * math.pi / 0.4 * 0.02
    c = surface_mode(alpha, 3.6, cot)
    assert abs(surface_mode(alpha, 3.6, cot, n=48) - c) < 1e-10
    assert abs(_shoot_surface_mode(alpha, 3.6, cot, 2.0 + 0.1j) - c) < 1e-9
    for R in (1.0, 3.6):
        lw = 8 * R / 15 - 2 * cot / 3
        err = [surface_mode(a, R, cot).imag / a - lw for a in (1e-2, 1e-3)]
        assert abs(err[1]) < 1e-4 * abs(lw)
        assert err[0] / err[1] == pytest.approx(100.0, rel=0.02)  # the next term is (k h)^2
        assert surface_mode(1e-3, R, cot).real == pytest.approx(2.0, abs=1e-5)
    Rc = brentq(lambda R: surface_mode(1e-3, R, cot).imag, 1.0, 3.0, xtol=1e-12)
    assert Rc == pytest.approx(1.25 * cot, rel=1e-5)
    # at the validation's wavelength the first term is far off: the exact threshold is higher
    Rc = brentq(lambda R: surface_mode(alpha, R, cot).imag, 1.0, 4.0, xtol=1e-12)
    assert Rc == pytest.approx(2.44254, rel=1e-5)
    g, h, theta, k = 9.81, 0.02, math.atan(0.7), 2 * math.pi / 0.4
    sigma, speed = film_wave(k, h, 2.5e-3, g, theta)
    assert sigma == pytest.approx(0.52923, rel=1e-4) and long_wave_growth_rate(k, h, 2.5e-3, g, theta) > 4 * sigma
    u_mean = g * math.sin(theta) * h * h / (3 * 2.5e-3)
    assert speed / u_mean == pytest.approx(2.66552, rel=1e-5)


def test_mode_amplitude_of_a_sampled_cosine():
    from slidewave.analysis.incline import mode_amplitude

    L, n = 0.4, 200
    x = (np.arange(n) + 0.5) * L / n
    for amp, phase in ((1e-3, 0.0), (2.5e-4, 1.1), (1e-5, -2.9)):
        depth = 0.02 + amp * np.cos(2 * np.pi * x / L + phase) + 3e-4 * np.cos(4 * np.pi * x / L)
        A = mode_amplitude(depth, L)
        assert abs(A) == pytest.approx(amp, rel=1e-12)
        assert np.angle(A) == pytest.approx(phase, abs=1e-10)
        assert abs(mode_amplitude(depth, L, mode=2)) == pytest.approx(3e-4, rel=1e-10)
    stack = np.stack([np.full(n, 0.02), 0.02 + 1e-3 * np.cos(2 * np.pi * x / L)])
    assert np.allclose(np.abs(mode_amplitude(stack, L)), [0.0, 1e-3], atol=1e-15)
