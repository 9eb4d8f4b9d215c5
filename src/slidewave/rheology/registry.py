"""Rheology models selected by name from a case file, validated once at the edge.

    viscosity = { model = "mu_I", mu1 = 0.595, mu2 = 0.895, I0 = 0.25, d = 1e-3,
                  rho_s = 2600, nu_min = 1e-4, nu_max = 1.0 }

``make_viscosity``, ``make_particle_pressure`` and ``make_drag`` return frozen model objects;
a bad table raises ``RheologyError`` whose message is one line naming the field, e.g.
``viscosity.mu1: value -0.3 is not allowed (must be > 0)``. Unknown models list the known
names, unknown parameters are rejected by name, missing ones are reported as ``<missing>``.

Viscosity models and parameters (angles in degrees, all other units SI):

- newtonian: exactly one of nu [m^2/s] or mu [Pa s]; optional rho [kg/m^3], the reference
  density that gives nu_const when mu is given.
- drucker_prager, mohr_coulomb, matsuoka_nakai: exactly one of phi [deg] (friction angle)
  or mu (= sin phi); nu_min, nu_max [m^2/s].
- mu_I, mu_I_mohr_coulomb, mu_I_matsuoka_nakai: mu1, mu2, I0, d [m] (grain diameter),
  rho_s [kg/m^3] (grain density in I, the rho_g of II.29); nu_min, nu_max.
- mu_J: mu1, mu2, J0, phi_m, nu_c [m^2/s], rho_c [kg/m^3] (pore fluid); nu_min, nu_max.
- mu_I_regularised: as mu_I, plus alpha (default 1.9) and mu_inf (default 0) of Barker &
  Gray (2017).

Every frictional model also takes D_reg [1/s] (default 1e-12), the regularisation of ||D||.
Mohr-Coulomb and Matsuoka-Nakai variants need sin(phi) = mu < 1 (mu2 < 1 for mu(I)).

Particle pressure: critical_state (a [Pa], phi_rlp, phi_rcp); phi_I (+ rho_g, d, dphi,
phi_bar); phi_J (+ nu_c, rho_c, phi_m, S0 [1/s]). Drag: kozeny_carman (d, nu_c, rho_c);
permeability (kappa [m^2], nu_c, rho_c).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from .drag import ConstantPermeability, KozenyCarman
from .friction import (ConstantFriction, MuIFriction, MuJFriction, RegularisedMuIFriction,
                       barker_gray_I1N, barker_gray_min_mu_inf, mu_I_extended)
from .particle_pressure import CriticalStateLine, PhiIPressure, PhiJPressure
from .viscosity import D_REG_DEFAULT, FrictionalViscosity, NewtonianViscosity

__all__ = ["RheologyError", "make_viscosity", "make_particle_pressure", "make_drag",
           "VISCOSITY_MODELS", "PARTICLE_PRESSURE_MODELS", "DRAG_MODELS"]


class _Missing:
    def __repr__(self):
        return "<missing>"


MISSING = _Missing()


class RheologyError(ValueError):
    """Invalid rheology parameter: ``field`` (dotted path), offending ``value``, ``allowed``."""

    def __init__(self, field: str, value: Any, allowed: str):
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(f"{field}: value {_show(value)} is not allowed ({allowed})")


def _show(value) -> str:
    text = repr(value) if isinstance(value, str) or value is MISSING else str(value)
    return " ".join(text.split())  # one line whatever the value


@dataclass(frozen=True)
class _Param:
    name: str
    check: Callable[[float], bool]
    rule: str
    default: Any = MISSING


def _positive(name, default=MISSING):
    return _Param(name, lambda v: v > 0, "must be > 0", default)


def _nonneg(name, default=MISSING):
    return _Param(name, lambda v: v >= 0, "must be >= 0", default)


def _open(name, lo, hi, default=MISSING):
    return _Param(name, lambda v: lo < v < hi, f"must be > {lo} and < {hi}", default)


_TRUNC = (_nonneg("nu_min"), _positive("nu_max"), _positive("D_reg", D_REG_DEFAULT))
_MU_I = (_positive("mu1"), _positive("mu2"), _positive("I0"), _positive("d"),
         _positive("rho_s"))
_MU_J = (_positive("mu1"), _positive("mu2"), _positive("J0"), _open("phi_m", 0, 1),
         _positive("nu_c"), _positive("rho_c"))
_CSL = (_positive("a"), _open("phi_rlp", 0, 1), _open("phi_rcp", 0, 1))


def _number(field, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RheologyError(field, value, "must be a finite number")
    return float(value)


def _read(section: str, model: str, spec: Mapping, params, extra: tuple[str, ...] = ()):
    """Validate ``spec`` against ``params`` (+ names handled by the caller in ``extra``)."""
    known = [p.name for p in params] + list(extra)
    for key in spec:
        if key != "model" and key not in known:
            raise RheologyError(f"{section}.{key}", spec[key],
                                f"unknown parameter for model {model!r}; known: "
                                f"{', '.join(known)}")
    out = {}
    for p in params:
        field = f"{section}.{p.name}"
        value = spec.get(p.name, p.default)
        if value is None and p.default is None:  # optional, not given
            out[p.name] = None
            continue
        if value is MISSING:
            raise RheologyError(field, MISSING, f"required; {p.rule}")
        value = _number(field, value)
        if not p.check(value):
            raise RheologyError(field, value, p.rule)
        out[p.name] = value
    return out


def _exactly_one(section, spec, a, b, hint):
    has_a, has_b = a in spec, b in spec
    if has_a == has_b:
        field = f"{section}.{b if has_a else a}"
        value = spec[b] if has_a else MISSING
        raise RheologyError(field, value, f"give exactly one of {a} or {b}; {hint}")
    return a if has_a else b


def _truncation(section, vals):
    if vals["nu_max"] <= vals["nu_min"]:
        raise RheologyError(f"{section}.nu_max", vals["nu_max"],
                            f"must be > nu_min ({vals['nu_min']})")
    return dict(nu_min=vals["nu_min"], nu_max=vals["nu_max"], D_reg=vals["D_reg"])


def _mu2_order(section, vals, below_one: bool):
    if vals["mu2"] < vals["mu1"]:
        raise RheologyError(f"{section}.mu2", vals["mu2"], f"must be >= mu1 ({vals['mu1']})")
    if below_one and vals["mu2"] >= 1.0:
        raise RheologyError(f"{section}.mu2", vals["mu2"],
                            "must be < 1: it plays sin(phi) in this yield surface")


# --- viscosity ---------------------------------------------------------------------------

def _newtonian(section, model, spec):
    which = _exactly_one(section, spec, "nu", "mu", "nu in m^2/s or mu in Pa s")
    vals = _read(section, model, spec, (_positive(which), _positive("rho", None)))
    if which == "nu":
        return NewtonianViscosity(nu_value=vals["nu"], rho_ref=vals["rho"])
    return NewtonianViscosity(mu_value=vals["mu"], rho_ref=vals["rho"])


def _constant_friction(section, model, spec, surface):
    which = _exactly_one(section, spec, "phi", "mu", "phi: friction angle in degrees, "
                         "mu = sin(phi)")
    upper = 1.0 if surface in ("MC", "MN") else math.inf
    if which == "phi":
        first = _open("phi", 0, 90)
    elif upper < math.inf:
        first = _open("mu", 0, 1)
    else:
        first = _positive("mu")
    vals = _read(section, model, spec, (first,) + _TRUNC)
    mu = math.sin(math.radians(vals["phi"])) if which == "phi" else vals["mu"]
    return FrictionalViscosity(surface, ConstantFriction(mu), name=model,
                               **_truncation(section, vals))


def _mu_i(section, model, spec, surface):
    vals = _read(section, model, spec, _MU_I + _TRUNC)
    _mu2_order(section, vals, below_one=surface in ("MC", "MN"))
    fr = MuIFriction(vals["mu1"], vals["mu2"], vals["I0"], vals["d"], vals["rho_s"])
    return FrictionalViscosity(surface, fr, name=model, **_truncation(section, vals))


def _mu_j(section, model, spec):
    vals = _read(section, model, spec, _MU_J + _TRUNC)
    _mu2_order(section, vals, below_one=False)
    fr = MuJFriction(vals["mu1"], vals["mu2"], vals["J0"], vals["phi_m"], vals["nu_c"],
                     vals["rho_c"])
    return FrictionalViscosity("DP", fr, name=model, **_truncation(section, vals))


def _mu_i_regularised(section, model, spec):
    params = _MU_I + (_open("alpha", 0, 2, 1.9), _nonneg("mu_inf", 0.0)) + _TRUNC
    vals = _read(section, model, spec, params)
    _mu2_order(section, vals, below_one=False)
    I1N = barker_gray_I1N(vals["mu1"], vals["mu2"], vals["I0"], vals["mu_inf"])
    if I1N is None:
        need = barker_gray_min_mu_inf(vals["mu1"], vals["mu2"], vals["I0"])
        hint = "" if need is None else f", or add the high-I term mu_inf > {math.ceil(need * 1e3) / 1e3:g}"
        raise RheologyError(f"{section}.mu2", vals["mu2"],
                            f"mu(I) with these mu1, mu2, I0 (and mu_inf {vals['mu_inf']:g}) is nowhere "
                            f"well-posed; increase mu2 - mu1{hint}")
    mu_at = float(mu_I_extended(I1N, vals["mu1"], vals["mu2"], vals["I0"], vals["mu_inf"]))
    I1N = float(I1N)
    A_minus = I1N * math.exp(vals["alpha"] / mu_at ** 2)
    fr = RegularisedMuIFriction(vals["mu1"], vals["mu2"], vals["I0"], vals["d"],
                                vals["rho_s"], vals["alpha"], vals["mu_inf"], I1N, A_minus)
    return FrictionalViscosity("DP", fr, name=model, **_truncation(section, vals))


VISCOSITY_MODELS: dict[str, Callable] = {
    "newtonian": _newtonian,
    "drucker_prager": lambda s, m, sp: _constant_friction(s, m, sp, "DP"),
    "mohr_coulomb": lambda s, m, sp: _constant_friction(s, m, sp, "MC"),
    "matsuoka_nakai": lambda s, m, sp: _constant_friction(s, m, sp, "MN"),
    "mu_I": lambda s, m, sp: _mu_i(s, m, sp, "DP"),
    "mu_I_mohr_coulomb": lambda s, m, sp: _mu_i(s, m, sp, "MC"),
    "mu_I_matsuoka_nakai": lambda s, m, sp: _mu_i(s, m, sp, "MN"),
    "mu_J": _mu_j,
    "mu_I_regularised": _mu_i_regularised,
}


# --- particle pressure and drag ------------------------------------------------------------

def _csl_order(section, vals):
    if vals["phi_rcp"] <= vals["phi_rlp"]:
        raise RheologyError(f"{section}.phi_rcp", vals["phi_rcp"],
                            f"must be > phi_rlp ({vals['phi_rlp']})")


def _critical_state(section, model, spec):
    vals = _read(section, model, spec, _CSL)
    _csl_order(section, vals)
    return CriticalStateLine(vals["a"], vals["phi_rlp"], vals["phi_rcp"])


def _phi_i(section, model, spec):
    vals = _read(section, model, spec, _CSL + (_positive("rho_g"), _positive("d"),
                                              _positive("dphi"), _open("phi_bar", 0, 1)))
    _csl_order(section, vals)
    return PhiIPressure(vals["a"], vals["phi_rlp"], vals["phi_rcp"], vals["rho_g"], vals["d"],
                        vals["dphi"], vals["phi_bar"])


def _phi_j(section, model, spec):
    vals = _read(section, model, spec, _CSL + (_positive("nu_c"), _positive("rho_c"),
                                              _open("phi_m", 0, 1), _positive("S0")))
    _csl_order(section, vals)
    if vals["phi_m"] > vals["phi_rcp"]:
        raise RheologyError(f"{section}.phi_m", vals["phi_m"],
                            f"must be <= phi_rcp ({vals['phi_rcp']})")
    return PhiJPressure(vals["a"], vals["phi_rlp"], vals["phi_rcp"], vals["nu_c"],
                        vals["rho_c"], vals["phi_m"], vals["S0"])


PARTICLE_PRESSURE_MODELS: dict[str, Callable] = {
    "critical_state": _critical_state, "phi_I": _phi_i, "phi_J": _phi_j,
}


def _kozeny_carman(section, model, spec):
    vals = _read(section, model, spec, (_positive("d"), _positive("nu_c"), _positive("rho_c")))
    return KozenyCarman(vals["d"], vals["nu_c"], vals["rho_c"])


def _permeability(section, model, spec):
    vals = _read(section, model, spec, (_positive("kappa"), _positive("nu_c"),
                                        _positive("rho_c")))
    return ConstantPermeability(vals["kappa"], vals["nu_c"], vals["rho_c"])


DRAG_MODELS: dict[str, Callable] = {"kozeny_carman": _kozeny_carman,
                                    "permeability": _permeability}


def _make(table: dict, spec: Mapping, section: str):
    if not isinstance(spec, Mapping):
        raise RheologyError(section, spec, "must be a table with a 'model' key")
    model = spec.get("model", MISSING)
    if model not in table:
        raise RheologyError(f"{section}.model", model, f"one of: {', '.join(table)}")
    return table[model](section, model, spec)


def make_viscosity(spec: Mapping, section: str = "viscosity"):
    """Viscosity model (NewtonianViscosity or FrictionalViscosity) from a case-file table.

    ``section`` prefixes field names in errors (e.g. "phases.slide.viscosity").
    """
    return _make(VISCOSITY_MODELS, spec, section)


def make_particle_pressure(spec: Mapping, section: str = "particle_pressure"):
    """Particle pressure model (CriticalStateLine, PhiIPressure, PhiJPressure) from a table."""
    return _make(PARTICLE_PRESSURE_MODELS, spec, section)


def make_drag(spec: Mapping, section: str = "drag"):
    """Drag model (KozenyCarman, ConstantPermeability) from a case-file table."""
    return _make(DRAG_MODELS, spec, section)
