"""Granular viscosities: yield surfaces, ordering, monotonicity, truncation, finite gradients."""
import math
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp

from slidewave.rheology.registry import make_viscosity
from slidewave.rheology.viscosity import nu_max_estimate
from slidewave.rheology.yield_surfaces import (f_mohr_coulomb_invariants, k_mn, lode_factor_mc,
                                               lode_factor_mn)

B = 16  # batch size of every property test: one compilation per model
TRUNC = {"nu_min": 1e-4, "nu_max": 1.0}
MU_I = {"mu1": 0.595, "mu2": 0.895, "I0": 0.25, "d": 1e-3, "rho_s": 2600.0}  # Table II.1
SPECS = {
    "drucker_prager": {"phi": 36.5},
    "mohr_coulomb": {"phi": 36.5},
    "matsuoka_nakai": {"phi": 36.5},
    "mu_I": MU_I,
    "mu_I_mohr_coulomb": MU_I,
    "mu_I_matsuoka_nakai": MU_I,
    "mu_J": {"mu1": 0.34, "mu2": 0.74, "J0": 0.005, "phi_m": 0.585, "nu_c": 1.2e-5,
             "rho_c": 1000.0},  # Table II.2
    # Barker & Gray's own example values (Table II.1 values have no well-posed range)
    "mu_I_regularised": {"mu1": 0.342, "mu2": 0.557, "I0": 0.069, "d": 5e-4, "rho_s": 2500.0},
}
MODELS = {name: make_viscosity({"model": name, **spec, **TRUNC}) for name, spec in SPECS.items()}
RHO = 1430.0


@jax.jit
def evaluate_all(D, p):
    """eta_raw, nu and the friction coefficient mu of every model for a batch (B, 3, 3), (B,).

    One program for all models: XLA compiles it about twice as fast as one per model.
    """
    return {name: dict(eta=m.eta_raw(D, p), nu=m.nu(D, p, RHO), mu=m.mu(D, p))
            for name, m in MODELS.items()}


@jax.jit
def gradients_all(D, p):
    """d/dD and d/dp of nu + eta_raw of every model, per batch entry (entries independent)."""
    def grad(m):
        return jax.grad(lambda D, p: jnp.sum(m.nu(D, p, RHO) + m.eta_raw(D, p)),
                        argnums=(0, 1))(D, p)
    return {name: grad(m) for name, m in MODELS.items()}


def rotations(angles):
    a, b, c = angles[:, 0], angles[:, 1], angles[:, 2]
    z, o = np.zeros_like(a), np.ones_like(a)
    Rz = np.stack([np.stack([np.cos(a), -np.sin(a), z], -1),
                   np.stack([np.sin(a), np.cos(a), z], -1), np.stack([z, z, o], -1)], -2)
    Ry = np.stack([np.stack([np.cos(b), z, np.sin(b)], -1), np.stack([z, o, z], -1),
                   np.stack([-np.sin(b), z, np.cos(b)], -1)], -2)
    Rx = np.stack([np.stack([o, z, z], -1), np.stack([z, np.cos(c), -np.sin(c)], -1),
                   np.stack([z, np.sin(c), np.cos(c)], -1)], -2)
    return Rz @ Ry @ Rx


def with_principal(d, angles, scale):
    """Batch of D = scale R diag(d) R^T."""
    R = rotations(angles)
    return scale[:, None, None] * np.einsum("bij,j,bkj->bik", R, np.asarray(d, float), R)


def general_D(entries, scale):
    """Batch of traceless symmetric D with norm ``scale`` from 6 entries each."""
    i, j = np.triu_indices(3)
    S = np.zeros((len(entries), 3, 3))
    S[:, i, j] = entries
    S = S + np.swapaxes(S, 1, 2) - S * np.eye(3)
    S -= np.trace(S, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3)
    n = np.sqrt(0.5 * np.sum(S * S, axis=(1, 2)))
    S[n < 1e-3] = np.diag([-1.0, 0.0, 1.0])
    n = np.sqrt(0.5 * np.sum(S * S, axis=(1, 2)))
    return S / n[:, None, None] * scale[:, None, None]


entries_st = hnp.arrays(np.float64, (B, 6), elements=st.floats(-1, 1))
angles_st = hnp.arrays(np.float64, (B, 3), elements=st.floats(0, 2 * math.pi))
log_scale_st = hnp.arrays(np.float64, (B,), elements=st.floats(-3, 3))
log_p_st = hnp.arrays(np.float64, (B,), elements=st.floats(0, 5))
prop = settings(max_examples=25, deadline=None)


# --- equal at Lode angle 0 ---------------------------------------------------------------

@prop
@given(angles_st, log_scale_st, log_p_st)
def test_dp_mc_mn_equal_at_lode_zero(angles, ls, lp):
    D = with_principal((-1.0, 0.0, 1.0), angles, 10.0 ** ls)
    p = 10.0 ** lp
    for trio in (("drucker_prager", "mohr_coulomb", "matsuoka_nakai"),
                 ("mu_I", "mu_I_mohr_coulomb", "mu_I_matsuoka_nakai")):
        out = evaluate_all(D, p)
        dp, mc, mn = (np.asarray(out[m]["eta"]) for m in trio)
        np.testing.assert_allclose(mc, dp, rtol=1e-9)
        np.testing.assert_allclose(mn, dp, rtol=1e-9)


# --- stresses on the yield surface ------------------------------------------------------

def mc_f(T, mu):
    t = np.linalg.eigvalsh(T)
    return (t[:, -1] - t[:, 0]) / (-(t[:, -1] + t[:, 0])) - mu


def mn_f(T, mu):
    w = np.linalg.eigvalsh(T)
    I1, I2, I3 = w.sum(1), w[:, 0] * w[:, 1] + w[:, 1] * w[:, 2] + w[:, 0] * w[:, 2], w.prod(1)
    return I1 * I2 / I3 - k_mn(mu)


@prop
@given(entries_st, log_scale_st, log_p_st)
def test_mc_and_mn_stresses_lie_on_their_yield_surfaces(entries, ls, lp):
    D = general_D(entries, 10.0 ** ls)
    p = 10.0 ** lp
    for name, f in (("mohr_coulomb", mc_f), ("mu_I_mohr_coulomb", mc_f),
                    ("matsuoka_nakai", mn_f), ("mu_I_matsuoka_nakai", mn_f)):
        out = evaluate_all(D, p)[name]
        eta, mu = np.asarray(out["eta"]), np.asarray(out["mu"])
        T = -p[:, None, None] * np.eye(3) + 2 * eta[:, None, None] * D
        np.testing.assert_allclose(f(T, mu), 0.0, atol=1e-10, err_msg=name)
        if f is mc_f:  # the invariant form (I.27), applied to sigma = -T, agrees
            np.testing.assert_allclose(f_mohr_coulomb_invariants(jnp.asarray(T), mu), 0.0,
                                       atol=1e-10)


# --- ordering at +-30 deg (Table I.1) ------------------------------------------------------

factors = jax.jit(lambda D, mu: (lode_factor_mc(D, mu), lode_factor_mn(D, mu)))


@prop
@given(angles_st, log_scale_st, hnp.arrays(np.float64, (B,), elements=st.floats(30, 60)))
def test_ordering_of_table_I1_at_plus_minus_30(angles, ls, phi):
    mu = np.sin(np.radians(phi))
    s = 10.0 ** ls
    mc, mn = (np.asarray(v) for v in factors(with_principal((-2, 1, 1), angles, s / 3 ** .5), mu))
    assert np.all(mc > mn) and np.all(mn > 1.0)           # -30 deg (TXC): MC > MN > DP
    mc, mn = (np.asarray(v) for v in factors(with_principal((2, -1, -1), angles, s / 3 ** .5), mu))
    assert np.all(mc < 1.0) and np.all(mn < mc)           # +30 deg (TXE): DP > MC > MN


def test_mc_exceeds_dp_in_extension_below_27p6_deg():
    """Beyond the thesis: DP > MC at +30 deg only if sin(phi) > 2 sqrt(3) - 3 (phi > 27.65 deg)."""
    D = np.broadcast_to(np.diag([2.0, -1.0, -1.0]) / 3 ** 0.5, (B, 3, 3))
    mu_c = 2 * 3 ** 0.5 - 3
    mu = np.full(B, mu_c)
    mu[1], mu[2] = 0.9 * mu_c, 1.1 * mu_c
    mc, mn = (np.asarray(v) for v in factors(D, mu))
    assert mc[0] == pytest.approx(1.0, abs=1e-12)
    assert mc[1] > 1.0 > mc[2]
    assert mn[1] < 1.0  # MN stays below DP


# --- monotonicity, truncation, gradients ------------------------------------------------------

@prop
@given(entries_st, log_scale_st, log_p_st)
def test_viscosity_grows_with_p_and_falls_with_strain_rate(entries, ls, lp):
    D = general_D(entries, 10.0 ** ls)
    p = 10.0 ** lp
    all_base, all_p, all_D = evaluate_all(D, p), evaluate_all(D, 1.5 * p), evaluate_all(2 * D, p)
    for name in MODELS:
        base, more_p, more_D = all_base[name], all_p[name], all_D[name]
        for key in ("eta", "nu"):
            b, hp, hd = (np.asarray(o[key]) for o in (base, more_p, more_D))
            assert np.all(hp >= b * (1 - 1e-12)), (name, key)
            assert np.all(hd <= b * (1 + 1e-12)), (name, key)
        assert np.all(np.asarray(more_p["eta"]) > np.asarray(base["eta"])), name


@prop
@given(entries_st, hnp.arrays(np.float64, (B,), elements=st.floats(-8, 4)),
       hnp.arrays(np.float64, (B,), elements=st.floats(-1e3, 1e5)))
def test_truncation_bounds_and_finite_gradients(entries, ls, p):
    D = general_D(entries, 10.0 ** ls)
    D[:3] = 0.0                                              # no deformation
    D[3] = np.diag([-2.0, 1.0, 1.0]) / 3 ** 0.5              # exactly -30 deg
    D[4] = np.diag([2.0, -1.0, -1.0]) / 3 ** 0.5             # exactly +30 deg
    p[5:8] = (0.0, -1.0, 1e-300)
    values, grads = evaluate_all(D, p), gradients_all(D, p)
    for name, model in MODELS.items():
        nu = np.asarray(values[name]["nu"])
        assert np.all((nu >= model.nu_min) & (nu <= model.nu_max)), name
        assert np.all(nu[p <= 0] == model.nu_min), name
        assert np.all(nu[:3][p[:3] > 1e-3] == model.nu_max), name     # D = 0 -> nu_max
        for g in grads[name]:
            assert np.all(np.isfinite(np.asarray(g))), name


# --- hand calculations ---------------------------------------------------------------------

def simple_shear(gamma):
    return jnp.array([[0.0, gamma / 2, 0.0], [gamma / 2, 0.0, 0.0], [0.0, 0.0, 0.0]])


def test_mu_I_viscosity_by_hand():
    # ||D|| = 1 (gamma_dot = 2), p = 1000 Pa, Table II.1: I = 2 d ||D|| sqrt(rho_g / p)
    I = 2 * 1e-3 * 1.0 * math.sqrt(2600 / 1000)
    mu = 0.595 + 0.3 * I / (0.25 + I)
    nu = float(MODELS["mu_I"].nu(simple_shear(2.0), 1000.0, RHO))
    assert I == pytest.approx(3.2249e-3, rel=1e-4)
    assert nu == pytest.approx(mu * 1000 / (2 * 1.0) / RHO, rel=1e-12)
    assert nu == pytest.approx(0.209378, rel=1e-5)


def test_mu_J_viscosity_by_hand():
    # ||S|| = 1 1/s, p = 100 Pa, Table II.2: J = 2 ||S|| nu_c rho_c / p = 2.4e-4
    J = 2 * 1.0 * 1.2e-5 * 1000 / 100
    mu = 0.34 + 0.4 * J / (0.005 + J) + J + 2.5 * 0.585 * math.sqrt(J)
    assert mu == pytest.approx(0.3812175, rel=1e-6)
    eta = float(MODELS["mu_J"].eta_raw(simple_shear(2.0), 100.0))
    assert eta == pytest.approx(mu * 100 / 2, rel=1e-12)


def test_drucker_prager_is_I24_and_truncated():
    model = MODELS["drucker_prager"]
    mu = math.sin(math.radians(36.5))
    D = simple_shear(0.5)  # ||D|| = 0.25
    assert float(model.eta_raw(D, 200.0)) == pytest.approx(mu * 200 / (2 * 0.25), rel=1e-12)
    assert float(model.nu(D, 200.0, RHO)) == pytest.approx(mu * 200 / 0.5 / RHO, rel=1e-12)
    assert float(model.nu(D, 1e7, RHO)) == 1.0 and float(model.nu(D, 1e-9, RHO)) == 1e-4


def test_fields_and_static_jit_argument():
    model = MODELS["mu_I_matsuoka_nakai"]
    D = jnp.broadcast_to(simple_shear(1.0), (4, 5, 3, 3))
    p = jnp.full((4, 5), 500.0)
    f = jax.jit(lambda m, D, p: m.nu(D, p, RHO), static_argnums=0)
    assert f(model, D, p).shape == (4, 5)
    assert model == make_viscosity({"model": "mu_I_matsuoka_nakai", **MU_I, **TRUNC})
    assert hash(model) == hash(make_viscosity({"model": "mu_I_matsuoka_nakai", **MU_I, **TRUNC}))


def test_nu_max_estimate():
    """(II.69) with eps = 1/10: H = 0.1 m gives about 1 m^2/s as the thesis states (II.3)."""
    assert nu_max_estimate(0.1) == pytest.approx(10 * math.sqrt(9.81 * 1e-3), rel=1e-12)
    assert 0.9 < nu_max_estimate(0.1) < 1.1


def test_lode_angle_from_another_strain_rate():
    """eta_raw(D, p, D_lode) takes ||D|| from D and only the Lode factor from D_lode: MC with
    simple shear D and a triaxial-compression D_lode is the shear viscosity times g_MC(-30 deg)
    (I.28); DP ignores D_lode."""
    shear = np.zeros((3, 3))
    shear[0, 1] = shear[1, 0] = 2.0                       # ||D|| = 2, theta = 0
    txc = np.diag([-2.0, 1.0, 1.0])                       # theta = -30 deg
    p = 1000.0
    mc, dp = make_viscosity({"model": "mohr_coulomb", "phi": 36.5, **TRUNC}), MODELS["drucker_prager"]
    mu = math.sin(math.radians(36.5))
    g_txc = math.sqrt(3) / (math.sqrt(3) * math.cos(-math.pi / 6) + math.sin(-math.pi / 6) * mu)
    assert float(mc.eta_raw(shear, p)) == pytest.approx(mu * p / 4.0, rel=1e-6)  # g = 1 in shear
    assert float(mc.eta_raw(shear, p, txc)) == pytest.approx(mu * p * g_txc / 4.0, rel=1e-6)
    assert float(mc.nu(shear, p, RHO, txc)) == pytest.approx(min(mu * p * g_txc / 4.0 / RHO, 1.0), rel=1e-6)
    assert float(dp.eta_raw(shear, p, txc)) == float(dp.eta_raw(shear, p))


def test_filtered_121():
    """(1/4, 1/2, 1/4) along each grid axis: constants and linear fields pass unchanged inside,
    a checkerboard along one axis vanishes inside, trailing (tensor) axes are not filtered."""
    from slidewave.numerics.kinematics import filtered_121

    i, k = np.meshgrid(np.arange(8.0), np.arange(6.0), indexing="ij")
    lin = np.stack([2.0 * i - 3.0 * k + 1.0, np.ones_like(i)], axis=-1)  # (8, 6, 2)
    out = np.asarray(filtered_121(jnp.asarray(lin), 2))
    np.testing.assert_allclose(out[1:-1, 1:-1], lin[1:-1, 1:-1], rtol=0, atol=1e-13)
    np.testing.assert_allclose(out[..., 1], 1.0, rtol=0, atol=1e-15)
    chk = (-1.0) ** i
    np.testing.assert_allclose(np.asarray(filtered_121(jnp.asarray(chk), 2))[1:-1], 0.0, atol=1e-15)
    # the edge cells see themselves beyond the domain: 1 - 1/4 (1 + 1) ... at i = 0: (1/4 + 1/2) 1 - 1/4 = 1/2
    np.testing.assert_allclose(np.asarray(filtered_121(jnp.asarray(chk), 2))[0], 0.5, atol=1e-15)
