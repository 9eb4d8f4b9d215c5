"""Case files: TOML read once at the edge, checked by pydantic, handed on as a frozen ``Case``.

A case file describes one run: the domain and grid, the materials (density and a viscosity
spec for the rheology registry), the initial fill, embedded solids, boundary conditions,
physics switches, time stepping, solver tolerances, outputs and probes.  ``load_case`` reads
the file, applies ``--set key=value`` overrides and validates everything, including the
cross-references (material names, coordinates inside the domain, sides that exist).  Any
problem becomes a ``CaseError`` whose message is one line::

    domain.cells: must be divisible by 4 for the multigrid (got [128, 62]; allowed: ...)

Numerics never read a case file: they get ``case.grid()`` and plain values from ``Case``.
Defaults that depend on other entries are resolved while validating, so a ``Case`` holds
every value the run will use (gravity vector, all boundary sides, output interval,
viscous tolerance) and ``to_dict()`` records them in ``summary.json``.
"""
from __future__ import annotations

import copy
import difflib
import inspect
import json
import math
import re
import tomllib
import types
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping, Sequence, Union, get_args, get_origin

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)
from pydantic_core import PydanticCustomError

from slidewave.grid.mac import Grid

__all__ = [
    "CaseError",
    "Case",
    "load_case",
    "parse_case",
    "apply_overrides",
    "PROBE_FIELDS",
    "VTK_FIELDS",
    "SHAPES",
]


# --------------------------------------------------------------------------------------
# errors
# --------------------------------------------------------------------------------------
class CaseError(Exception):
    """A problem with a case file or an override; ``str()`` is one line.

    Form: ``<field.path>: <problem> (got <value>; allowed: <what>)``.  The parts are kept
    as attributes ``field``, ``problem``, ``got`` and ``allowed`` (``None`` where unknown).
    """

    def __init__(self, message: str, *, field: str | None = None, problem: str | None = None,
                 got: str | None = None, allowed: str | None = None):
        message = " ".join(str(message).split())  # guarantee a single line
        super().__init__(message)
        self.field = field
        self.problem = problem
        self.got = got
        self.allowed = allowed

    @classmethod
    def make(cls, field: str, problem: str, got: Any = ..., allowed: str | None = None,
             *, shown: str | None = None) -> "CaseError":
        got_s = shown if shown is not None else ("nothing" if got is ... else _show(got))
        tail = [f"got {got_s}"]
        if allowed:
            tail.append(f"allowed: {allowed}")
        return cls(f"{field}: {problem} ({'; '.join(tail)})", field=field, problem=problem,
                   got=got_s, allowed=allowed)


def _show(value: Any, limit: int = 80) -> str:
    """A short, single-line, TOML-like rendering of a value for messages."""
    try:
        s = json.dumps(value, default=str, ensure_ascii=False)
    except (TypeError, ValueError):
        s = repr(value)
    s = " ".join(s.split())
    return s if len(s) <= limit else s[: limit - 3] + "..."


def _invalid(problem: str, got: Any, allowed: str, at: Sequence[str | int] | str = ()) -> PydanticCustomError:
    """Error raised inside validators; ``at`` extends (or, at case level, is) the field path."""
    if isinstance(at, str):
        at = tuple(at.split(".")) if at else ()
    return PydanticCustomError(
        "case_invalid", "{problem}",
        {"problem": problem, "got_value": got, "allowed": allowed, "at": tuple(at)},
    )


# --------------------------------------------------------------------------------------
# small types
# --------------------------------------------------------------------------------------
def _as_tuple(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


def _as_nested_tuple(v: Any) -> Any:
    if isinstance(v, list):
        return tuple(tuple(p) if isinstance(p, list) else p for p in v)
    return v


Vec = Annotated[tuple[float, ...], BeforeValidator(_as_tuple)]
Pair = Annotated[tuple[float, float], BeforeValidator(_as_tuple)]
IntVec = Annotated[tuple[int, ...], BeforeValidator(_as_tuple)]
StrList = Annotated[tuple[str, ...], BeforeValidator(_as_tuple)]
Points = Annotated[tuple[Annotated[tuple[float, float], BeforeValidator(_as_tuple)], ...],
                   BeforeValidator(_as_nested_tuple)]

NAME_RE = r"^[A-Za-z0-9_-]+$"
SIDES_2D = ("x_lo", "x_hi", "y_lo", "y_hi")
SIDES_3D = SIDES_2D + ("z_lo", "z_hi")
VTK_FIELDS = ("alpha", "u", "p", "rho", "nu")
PROBE_FIELDS = ("p", "u", "rho", "nu", "speed", "alpha.<material>")
SHAPES = ("box", "polygon", "sphere", "cylinder", "below", "plane", "ring")
BOUNDARY_TYPES = ("no_slip", "free_slip", "open", "inlet", "axis", "periodic")
PROBE_TYPES = ("point", "gauge", "line", "extent", "integral")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


# --------------------------------------------------------------------------------------
# domain and materials
# --------------------------------------------------------------------------------------
class Domain(_Model):
    mode: Literal["planar", "axisymmetric"] = Field(
        "planar", description='"planar" (2D or 3D) or "axisymmetric" (2D r, z)')
    lo: Vec = Field(description="2 or 3 numbers (m), one per axis")
    hi: Vec = Field(description="2 or 3 numbers (m), hi > lo on every axis")
    cells: IntVec = Field(description="2 or 3 positive integers, each divisible by 4")

    @model_validator(mode="after")
    def _check(self):
        n = len(self.cells)
        if n not in (2, 3):
            raise _invalid("need 2 or 3 entries", list(self.cells), "2 (2D) or 3 (3D) cell counts", "cells")
        for key in ("lo", "hi"):
            v = getattr(self, key)
            if len(v) != n:
                raise _invalid(f"has {len(v)} entries but cells has {n}", list(v),
                               f"{n} numbers, same length as cells", key)
        bad = [c for c in self.cells if c <= 0]
        if bad:
            raise _invalid("cell counts must be positive", list(self.cells), "integers > 0, divisible by 4", "cells")
        bad = [c for c in self.cells if c % 4]
        if bad:
            raise _invalid(f"must be divisible by 4 for the multigrid ({', '.join(map(str, bad))} is not)",
                           list(self.cells), "positive multiples of 4, e.g. "
                           + str([max(4, 4 * round(c / 4)) for c in self.cells]).replace(" ", ""), "cells")
        for d in range(n):
            if not self.hi[d] > self.lo[d]:
                raise _invalid(f"hi[{d}] must be greater than lo[{d}] = {self.lo[d]:g}", list(self.hi),
                               "hi > lo on every axis", "hi")
        if self.mode == "axisymmetric":
            if n != 2:
                raise _invalid("axisymmetric domains are 2D (r, z)", list(self.cells), "2 cell counts", "cells")
            if self.lo[0] < 0:
                raise _invalid("the radius cannot be negative", list(self.lo), "lo[0] >= 0", "lo")
        return self

    @property
    def ndim(self) -> int:
        return len(self.cells)

    @property
    def axisymmetric(self) -> bool:
        return self.mode == "axisymmetric"


def _rheology_registry():
    """The rheology registry module, or None if this installation has none."""
    try:
        from slidewave.rheology import registry  # noqa: PLC0415 (optional, written elsewhere)
    except ImportError:
        return None
    return registry if hasattr(registry, "make_viscosity") else None


def _newtonian_check(spec: Mapping[str, Any]) -> None:
    if spec.get("model") != "newtonian":
        raise _invalid(f"unknown viscosity model {spec.get('model')!r} (the rheology registry is not installed)",
                       dict(spec), 'model = "newtonian" with nu or mu', "viscosity")
    extra = sorted(set(spec) - {"model", "nu", "mu"})
    if extra:
        raise _invalid(f"unknown key {extra[0]!r} for the newtonian model", dict(spec),
                       "model, nu (m2/s) or mu (Pa s)", "viscosity")
    given = [k for k in ("nu", "mu") if k in spec]
    if len(given) != 1:
        raise _invalid("give exactly one of nu or mu", dict(spec), "nu > 0 (m2/s) or mu > 0 (Pa s)", "viscosity")
    v = spec[given[0]]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
        raise _invalid(f"{given[0]} must be a positive number", dict(spec),
                       "nu > 0 (m2/s) or mu > 0 (Pa s)", "viscosity")


class Material(_Model):
    density: float = Field(gt=0, description="density > 0 (kg/m3)")
    viscosity: dict[str, Any] = Field(
        description='a table with "model" and its parameters, e.g. { model = "newtonian", nu = 1e-6 }')

    @model_validator(mode="after")
    def _check_viscosity(self):
        spec = self.viscosity
        if not isinstance(spec.get("model"), str):
            raise _invalid('needs a "model" name', spec, 'a table with model = "<name>" and its parameters',
                           "viscosity")
        reg = _rheology_registry()
        if reg is None:
            _newtonian_check(spec)
            return self
        errors: tuple[type[BaseException], ...] = (ValueError, TypeError, KeyError)
        rerr = getattr(reg, "RheologyError", None)
        if isinstance(rerr, type) and issubclass(rerr, BaseException):
            errors = (rerr,) + errors
        kwargs = {}
        try:  # pass the density along if the registry wants it (mu -> nu)
            if "density" in inspect.signature(reg.make_viscosity).parameters:
                kwargs["density"] = self.density
        except (TypeError, ValueError):
            pass
        try:
            reg.make_viscosity(dict(spec), **kwargs)
        except errors as e:  # noqa: PERF203
            field, allowed = getattr(e, "field", None), getattr(e, "allowed", None)
            if isinstance(field, str) and field.split(".")[0] == "viscosity" and allowed:
                # structured RheologyError: field "viscosity.<key>", value, allowed
                value = getattr(e, "value", None)
                if value is getattr(reg, "MISSING", object()) or type(value).__name__ == "_Missing":
                    raise _invalid("missing required key", ..., str(allowed), field) from None
                raise _invalid("not allowed", value, str(allowed), field) from None
            msg = str(e).strip() or type(e).__name__
            if isinstance(e, KeyError):
                msg = f"missing or unknown key {msg}"
            raise _invalid(msg, spec, _registry_allowed(reg), "viscosity") from None
        return self


def _registry_allowed(reg) -> str:
    for attr in ("VISCOSITY_MODELS", "MODELS", "REGISTRY", "models", "available_models"):
        m = getattr(reg, attr, None)
        if callable(m):
            try:
                m = m()
            except Exception:  # noqa: BLE001 (only used to phrase a message)
                m = None
        if isinstance(m, Mapping) or isinstance(m, (list, tuple, set, frozenset)):
            names = sorted(str(k) for k in m)
            if names:
                return "models " + ", ".join(names)
    return "a model known to slidewave.rheology.registry"


# --------------------------------------------------------------------------------------
# shapes (initial regions and solids share them)
# --------------------------------------------------------------------------------------
class _Shape(_Model):
    def bbox(self, dom: Domain) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Bounding box (lo, hi) of the shape, unclipped (infinite where the shape is unbounded)."""
        raise NotImplementedError

    def check_dims(self, dom: Domain, path: str) -> None:
        """Raise a case-level error if the shape does not fit the domain's dimension."""

    def intersects(self, dom: Domain) -> bool:
        lo, hi = self.bbox(dom)
        return all(l < dh and h > dl for l, h, dl, dh in zip(lo, hi, dom.lo, dom.hi))


def _need_len(vec: Sequence[float], n: int, path: str, what: str = "numbers") -> None:
    if len(vec) != n:
        raise _invalid(f"needs {n} entries for a {n}D domain", list(vec), f"{n} {what}", path)


def _zrange(z: tuple[float, float], path: str = "z") -> None:
    if not z[1] > z[0]:
        raise _invalid("z must be [lo, hi] with hi > lo", list(z), "[z_lo, z_hi] with z_hi > z_lo", path)


class BoxShape(_Shape):
    shape: Literal["box"] = Field(description="box")
    lo: Vec = Field(description="lower corner, one number per axis (m)")
    hi: Vec = Field(description="upper corner, one number per axis (m), hi > lo")

    @model_validator(mode="after")
    def _check(self):
        if len(self.lo) != len(self.hi):
            raise _invalid("lo and hi differ in length", list(self.hi), f"{len(self.lo)} numbers like lo", "hi")
        if any(not h > l for l, h in zip(self.lo, self.hi)):
            raise _invalid("hi must be greater than lo on every axis", list(self.hi),
                           f"hi > lo = {_show(list(self.lo))}", "hi")
        return self

    def check_dims(self, dom, path):
        _need_len(self.lo, dom.ndim, f"{path}.lo")
        _need_len(self.hi, dom.ndim, f"{path}.hi")

    def bbox(self, dom):
        return self.lo, self.hi


class PolygonShape(_Shape):
    shape: Literal["polygon"] = Field(description="polygon")
    points: Points = Field(min_length=3, description="at least 3 points [x, y] (2D only)")

    def check_dims(self, dom, path):
        if dom.ndim != 2:
            raise _invalid("polygons exist only in 2D domains", "polygon", "box, sphere, cylinder, below, plane in 3D",
                           f"{path}.shape")

    def bbox(self, dom):
        xs, ys = zip(*self.points)
        return (min(xs), min(ys)), (max(xs), max(ys))


class SphereShape(_Shape):
    shape: Literal["sphere"] = Field(description="sphere")
    center: Vec = Field(description="centre, one number per axis (m)")
    radius: float = Field(gt=0, description="radius > 0 (m)")

    def check_dims(self, dom, path):
        _need_len(self.center, dom.ndim, f"{path}.center")

    def bbox(self, dom):
        return tuple(c - self.radius for c in self.center), tuple(c + self.radius for c in self.center)


class CylinderShape(_Shape):
    """Vertical cylinder: axis along the last (vertical) axis; in axisymmetric mode r < radius."""
    shape: Literal["cylinder"] = Field(description="cylinder")
    center: Pair | None = Field(None, description="axis position [x, y] (m) in 3D; omit in axisymmetric mode")
    radius: float = Field(gt=0, description="radius > 0 (m)")
    z: Pair = Field(description="vertical extent [z_lo, z_hi] (m), z_hi > z_lo")

    @model_validator(mode="after")
    def _check(self):
        _zrange(self.z)
        return self

    def check_dims(self, dom, path):
        if dom.axisymmetric:
            if self.center is not None:
                raise _invalid("omit center in axisymmetric mode (the cylinder is r < radius)",
                               list(self.center), "no center key", f"{path}.center")
        elif dom.ndim == 3:
            if self.center is None:
                raise _invalid("a 3D cylinder needs its axis position", None, "center = [x, y] (m)", f"{path}.center")
        else:
            raise _invalid("cylinders need a 3D or axisymmetric domain", "cylinder",
                           "box, polygon, sphere, below, plane in planar 2D", f"{path}.shape")

    def bbox(self, dom):
        if dom.axisymmetric:
            return (0.0, self.z[0]), (self.radius, self.z[1])
        cx, cy = self.center
        return (cx - self.radius, cy - self.radius, self.z[0]), (cx + self.radius, cy + self.radius, self.z[1])


class BelowShape(_Shape):
    """Everything below a level of the last (vertical) axis."""
    shape: Literal["below"] = Field(description="below")
    level: float = Field(description="vertical coordinate (m); the region is everything below it")

    def bbox(self, dom):
        lo = tuple(-math.inf for _ in dom.lo)
        hi = tuple(math.inf for _ in dom.hi[:-1]) + (self.level,)
        return lo, hi


class PlaneShape(_Shape):
    """Half-space (x - point) . normal <= 0: the normal points out of the region."""
    shape: Literal["plane"] = Field(description="plane")
    point: Vec = Field(description="a point on the plane, one number per axis (m)")
    normal: Vec = Field(description="normal pointing out of the region, one number per axis, not zero")

    @model_validator(mode="after")
    def _check(self):
        if not any(n != 0 for n in self.normal):
            raise _invalid("normal must not be zero", list(self.normal), "a non-zero vector", "normal")
        return self

    def check_dims(self, dom, path):
        _need_len(self.point, dom.ndim, f"{path}.point")
        _need_len(self.normal, dom.ndim, f"{path}.normal")

    def intersects(self, dom):
        import itertools
        corners = itertools.product(*zip(dom.lo, dom.hi))
        return any(sum((c - p) * n for c, p, n in zip(cc, self.point, self.normal)) < 0 for cc in corners)


class RingShape(_Shape):
    """Annulus r_inner <= r <= r_outer, z_lo <= z <= z_hi of an axisymmetric domain."""
    shape: Literal["ring"] = Field(description="ring")
    r_inner: float = Field(ge=0, description="inner radius >= 0 (m)")
    r_outer: float = Field(gt=0, description="outer radius > r_inner (m)")
    z: Pair = Field(description="vertical extent [z_lo, z_hi] (m), z_hi > z_lo")

    @model_validator(mode="after")
    def _check(self):
        if not self.r_outer > self.r_inner:
            raise _invalid(f"r_outer must exceed r_inner = {self.r_inner:g}", self.r_outer, "r_outer > r_inner",
                           "r_outer")
        _zrange(self.z)
        return self

    def check_dims(self, dom, path):
        if not dom.axisymmetric:
            raise _invalid("rings need an axisymmetric domain", "ring", "box, polygon, sphere, cylinder, below, plane",
                           f"{path}.shape")

    def bbox(self, dom):
        return (self.r_inner, self.z[0]), (self.r_outer, self.z[1])


class _RegionPart(_Model):
    component: str = Field(description="a material name")
    velocity: Vec | None = Field(None, description="initial velocity, one number per axis (m/s)")


class BoxRegion(_RegionPart, BoxShape): pass
class PolygonRegion(_RegionPart, PolygonShape): pass
class SphereRegion(_RegionPart, SphereShape): pass
class CylinderRegion(_RegionPart, CylinderShape): pass
class BelowRegion(_RegionPart, BelowShape): pass
class PlaneRegion(_RegionPart, PlaneShape): pass
class RingRegion(_RegionPart, RingShape): pass


Region = Annotated[Union[BoxRegion, PolygonRegion, SphereRegion, CylinderRegion, BelowRegion, PlaneRegion,
                         RingRegion], Field(discriminator="shape")]
Solid = Annotated[Union[BoxShape, PolygonShape, SphereShape, CylinderShape, BelowShape, PlaneShape, RingShape],
                  Field(discriminator="shape")]


class Initial(_Model):
    background: str = Field(description="the material filling everything not covered by a region")
    regions: Annotated[tuple[Region, ...], BeforeValidator(_as_tuple)] = Field(
        (), description="regions; later ones overwrite earlier ones")


# --------------------------------------------------------------------------------------
# boundaries
# --------------------------------------------------------------------------------------
class NoSlip(_Model):
    type: Literal["no_slip"] = Field(description="no_slip")
    mu_wall: float | None = Field(None, ge=0, description="Coulomb wall friction coefficient >= 0 (thesis II.3): "
                                                        "shear stress = mu_wall x pressure; omitted: no slip")
    wall_law: Literal["coulomb", "face_viscosity"] | None = Field(
        None, description="how mu_wall acts: coulomb (default; shear stress = mu_wall x pressure) or face_viscosity "
                          "(the thesis' finite-volume form: the wall face's viscosity from mu_wall, truncated to the "
                          "material's [nu_min, nu_max]); needs mu_wall")
    velocity: Vec | None = Field(None, description="the wall's own velocity, one number per axis, its normal "
                                                   "component 0 (m/s): a moving wall (a lid, a belt); omitted: at rest")

    @model_validator(mode="after")
    def _check(self):
        if self.wall_law is not None and self.mu_wall is None:
            raise _invalid("wall_law needs mu_wall", self.wall_law, "set mu_wall too, or leave wall_law out", "wall_law")
        if self.velocity is not None and self.mu_wall is not None:
            raise _invalid("a friction wall (mu_wall) cannot also move", list(self.velocity),
                           "leave velocity out, or mu_wall", "velocity")
        return self


class FreeSlip(_Model):
    type: Literal["free_slip"] = Field(description="free_slip")


class Open(_Model):
    """Atmosphere: p = 0, outflow free, inflow carries the background material."""
    type: Literal["open"] = Field(description="open")
    inflow_pressure: Literal["total", "static"] = Field(
        "total", description='where fluid enters: "total" (the atmosphere\'s total pressure is 0, so the '
        'pressure at the side is -rho_0 w^2 / 2 for an inflow speed w; as OpenFOAM\'s totalPressure) '
        'or "static" (p = 0, which lets inflow jets grow)')
    static_pressure: Literal["hydrostatic", "zero"] = Field(
        "hydrostatic", description='the pressure beyond the side: "hydrostatic" (the background material at rest, '
        'rho_0 g . (x - x_top), 0 at the domain\'s highest point, so 0 on an open top) or "zero" (p = 0 all '
        'along the side: a jet or film leaving into an atmosphere whose weight is neglected)')


class Axis(_Model):
    type: Literal["axis"] = Field(description="axis")


class Periodic(_Model):
    """Both sides of an axis: what leaves through one side enters through the other."""
    type: Literal["periodic"] = Field(description="periodic")


class Inlet(_Model):
    type: Literal["inlet"] = Field(description="inlet")
    component: str = Field(description="the material flowing in")
    velocity: float = Field(gt=0, description="normal speed into the domain > 0 (m/s)")
    t_start: float = Field(0.0, ge=0, description="opening time >= 0 (s)")
    t_end: float | None = Field(None, description="closing time > t_start (s); omitted: open until the end")
    range: Pair | None = Field(None, description="[lo, hi] along the side's first tangential axis (m)")
    tangential_velocity: Vec | None = Field(
        None, description="velocity along the side's tangential axes while open, one number per tangential axis in "
                          "axis order (m/s): the inflow enters obliquely (a slide entering down a slope); omitted: "
                          "normal to the side")

    @model_validator(mode="after")
    def _check(self):
        if self.t_end is not None and not self.t_end > self.t_start:
            raise _invalid(f"t_end must be later than t_start = {self.t_start:g}", self.t_end, "t_end > t_start",
                           "t_end")
        if self.range is not None and not self.range[1] > self.range[0]:
            raise _invalid("range must be [lo, hi] with hi > lo", list(self.range), "[lo, hi], hi > lo", "range")
        return self


Boundary = Annotated[Union[NoSlip, FreeSlip, Open, Inlet, Axis, Periodic], Field(discriminator="type")]
_BND_DESC = "a table { type = ... }: no_slip, free_slip, open, inlet, axis, periodic"


class Boundaries(_Model):
    x_lo: Boundary | None = Field(None, description=_BND_DESC)
    x_hi: Boundary | None = Field(None, description=_BND_DESC)
    y_lo: Boundary | None = Field(None, description=_BND_DESC)
    y_hi: Boundary | None = Field(None, description=_BND_DESC)
    z_lo: Boundary | None = Field(None, description=_BND_DESC + " (3D only)")
    z_hi: Boundary | None = Field(None, description=_BND_DESC + " (3D only)")


# --------------------------------------------------------------------------------------
# physics, time, solver, output
# --------------------------------------------------------------------------------------
class Physics(_Model):
    gravity: Vec | None = Field(None, description="one number per axis (m/s2); default -9.81 along the last axis")
    effective_pressure: Literal["total", "total_minus_hydrostatic"] = Field(
        "total", description='"total" (II.34) or "total_minus_hydrostatic" (II.35-36)')
    pore_fluid: str | None = Field(None, description="material whose hydrostatic pressure is subtracted "
                                                     "(total_minus_hydrostatic only)")
    free_surface: Vec | None = Field(None, description="a point x0 on the free surface of the pore fluid, one number "
                                                       "per axis (m), where p_hs = 0 (II.35)")
    pressure_reference: Vec | None = Field(
        None, description="a point (one number per axis, m) in the open fluid where p = 0, for a domain without an "
                          "open side (walls and periodic sides only), e.g. in the air above a slide. Such a domain "
                          "leaves the pressure's level free (the solver's is a zero mean over the cells), and a "
                          "granular rheology takes its yield stress from the pressure itself; with an open side "
                          "p = 0 there already")
    basal_pressure: Literal["cell", "wall"] = Field(
        "wall", description='"wall" (default) or "cell": "wall" evaluates the rheology of cells next to a no-slip or '
                            'friction wall (a domain side or an embedded solid) that gravity points at with the '
                            'pressure at the wall (p + rho g h/2) '
                            'and gives wall edges the mean viscosity of the two cells beside them (cases with a '
                            'granular material only), so layers one or two cells thick keep their basal friction; '
                            '"cell" uses the cell-centre pressure and harmonic wall edges (the behaviour before the '
                            'option existed)')
    edge_viscosity: Literal["auto", "harmonic", "arithmetic", "layered"] = Field(
        "auto", description='"auto" (default), "harmonic", "arithmetic" or "layered": the viscosity on the shear '
                            'edges, from the four cells around each. "harmonic" is right for Newtonian layers '
                            '(stresses in series), but lets one weak cell, e.g. a partly filled granular surface '
                            'cell with almost no pressure, switch off its neighbours\' shear, so a granular surface '
                            'slides off slopes below the friction angle; "arithmetic" (the thesis\' face '
                            'interpolation) holds them but makes the edges at a staircase surface\'s corners stiff '
                            'between air faces, which slowed the viscous solver up to 13x (C4 at rest); "layered" '
                            '(two layers in series, the stiffer orientation) holds them too without that. "auto": '
                            'layered in cases with a granular material, harmonic otherwise')
    lode_strain_rate: Literal["filtered", "cell"] = Field(
        "filtered", description='"filtered" (default) or "cell": the strain rate whose Lode angle sets the Mohr-Coulomb '
                                'and Matsuoka-Nakai yield factor. "filtered" smooths the cell strain rate by '
                                '(1/4, 1/2, 1/4) along each axis first, the stencil of the thesis\' collocated '
                                'gradients (||D|| and the pressure stay the cell\'s); "cell" (before 2026-12-17) takes '
                                'each cell\'s own MAC strain rate, whose normal components come from its own faces '
                                'alone, which let slip lines one cell wide grow along the grid diagonal')
    gravity_density: Literal["auto", "momentum", "layered"] = Field(
        "auto", description='"auto" (default), "momentum" or "layered": the density gravity acts on at a face. '
                            '"momentum" takes the face\'s own (advected) density, which treats each cell\'s '
                            'mass as spread over the cell, so a cell holding a sliver of water at its bottom '
                            'puts that water\'s weight at its centre and its pressure stands above the air\'s '
                            'beside it: at a sloping surface that drives spurious air currents (0.4-1.2 m/s '
                            'above a 5 mm standing wave). "layered" stacks each cell\'s components by density '
                            'along gravity and weighs each face\'s control volume (the halves of its two cells) '
                            'with that stacking; gravity along one axis only. "auto": layered in cases without '
                            'a granular material whose gravity is along one axis, momentum otherwise (the '
                            'granular validation was made with momentum, and two of its time-step claims fail '
                            'with layered; before 2026-12-25 momentum everywhere)')
    wall_normal_stress: Literal["traction", "pressure"] = Field(
        "traction", description='"traction" (default) or "pressure": the normal stress that Coulomb friction walls '
                                '(mu_wall, wall_law "coulomb") multiply by mu_wall. "traction" takes the normal '
                                'traction p - 2 eta D_nn on the wall; "pressure" (before 2026-12-17) the wall pressure '
                                'p alone, which is less where a layer stretches as it slides: a yielding granular film '
                                'carries part of its weight in its deviatoric stress, and its p is only about '
                                '1 / (1 + mu) of its weight. The "face_viscosity" law keeps the pressure (the thesis\' form)')


class Time(_Model):
    end: float = Field(gt=0, description="end time > 0 (s)")
    cfl: float = Field(0.5, gt=0, le=1, description="convective Courant number, 0 < cfl <= 1")
    dt_max: float = Field(1e-2, gt=0, description="largest step > 0 (s)")
    dt_init: float = Field(1e-4, gt=0, description="first step > 0 (s), <= dt_max")
    viscous_cfl: float | None = Field(None, gt=0, description="viscous Courant number > 0 (III.45); omitted: none")
    max_steps: int | None = Field(None, gt=0, description="integer > 0; omitted: no limit")
    viscosity_passes: int = Field(2, ge=0, le=3, description="integer 0 ... 3: predictor steps per time step for the "
                                                             "granular viscosity and wall friction; N >= 1 runs the "
                                                             "step N times as a predictor (each a loose viscous and "
                                                             "pressure solve, each from the last one's end velocity "
                                                             "and pressure) and takes them at the last one's end; "
                                                             "2 (default) cuts 1's time-step error in C4 (96x40: "
                                                             "1.09 -> 0.68 %), 0 takes "
                                                             "them at the step's start (lagged)")
    predicted_pressure_gradient: bool = Field(
        False, description="true or false: with viscosity_passes >= 1, the final solve also takes the "
                           "predictor's pressure gradient (more accurate in time on coarse grids with one pass and "
                           "arithmetic edges, about as accurate as the default with two and layered ones; at "
                           "C4's thesis resolution it lets a grid-scale pressure oscillation grow, with "
                           "arithmetic edges and with two passes and layered edges, so false is the default)")

    @model_validator(mode="after")
    def _check(self):
        if self.dt_init > self.dt_max:
            raise _invalid(f"dt_init must not exceed dt_max = {self.dt_max:g}", self.dt_init, "dt_init <= dt_max",
                           "dt_init")
        return self


class Solver(_Model):
    tol: float = Field(1e-9, gt=0, lt=1e-3, description="relative CG residual, 0 < tol < 1e-3")
    max_iter: int = Field(300, gt=0, description="integer > 0")
    viscous_tol: float = Field(1e-9, gt=0, lt=1e-3, description="0 < viscous_tol < 1e-3; default: tol")
    predictor_tol: float = Field(1e-4, gt=0, lt=1.0, description="0 < predictor_tol < 1: relative CG residual of "
                                 "the time.viscosity_passes predictor solves (never below tol / viscous_tol)")
    preconditioner: Literal["float32", "float64"] = Field(
        "float32", description="float32 or float64: precision of the multigrid V-cycles inside the float64 "
                               "CGs (pressure and viscous; float32 is faster at the same accuracy)")

    @model_validator(mode="before")
    @classmethod
    def _default_viscous_tol(cls, data):
        if isinstance(data, dict) and "viscous_tol" not in data and "tol" in data:
            data = {**data, "viscous_tol": data["tol"]}
        return data


MAX_FIELD_OUTPUTS = 10000  # field outputs (VTK frames) a run may ask for


class Output(_Model):
    every: float = Field(gt=0, description="interval > 0 between field outputs (s); default end / 20")
    probe_every: float = Field(0.0, ge=0, description="interval >= 0 between probe samples (s); 0 = every step")
    checkpoint_minutes: float = Field(10.0, gt=0, description="wall-clock minutes > 0 between checkpoints")
    fields: StrList = Field(VTK_FIELDS, description="VTK fields from " + ", ".join(VTK_FIELDS))
    analysis: bool = Field(False, description="true: granular analysis (Lode angle, stress ratios, dissipation, "
                                              "shear bands in the VTK output; pile profile and dissipation by "
                                              "Lode angle in DIR/analysis/)")
    analysis_component: str | None = Field(None, description="the slide material the analysis is about; default "
                                                             "the first granular (non-Newtonian) material")

    @model_validator(mode="after")
    def _check(self):
        for i, f in enumerate(self.fields):
            if f not in VTK_FIELDS:
                raise _invalid(f"unknown output field {f!r}", f, ", ".join(VTK_FIELDS), ("fields", i))
            if f in self.fields[:i]:
                raise _invalid(f"field {f!r} listed twice", f, "each field once", ("fields", i))
        return self


# --------------------------------------------------------------------------------------
# probes
# --------------------------------------------------------------------------------------
_FIELDS_DESC = "fields from " + ", ".join(PROBE_FIELDS)


class _ProbeBase(_Model):
    name: str = Field(pattern=NAME_RE, description="unique name of letters, digits, _ and -")


_THRESHOLD = Field(0.5, gt=0, lt=1, description="alpha threshold of the surface, 0 < threshold < 1")


class PointProbe(_ProbeBase):
    """Fields interpolated at one point (``slidewave.probes`` makes the probe from this spec)."""
    type: Literal["point"] = Field(description="point")
    at: Vec = Field(description="position inside the domain, one number per axis (m)")
    fields: StrList | None = Field(None, min_length=1,
                                   description=_FIELDS_DESC + "; default every alpha.<material>, p, u")
    vectors: StrList | None = Field(None, description="extra vector fields among fields")


class GaugeProbe(_ProbeBase):
    """Wave gauge (III.31): highest point of ``component`` above ``x`` minus ``level``."""
    type: Literal["gauge"] = Field(description="gauge")
    x: float | Pair = Field(description="horizontal position: a number in 2D, [x, y] in 3D (m)")
    component: str | StrList = Field("water", description="a material name, or a list of them (their fractions "
                                                          "summed: the surface of water and slide together)")
    level: float = Field(0.0, description="reference level (m), e.g. the still-water depth h0")
    threshold: float = _THRESHOLD
    max_droplet_cells: int = Field(2, ge=0, description="integer >= 0: thicker wet runs above the body count")

    @model_validator(mode="before")
    @classmethod
    def _list_x(cls, data):
        if isinstance(data, dict) and isinstance(data.get("x"), list):
            data = {**data, "x": tuple(data["x"])}
        return data


class LineProbe(_ProbeBase):
    type: Literal["line"] = Field(description="line")
    start: Vec = Field(description="first point inside the domain, one number per axis (m)")
    end: Vec = Field(description="last point inside the domain, one number per axis (m), not start")
    n: int = Field(50, ge=2, description="number of samples >= 2")
    fields: StrList | None = Field(None, min_length=1,
                                   description=_FIELDS_DESC + "; default every alpha.<material>, p, u")
    vectors: StrList | None = Field(None, description="extra vector fields among fields")


class ExtentProbe(_ProbeBase):
    type: Literal["extent"] = Field(description="extent")
    component: str | StrList = Field(description="a material name, or a list of them (their fractions summed)")
    axis: Literal["x", "y", "z", "r"] = Field(description='"x", "z" (2D; "y" = "z"), "x", "y", "z" (3D), '
                                                          '"r", "z" (axisymmetric)')
    mode: Literal["max", "min"] = Field("max", description='"max" or "min"')
    at: float | Pair | None = Field(None, description="optional position on the other axes, in order: "
                                                       "a number in 2D, two numbers in 3D (m)")
    threshold: float = _THRESHOLD
    contiguous: bool = Field(False, description="true: only the longest run of cells above threshold along each "
                                                "line counts (detached blobs ignored)")

    @model_validator(mode="before")
    @classmethod
    def _list_at(cls, data):
        if isinstance(data, dict) and isinstance(data.get("at"), list):
            data = {**data, "at": tuple(data["at"])}
        return data


class IntegralProbe(_ProbeBase):
    type: Literal["integral"] = Field(description="integral")
    component: str | StrList = Field(description="a material name, or a list of them (their integrals summed)")
    # None means "volume"; left out of the written case.toml when unset, so the case files of
    # runs made before this option existed stay byte-identical
    quantity: Literal["volume", "kinetic_energy", "potential_energy"] | None = Field(
        None, description='"volume" (the default; m3, m2 in 2D planar), "kinetic_energy" or '
                          '"potential_energy" (zero at the origin) of the component (J, J/m in 2D planar)')


Probe = Annotated[Union[PointProbe, GaugeProbe, LineProbe, ExtentProbe, IntegralProbe], Field(discriminator="type")]

# axis names of probes (as in slidewave.probes: the last axis is vertical, "z" in 2D too)
_AXES = {
    "planar2": {"x": 0, "z": 1, "y": 1},
    "planar3": {"x": 0, "y": 1, "z": 2},
    "axisymmetric2": {"r": 0, "x": 0, "z": 1, "y": 1},
}


# --------------------------------------------------------------------------------------
# the case
# --------------------------------------------------------------------------------------
class Case(_Model):
    name: str = Field(min_length=1, description="a non-empty string")
    description: str = Field("", description="free text")
    domain: Domain = Field(description="a table with mode, lo, hi, cells")
    materials: dict[str, Material] = Field(min_length=1, description="a table of named materials (at least one)")
    initial: Initial = Field(description="a table with background and regions")
    solids: Annotated[tuple[Solid, ...], BeforeValidator(_as_tuple)] = Field(
        (), description="embedded solid bodies: [[solids]] with a shape")
    boundaries: Boundaries = Field(default_factory=Boundaries, description="sides " + ", ".join(SIDES_3D))
    physics: Physics = Field(default_factory=Physics, description="a table with gravity, effective_pressure")
    time: Time = Field(description="a table with end, cfl, dt_max, dt_init, viscous_cfl, max_steps")
    solver: Solver = Field(default_factory=Solver, description="a table with tol, max_iter, viscous_tol")
    output: Output = Field(description="a table with every, probe_every, checkpoint_minutes, fields")
    probes: Annotated[tuple[Probe, ...], BeforeValidator(_as_tuple)] = Field(
        (), description="[[probes]] of type " + ", ".join(PROBE_TYPES))

    # ---- defaults that depend on other entries ------------------------------------
    @model_validator(mode="before")
    @classmethod
    def _resolve_defaults(cls, data):
        if not isinstance(data, dict):
            return data
        data = dict(data)
        dom = data.get("domain")
        cells = dom.get("cells") if isinstance(dom, dict) else None
        ndim = len(cells) if isinstance(cells, (list, tuple)) and len(cells) in (2, 3) else None
        if ndim is not None:
            phys = data.get("physics", {})
            if isinstance(phys, dict) and "gravity" not in phys:
                data["physics"] = {**phys, "gravity": [0.0] * (ndim - 1) + [-9.81]}
            bnd = data.get("boundaries", {})
            if isinstance(bnd, dict):
                bnd = dict(bnd)
                lo = dom.get("lo")
                on_axis = (dom.get("mode") == "axisymmetric" and isinstance(lo, (list, tuple)) and len(lo) > 0
                           and lo[0] == 0)
                for side in (SIDES_2D if ndim == 2 else SIDES_3D):
                    if side not in bnd:
                        bnd[side] = {"type": "axis" if (on_axis and side == "x_lo") else "no_slip"}
                data["boundaries"] = bnd
        t = data.get("time")
        out = data.get("output", {})
        if isinstance(out, dict) and "every" not in out and isinstance(t, dict):
            end = t.get("end")
            if isinstance(end, (int, float)) and not isinstance(end, bool) and end > 0:
                data["output"] = {**out, "every": end / 20}
        elif "output" not in data:
            data["output"] = out
        return data

    # ---- cross-references -------------------------------------------------------
    @model_validator(mode="after")
    def _cross_check(self):
        dom, n = self.domain, self.domain.ndim
        mats = list(self.materials)
        allowed_mats = ", ".join(mats)
        for m in mats:
            if not re.fullmatch(r"[A-Za-z0-9_-]+", m):
                raise _invalid("material names may use letters, digits, _ and - only", m,
                               "names matching [A-Za-z0-9_-]+", ("materials", m))

        def need_material(name: str, path) -> None:
            if name not in self.materials:
                raise _invalid(f"material {name!r} is not defined", name, allowed_mats, path)

        need_material(self.initial.background, "initial.background")
        if self.output.analysis_component is not None:
            need_material(self.output.analysis_component, "output.analysis_component")
        elif self.output.analysis and all(m.viscosity.get("model", "newtonian") == "newtonian"
                                          for m in self.materials.values()):
            raise _invalid("the granular analysis needs a granular material", True,
                           "a material with a non-Newtonian viscosity model, or analysis = false",
                           "output.analysis")
        for i, r in enumerate(self.initial.regions):
            base = f"initial.regions.{i}"
            need_material(r.component, f"{base}.component")
            r.check_dims(dom, base)
            if r.velocity is not None:
                _need_len(r.velocity, n, f"{base}.velocity")
            if not r.intersects(dom):
                raise _invalid("region outside the domain", _shape_summary(r), _domain_summary(dom), base)
        for i, s in enumerate(self.solids):
            base = f"solids.{i}"
            s.check_dims(dom, base)
            if not s.intersects(dom):
                raise _invalid("solid outside the domain", _shape_summary(s), _domain_summary(dom), base)

        sides = SIDES_2D if n == 2 else SIDES_3D
        on_axis = dom.axisymmetric and dom.lo[0] == 0
        for side in SIDES_3D:
            b = getattr(self.boundaries, side)
            path = f"boundaries.{side}"
            if side not in sides:
                if b is not None:
                    raise _invalid(f"no side {side} in a {n}D domain", b.model_dump(), ", ".join(sides), path)
                continue
            if b.type == "axis" and not (on_axis and side == "x_lo"):
                raise _invalid("axis is only allowed on x_lo of an axisymmetric domain with lo[0] = 0", "axis",
                               "no_slip, free_slip, open, inlet", f"{path}.type")
            if on_axis and side == "x_lo" and b.type != "axis":
                raise _invalid("x_lo must be the axis when lo[0] = 0 in axisymmetric mode", b.type, "axis",
                               f"{path}.type")
            if b.type == "periodic":
                other = side[:-2] + ("hi" if side.endswith("lo") else "lo")
                ob = getattr(self.boundaries, other)
                if ob is None or ob.type != "periodic":
                    raise _invalid(f"periodic needs both sides of the axis; {other} is "
                                   f"{ob.type if ob is not None else 'no_slip'}", "periodic",
                                   f"{other} = {{ type = \"periodic\" }} too", f"{path}.type")
            if b.type == "inlet":
                need_material(b.component, f"{path}.component")
                if b.range is not None:
                    d = [k for k in range(n) if k != _side_axis(side)][0]
                    lo, hi = dom.lo[d], dom.hi[d]
                    if b.range[0] < lo or b.range[1] > hi:
                        raise _invalid("range leaves the side", list(b.range),
                                       f"within [{lo:g}, {hi:g}] along axis {d}", f"{path}.range")
                if b.tangential_velocity is not None:
                    names = ["xyz"[k] for k in range(n) if k != _side_axis(side)]
                    if len(b.tangential_velocity) != n - 1:
                        raise _invalid(f"needs {n - 1} entries, one per tangential axis ({', '.join(names)})",
                                       list(b.tangential_velocity), f"{n - 1} numbers (m/s)",
                                       f"{path}.tangential_velocity")
            if b.type == "no_slip" and b.velocity is not None:
                _need_len(b.velocity, n, f"{path}.velocity")
                a = _side_axis(side)
                if b.velocity[a] != 0.0:
                    raise _invalid("a wall cannot move through itself: its normal component must be 0",
                                   list(b.velocity), f"entry {a} (axis {'xyz'[a]}) = 0", f"{path}.velocity")

        ph = self.physics
        if ph.effective_pressure == "total_minus_hydrostatic":
            if ph.pore_fluid is None:
                raise _invalid("total_minus_hydrostatic needs the pore fluid", None, "a material name",
                               "physics.pore_fluid")
            if ph.pore_fluid not in self.materials:
                raise _invalid(f"material {ph.pore_fluid!r} is not defined", ph.pore_fluid,
                               ", ".join(self.materials), "physics.pore_fluid")
            if ph.free_surface is None:
                raise _invalid("total_minus_hydrostatic needs a point on the free surface", None,
                               f"{n} numbers (m)", "physics.free_surface")
            _need_len(ph.free_surface, n, "physics.free_surface")
        if ph.pressure_reference is not None:
            _need_len(ph.pressure_reference, n, "physics.pressure_reference")
            opened = [side for side in self.sides if getattr(self.boundaries, side).type == "open"]
            if opened:
                raise _invalid(f"p = 0 on the open side {opened[0]} already fixes the pressure's level",
                               list(ph.pressure_reference), "no pressure_reference with an open side",
                               "physics.pressure_reference")
            if not _inside(ph.pressure_reference, self.domain):
                raise _invalid("point outside the domain", list(ph.pressure_reference),
                               _domain_summary(self.domain), "physics.pressure_reference")
        if self.physics.gravity is None or len(self.physics.gravity) != n:
            got = None if self.physics.gravity is None else list(self.physics.gravity)
            raise _invalid(f"needs {n} entries", got, f"{n} numbers (m/s2)", "physics.gravity")
        if ph.gravity_density == "layered" and sum(g != 0.0 for g in self.physics.gravity) != 1:
            raise _invalid("the layered stacking needs gravity along one axis", list(self.physics.gravity),
                           "one non-zero component", "physics.gravity_density")

        seen: dict[str, int] = {}
        axes = self.axis_names
        for i, p in enumerate(self.probes):
            base = f"probes.{i}"
            if p.name in seen:
                raise _invalid(f"probe name {p.name!r} already used by probes.{seen[p.name]}", p.name,
                               "unique names", f"{base}.name")
            seen[p.name] = i
            if isinstance(getattr(p, "component", None), str):
                need_material(p.component, f"{base}.component")
            elif hasattr(p, "component"):
                if not p.component or len(set(p.component)) != len(p.component):
                    raise _invalid("needs distinct materials", list(p.component),
                                   f"a material or a list of distinct ones from {allowed_mats}", f"{base}.component")
                for j, c in enumerate(p.component):
                    need_material(c, f"{base}.component.{j}")
            if isinstance(p, (PointProbe, LineProbe)):
                for j, f in enumerate(p.fields or ()):
                    ok = f in PROBE_FIELDS[:-1] or (f.startswith("alpha.") and f[6:] in self.materials)
                    if not ok:
                        allowed = ", ".join(list(PROBE_FIELDS[:-1]) + [f"alpha.{m}" for m in mats])
                        raise _invalid(f"unknown probe field {f!r}", f, allowed, f"{base}.fields.{j}")
                    if f in p.fields[:j]:
                        raise _invalid(f"field {f!r} listed twice", f, "each field once", f"{base}.fields.{j}")
                fields = p.fields or tuple(f"alpha.{m}" for m in mats) + ("p", "u")
                for j, f in enumerate(p.vectors or ()):
                    if f not in fields:
                        raise _invalid(f"vector field {f!r} is not among the probe's fields", f,
                                       ", ".join(fields), f"{base}.vectors.{j}")
            if isinstance(p, PointProbe):
                _need_len(p.at, n, f"{base}.at")
                if not _inside(p.at, dom):
                    raise _invalid("point probe outside the domain", list(p.at), _domain_summary(dom), f"{base}.at")
            elif isinstance(p, LineProbe):
                if p.start == p.end:
                    raise _invalid("end must differ from start", list(p.end), f"a point other than "
                                   f"{_show(list(p.start))}", f"{base}.end")
                for key in ("start", "end"):
                    v = getattr(p, key)
                    _need_len(v, n, f"{base}.{key}")
                    if not _inside(v, dom):
                        raise _invalid(f"line {key} outside the domain", list(v), _domain_summary(dom),
                                       f"{base}.{key}")
            elif isinstance(p, GaugeProbe):
                x = (p.x,) if isinstance(p.x, (int, float)) else tuple(p.x)
                if len(x) != n - 1:
                    raise _invalid(f"needs {'a number' if n == 2 else '[x, y]'} in a {n}D domain", p.x,
                                   "a number in 2D, [x, y] in 3D", f"{base}.x")
                if not _inside(x, dom, n - 1):
                    raise _invalid("gauge outside the domain", p.x, _domain_summary(dom, n - 1), f"{base}.x")
                if not dom.lo[-1] <= p.level <= dom.hi[-1]:
                    raise _invalid("level outside the domain", p.level,
                                   f"[{dom.lo[-1]:g}, {dom.hi[-1]:g}]", f"{base}.level")
            elif isinstance(p, ExtentProbe):
                if p.axis not in axes:
                    raise _invalid(f"no axis {p.axis!r} in this domain", p.axis, ", ".join(axes), f"{base}.axis")
                if p.at is not None:
                    others = [d for d in range(n) if d != axes[p.axis]]
                    at = (p.at,) if isinstance(p.at, (int, float)) else tuple(p.at)
                    if len(at) != len(others):
                        raise _invalid(f"needs {len(others)} coordinate(s) of the other axes", p.at,
                                       "a number in 2D, [two numbers] in 3D", f"{base}.at")
                    for c, d in zip(at, others):
                        if not dom.lo[d] <= c <= dom.hi[d]:
                            raise _invalid(f"at leaves the domain on axis {d}", p.at,
                                           f"[{dom.lo[d]:g}, {dom.hi[d]:g}] on axis {d}", f"{base}.at")
        # each field output also ends a time step on its time, so a tiny interval is a run that
        # crawls at dt = output.every (and a disk of VTK files), not a finer record
        frames = self.time.end / self.output.every
        if frames > MAX_FIELD_OUTPUTS * (1 + 1e-9):  # the limit itself is allowed, whatever the round-off
            raise _invalid(f"{frames:.3g} field outputs over time.end = {self.time.end:g} s, each of which also "
                           "ends a time step", self.output.every,
                           f"output.every >= time.end / {MAX_FIELD_OUTPUTS} = {self.time.end / MAX_FIELD_OUTPUTS:.3g} s "
                           "(probes: output.probe_every)", "output.every")
        return self

    # ---- what the rest of the code uses ------------------------------------------
    @property
    def ndim(self) -> int:
        return self.domain.ndim

    @property
    def axisymmetric(self) -> bool:
        return self.domain.axisymmetric

    def grid(self) -> Grid:
        d = self.domain
        return Grid(tuple(int(c) for c in d.cells), tuple(float(v) for v in d.lo), tuple(float(v) for v in d.hi),
                    axisymmetric=d.axisymmetric)

    @property
    def component_names(self) -> tuple[str, ...]:
        """Background first, then the other materials in file order (the alpha index order)."""
        bg = self.initial.background
        return (bg,) + tuple(m for m in self.materials if m != bg)

    def component_index(self, name: str) -> int:
        return self.component_names.index(name)

    @property
    def gravity(self) -> tuple[float, ...]:
        return tuple(self.physics.gravity)

    @property
    def sides(self) -> tuple[str, ...]:
        return SIDES_2D if self.ndim == 2 else SIDES_3D

    def boundary(self, side: str):
        """The boundary condition of ``side`` (every existing side is filled in)."""
        if side not in self.sides:
            raise KeyError(side)
        return getattr(self.boundaries, side)

    @property
    def axis_names(self) -> dict[str, int]:
        """Axis names accepted by probes, mapped to array axes."""
        key = ("axisymmetric" if self.axisymmetric else "planar") + str(self.ndim)
        return dict(_AXES[key])

    def axis_index(self, name: str) -> int:
        return self.axis_names[name]

    def probe_specs(self) -> list[dict[str, Any]]:
        """Plain dicts for ``slidewave.probes.make_probe`` (unset optional keys left out)."""
        return [p.model_dump(mode="json", exclude_none=True) for p in self.probes]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict of every (resolved) value, for summary.json."""
        return self.model_dump(mode="json")

    def to_toml_dict(self) -> dict[str, Any]:
        """Dict that TOML can hold (no None) and that ``parse_case`` turns back into this case."""
        return _drop_none(self.model_dump(mode="json", exclude_none=True))

    def to_toml(self) -> str:
        """The case as TOML text (written next to the outputs, reloadable with ``load_case``)."""
        return dumps_toml(self.to_toml_dict())


def _side_axis(side: str) -> int:
    return "xyz".index(side[0])


def _inside(v: Sequence[float], dom: Domain, naxes: int | None = None) -> bool:
    k = len(v) if naxes is None else naxes
    tol = [1e-12 * (h - l) for l, h in zip(dom.lo, dom.hi)]
    return all(dom.lo[d] - tol[d] <= v[d] <= dom.hi[d] + tol[d] for d in range(k))


def _domain_summary(dom: Domain, naxes: int | None = None) -> str:
    k = dom.ndim if naxes is None else naxes
    return "inside the domain " + " x ".join(f"[{dom.lo[d]:g}, {dom.hi[d]:g}]" for d in range(k))


def _shape_summary(s: _Shape) -> dict[str, Any]:
    return s.model_dump(mode="json", exclude_none=True, exclude={"component", "velocity"})


def _drop_none(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _drop_none(x) for k, x in v.items() if x is not None}
    if isinstance(v, list):
        return [_drop_none(x) for x in v if x is not None]
    return v


# --------------------------------------------------------------------------------------
# pydantic errors -> one line
# --------------------------------------------------------------------------------------
def _unwrap(tp: Any) -> Any:
    while True:
        origin = get_origin(tp)
        if origin is Annotated:
            tp = get_args(tp)[0]
            continue
        if origin in (Union, types.UnionType):
            args = [a for a in get_args(tp) if a is not type(None)]
            if len(args) == 1:
                tp = args[0]
                continue
        return tp


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _union_members(tp: Any) -> list[type[BaseModel]]:
    tp = _unwrap(tp)
    if get_origin(tp) in (Union, types.UnionType):
        return [a for a in (_unwrap(x) for x in get_args(tp)) if _is_model(a)]
    return []


def _tag_of(model: type[BaseModel]) -> str | None:
    for key in ("shape", "type"):
        f = model.model_fields.get(key)
        if f is not None:
            args = get_args(_unwrap(f.annotation))
            if args:
                return args[0]
    return None


def _walk(loc: Sequence[str | int]):
    """Follow a pydantic loc through the models: (display path, field info, last model, type)."""
    tp: Any = Case
    shown: list[str] = []
    info = None
    model: type[BaseModel] | None = Case
    i = 0
    while i < len(loc):
        p = loc[i]
        tp = _unwrap(tp)
        if _is_model(tp):
            model = tp
            if p not in tp.model_fields:
                shown.extend(str(x) for x in loc[i:])
                return shown, info, model, None, True
            info = tp.model_fields[p]
            tp = info.annotation
        else:
            members = _union_members(tp)
            origin = get_origin(tp)
            if members:
                match = [m for m in members if _tag_of(m) == p]
                if match:
                    tp = match[0]
                    i += 1
                    continue
                shown.extend(str(x) for x in loc[i:])
                return shown, info, model, None, False
            if origin in (list, tuple):
                args = [a for a in get_args(tp) if a is not Ellipsis]
                tp = args[0] if args else Any
            elif origin is dict:
                tp = get_args(tp)[1]
            else:
                shown.extend(str(x) for x in loc[i:])
                return shown, info, model, None, False
        shown.append(str(p))
        i += 1
    return shown, info, model, tp, False


_PROBLEMS = {
    "missing": "missing required key",
    "model_type": "expected a table",
    "model_attributes_type": "expected a table",
    "dict_type": "expected a table",
    "float_type": "expected a number",
    "float_parsing": "expected a number",
    "finite_number": "expected a finite number",
    "int_type": "expected an integer",
    "int_parsing": "expected an integer",
    "int_from_float": "expected an integer",
    "string_type": "expected a string",
    "bool_type": "expected true or false",
    "list_type": "expected an array",
    "tuple_type": "expected an array",
    "literal_error": "not an allowed value",
    "string_pattern_mismatch": "not an allowed name",
}
_BOUNDS = {"greater_than": ("gt", ">"), "greater_than_equal": ("ge", ">="),
           "less_than": ("lt", "<"), "less_than_equal": ("le", "<=")}


def _convert(err: ValidationError) -> CaseError:
    errors = err.errors(include_url=False)
    # an unknown key explains the follow-up "missing" errors: report it first
    first = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    typ, loc, ctx = first["type"], tuple(first["loc"]), first.get("ctx") or {}
    got: Any = first.get("input", ...)
    shown, info, model, tp, unknown = _walk(loc)
    allowed = info.description if info is not None else None
    problem = _PROBLEMS.get(typ, first["msg"])

    if typ == "case_invalid":
        at = tuple(str(a) for a in ctx.get("at", ()))
        path_parts = (shown + list(at)) if at else shown
        return CaseError.make(".".join(path_parts) or "case", ctx["problem"], ctx.get("got_value"),
                              ctx.get("allowed"))
    if typ == "extra_forbidden":
        key = str(loc[-1])
        keys = list(model.model_fields) if model is not None else []
        hint = difflib.get_close_matches(key, keys, n=1)
        problem = f"unknown key {key!r}" + (f" (did you mean {hint[0]!r}?)" if hint else "")
        return CaseError.make(".".join(shown), problem, got, ", ".join(keys))
    if typ in ("union_tag_invalid", "union_tag_not_found"):
        disc = str(ctx.get("discriminator", "")).strip("'\"") or "shape"
        members = _union_members(tp) if tp is not None else []
        tags = [t for t in (_tag_of(m) for m in members) if t] or [str(ctx.get("expected_tags", ""))]
        path = ".".join(shown + [disc])
        if typ == "union_tag_not_found":
            return CaseError.make(path, f"missing required key {disc!r}", ..., ", ".join(tags))
        return CaseError.make(path, f"unknown {disc} {ctx.get('tag')!r}", ctx.get("tag"), ", ".join(tags))
    if typ == "literal_error":
        allowed = str(ctx.get("expected", allowed))
    elif typ in _BOUNDS:
        key, op = _BOUNDS[typ]
        problem = f"must be {op} {ctx.get(key)}"
    elif typ in ("too_short", "too_long"):
        problem = first["msg"].replace("Tuple", "array").replace("List", "array").replace("Dictionary", "table")
    if typ == "missing":
        got = ...
    return CaseError.make(".".join(shown) or "case", problem, got, allowed or "see the case file reference")


# --------------------------------------------------------------------------------------
# reading, overrides
# --------------------------------------------------------------------------------------
_KEY_RE = re.compile(r"^[A-Za-z0-9_-]+$")
_OVERRIDE_ALLOWED = "key.path=value with a TOML value, e.g. time.end=0.5 or domain.cells=[256,128]"


def _parse_value(text: str) -> Any:
    text = text.strip()
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(raw: dict, overrides: Sequence[str]) -> dict:
    """Return a copy of ``raw`` with each ``dotted.key=value`` override applied.

    Values are TOML values (``[256,128]``, ``0.5``, ``"text"``, ``true``), falling back to the
    bare string.  Integer parts index arrays (``probes.0.at=[0.1,0.2]``; the index one past
    the end appends).  Missing tables are created.
    """
    out = copy.deepcopy(raw)
    for ov in overrides or ():
        if not isinstance(ov, str) or "=" not in ov:
            raise CaseError.make("--set", "expected key=value", ov, _OVERRIDE_ALLOWED)
        key, _, text = ov.partition("=")
        key = key.strip()
        parts = key.split(".")
        if not key or any(not _KEY_RE.match(p) for p in parts):
            raise CaseError.make(f"--set {key or '?'}", "malformed key", ov, _OVERRIDE_ALLOWED)
        value = _parse_value(text)
        node: Any = out
        for depth, part in enumerate(parts):
            last = depth == len(parts) - 1
            here = ".".join(parts[: depth + 1])
            if isinstance(node, dict):
                if last:
                    node[part] = value
                else:
                    if part not in node:
                        node[part] = [] if parts[depth + 1].isdigit() else {}
                    node = node[part]
            elif isinstance(node, list):
                if not part.isdigit():
                    raise CaseError.make(f"--set {key}", f"{'.'.join(parts[:depth]) or key} is an array, "
                                         "index it with a number", part, f"0 to {len(node)}")
                idx = int(part)
                if idx > len(node):
                    raise CaseError.make(f"--set {key}", f"index {idx} is past the end of "
                                         f"{'.'.join(parts[:depth])}", idx, f"0 to {len(node)}")
                if idx == len(node):
                    node.append(value if last else ([] if parts[depth + 1].isdigit() else {}))
                    if last:
                        break
                elif last:
                    node[idx] = value
                    break
                node = node[idx]
            else:
                prev = ".".join(parts[:depth])
                raise CaseError.make(f"--set {key}", f"{prev} is a value, not a table", node,
                                     f"a key path through tables and arrays ({here} does not exist)")
    return out


def parse_case(raw: Mapping[str, Any]) -> Case:
    """Validate an already-read case dict; any problem becomes a ``CaseError``."""
    try:
        return Case.model_validate(dict(raw))
    except ValidationError as e:
        raise _convert(e) from None


def load_case(path: str | Path, overrides: Sequence[str] = ()) -> Case:
    """Read a TOML case file, apply ``--set`` overrides and validate it."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as e:
        reason = e.strerror or type(e).__name__
        raise CaseError(f"{path}: cannot read the case file: {reason} "
                        f"(got {str(path)!r}; allowed: a readable TOML file)", field=str(path),
                        problem=reason) from None
    except UnicodeDecodeError as e:
        raise CaseError(f"{path}: not UTF-8 text at byte {e.start} (got binary data; allowed: a UTF-8 TOML file)",
                        field=str(path), problem="not UTF-8") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise _toml_error(path, text, e) from None
    return parse_case(apply_overrides(raw, overrides))


def _toml_error(path: Path, text: str, e: tomllib.TOMLDecodeError) -> CaseError:
    msg = str(e)
    m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
    if m:
        line, col = int(m.group(1)), int(m.group(2))
        problem = msg[: m.start()].strip()
        lines = text.splitlines()
        src = lines[line - 1].strip() if 0 < line <= len(lines) else ""
        where = f"{path}:{line}:{col}"
    else:  # "(at end of document)": point at the last line
        problem = re.sub(r"\s*\(at end of document\)", " at the end of the file", msg).strip()
        lines = text.splitlines() or [""]
        src = next((ln.strip() for ln in reversed(lines) if ln.strip()), "")
        where = f"{path}:{len(lines)}:{len(lines[-1]) + 1}"
    return CaseError(f"{where}: TOML syntax error: {problem} (got {_show(src) if src else 'nothing'}; "
                     "allowed: TOML 1.0 syntax, key = value)", field=where, problem=problem)


# --------------------------------------------------------------------------------------
# a small TOML writer (tomllib reads only)
# --------------------------------------------------------------------------------------
def _toml_key(k: str) -> str:
    return k if _KEY_RE.match(k) else json.dumps(k, ensure_ascii=False)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def dumps_toml(data: Mapping[str, Any]) -> str:
    """TOML text for nested dicts/lists of str, int, float, bool.

    Top-level dicts become ``[tables]``, lists of dicts ``[[arrays of tables]]``; a dict of
    plain values inside a table is written inline (``viscosity = { model = "newtonian", ... }``).
    """
    lines: list[str] = []

    def inline(v: Any, depth: int) -> bool:
        return not isinstance(v, dict) and not _is_table_array(v) or (
            isinstance(v, dict) and depth > 0 and all(not isinstance(x, (dict, list)) or
                                                        (isinstance(x, list) and not _is_table_array(x))
                                                        for x in v.values()))

    def table(d: Mapping[str, Any], prefix: tuple[str, ...], header: str | None) -> None:
        body = [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in d.items() if inline(v, len(prefix))]
        if header is not None and (body or not d):
            lines.extend(["", header])
        lines.extend(body)
        for k, v in d.items():
            if inline(v, len(prefix)):
                continue
            name = ".".join(_toml_key(p) for p in prefix + (k,))
            if isinstance(v, dict):
                table(v, prefix + (k,), f"[{name}]")
            else:
                for item in v:
                    lines.extend(["", f"[[{name}]]"])
                    lines.extend(f"{_toml_key(ik)} = {_toml_value(iv)}" for ik, iv in item.items())

    table(data, (), None)
    return "\n".join(lines).lstrip("\n") + "\n"
