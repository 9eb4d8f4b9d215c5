"""Case files: valid cases load into a Case, every problem is one line naming field, value, allowed."""
from __future__ import annotations

import json
import tomllib
import types
from pathlib import Path

import pytest

from slidewave.grid.mac import Grid
from slidewave.io import case as case_mod
from slidewave.io.case import Case, CaseError, apply_overrides, load_case, parse_case

CASES = Path(__file__).parent / "cases"
DAM = CASES / "dam_break.toml"
AXI = CASES / "cylinder_collapse_axi.toml"
TANK = CASES / "tank_3d.toml"


def error_of(path=DAM, overrides=()) -> str:
    with pytest.raises(CaseError) as info:
        load_case(path, list(overrides))
    msg = str(info.value)
    assert "\n" not in msg and msg == msg.strip()
    return msg


# ---- valid cases ----------------------------------------------------------------------
def test_planar_case_loads():
    c = load_case(DAM)
    assert isinstance(c, Case) and c.name == "dam_break"
    assert c.grid() == Grid((128, 64), (0.0, 0.0), (0.584, 0.35), axisymmetric=False)
    assert c.component_names == ("air", "water")
    assert c.gravity == (0.0, -9.81)
    assert c.boundary("x_lo").type == "no_slip" and c.boundary("y_hi").type == "open"
    assert c.solver.viscous_tol == c.solver.tol == 1e-9
    assert [p.type for p in c.probes] == ["extent", "point", "gauge", "line", "integral"]
    assert c.axis_index("y") == 1
    with pytest.raises(Exception):  # frozen
        c.name = "other"
    json.dumps(c.to_dict())  # JSON-able for summary.json


def test_axisymmetric_case_loads_with_axis_default():
    c = load_case(AXI)
    g = c.grid()
    assert g.axisymmetric and g.shape == (100, 40)
    assert c.boundary("x_lo").type == "axis"
    assert c.component_names == ("air", "sand")
    assert c.physics.effective_pressure == "total_minus_hydrostatic"
    assert c.time.viscous_cfl == 1.0 and c.output.every == 0.05
    assert c.axis_index("r") == 0


def test_3d_case_loads():
    c = load_case(TANK)
    assert c.grid().shape == (32, 16, 16) and c.ndim == 3
    assert c.component_names == ("air", "water", "slide")
    assert c.gravity == (0.0, 0.0, -9.81)
    inlet = c.boundary("x_lo")
    assert inlet.type == "inlet" and inlet.range == (0.1, 0.4) and inlet.velocity == 0.5
    assert c.boundary("z_lo").type == "no_slip"
    assert c.initial.regions[1].velocity == (0.0, 0.0, -1.0)


@pytest.mark.parametrize("path", [DAM, AXI, TANK])
def test_toml_round_trip(path):
    c = load_case(path)
    assert parse_case(c.to_toml_dict()) == c
    assert parse_case(tomllib.loads(c.to_toml())) == c


def test_background_comes_first_in_component_names():
    c = load_case(DAM, ["initial.background=\"water\"", "initial.regions.0.component=\"air\""])
    assert c.component_names == ("water", "air")


# ---- overrides --------------------------------------------------------------------------
def test_overrides_cells_end_and_list_index():
    c = load_case(DAM, ["domain.cells=[256,128]", "time.end=0.5", "probes.1.at=[0.2,0.1]",
                        "description=a bare string"])
    assert c.grid().shape == (256, 128)
    assert c.time.end == 0.5
    assert c.output.every == 0.05  # given in the file, not rescaled
    assert c.probes[1].at == (0.2, 0.1)
    assert c.description == "a bare string"


def test_apply_overrides_creates_tables_and_appends_and_copies():
    raw = {"time": {"end": 1.0}, "probes": [{"name": "a"}]}
    out = apply_overrides(raw, ["physics.effective_pressure=\"total\"", "probes.1.name=b", "flag=true",
                                "new.list.0.x=1"])
    assert out["physics"] == {"effective_pressure": "total"}
    assert out["probes"] == [{"name": "a"}, {"name": "b"}]
    assert out["flag"] is True and out["new"] == {"list": [{"x": 1}]}
    assert raw == {"time": {"end": 1.0}, "probes": [{"name": "a"}]}  # input untouched


@pytest.mark.parametrize("bad, part", [("nonsense", "expected key=value"),
                                       ("probes.5.name=x", "past the end"),
                                       ("time.end.x=1", "is a value, not a table"),
                                       ("a..b=1", "malformed key")])
def test_malformed_override(bad, part):
    with pytest.raises(CaseError) as info:
        apply_overrides({"time": {"end": 1.0}, "probes": []}, [bad])
    msg = str(info.value)
    assert msg.startswith("--set") and part in msg and "allowed:" in msg and "\n" not in msg


# ---- one test per kind of problem ----------------------------------------------------------
def test_unknown_key():
    msg = error_of(overrides=["domain.cell=[128,64]"])
    assert msg.startswith("domain.cell: unknown key 'cell'")
    assert "did you mean 'cells'" in msg
    assert "got [128, 64]" in msg and "allowed: mode, lo, hi, cells" in msg


def test_wrong_type():
    msg = error_of(overrides=["time.end=fast"])
    assert msg.startswith("time.end: expected a number")
    assert 'got "fast"' in msg and "allowed: end time > 0 (s)" in msg


def test_negative_size():
    msg = error_of(overrides=["materials.water.density=-1000"])
    assert msg.startswith("materials.water.density: must be > 0")
    assert "got -1000" in msg and "allowed: density > 0 (kg/m3)" in msg


def test_missing_material():
    msg = error_of(overrides=["initial.regions.0.component=mud"])
    assert msg.startswith("initial.regions.0.component: material 'mud' is not defined")
    assert 'got "mud"' in msg and "allowed: air, water" in msg


def test_region_outside_the_domain():
    msg = error_of(overrides=["initial.regions.0.lo=[2.0,0.0]", "initial.regions.0.hi=[3.0,0.3]"])
    assert msg.startswith("initial.regions.0: region outside the domain")
    assert '"lo": [2.0, 0.0]' in msg and "allowed: inside the domain [0, 0.584] x [0, 0.35]" in msg


def test_unreadable_file(tmp_path):
    missing = tmp_path / "missing.toml"
    msg = error_of(missing)
    assert msg.startswith(f"{missing}: cannot read the case file: No such file or directory")
    assert "allowed: a readable TOML file" in msg


def test_toml_syntax_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[domain]\nlo = 0.0 0.0\n')
    msg = error_of(bad)
    assert msg.startswith(f"{bad}:3:10: TOML syntax error:")
    assert 'got "lo = 0.0 0.0"' in msg and "allowed: TOML 1.0 syntax" in msg


def test_cells_not_divisible_by_4():
    msg = error_of(overrides=["domain.cells=[128,62]"])
    assert msg.startswith("domain.cells: must be divisible by 4 for the multigrid (62 is not)")
    assert "got [128, 62]" in msg and "allowed: positive multiples of 4, e.g. [128,64]" in msg


# ---- further rules -------------------------------------------------------------------------
@pytest.mark.parametrize("overrides, field, part", [
    (["boundaries.z_lo={type='open'}"], "boundaries.z_lo", "no side z_lo in a 2D domain"),
    (["boundaries.x_lo={type='axis'}"], "boundaries.x_lo.type", "axis is only allowed on x_lo"),
    (["boundaries.x_lo={type='wall'}"], "boundaries.x_lo.type", "unknown type 'wall'"),
    (["probes.1.at=[1.0,0.1]"], "probes.1.at", "point probe outside the domain"),
    (["probes.1.fields=['p','alpha.mud']"], "probes.1.fields.1", "unknown probe field 'alpha.mud'"),
    (["probes.1.name='front'"], "probes.1.name", "already used by probes.0"),
    (["probes.0.axis='r'"], "probes.0.axis", "no axis 'r' in this domain"),
    (["probes.2.component=['water','mud']"], "probes.2.component.1", "material 'mud' is not defined"),
    (["probes.2.component=['water','water']"], "probes.2.component", "needs distinct materials"),
    (["probes.0.component=[]"], "probes.0.component", "needs distinct materials"),
    (["initial.regions.0.shape=cube"], "initial.regions.0.shape", "unknown shape 'cube'"),
    (["domain.cells=[128,64,32]"], "domain.lo", "has 2 entries but cells has 3"),
    (["domain.cells=[128.0,64]"], "domain.cells.0", "expected an integer"),
    (["time.cfl=2"], "time.cfl", "must be <= 1"),
    (["solver.tol=0.1"], "solver.tol", "must be < 0.001"),
    (["boundaries.y_lo={type='no_slip', wall_law='face_viscosity'}"], "boundaries.y_lo.wall_law", "wall_law needs mu_wall"),
    (["boundaries.y_lo={type='no_slip', mu_wall=0.3, wall_law='viscous'}"], "boundaries.y_lo.wall_law",
     "'coulomb' or 'face_viscosity'"),
    (["output.every=1e-9"], "output.every", "field outputs over time.end"),
    (["boundaries.y_lo={type='no_slip', velocity=[1.0, 0.5]}"], "boundaries.y_lo.velocity",
     "a wall cannot move through itself"),
    (["boundaries.y_lo={type='no_slip', velocity=[1.0]}"], "boundaries.y_lo.velocity", "needs 2 entries"),
    (["boundaries.y_lo={type='no_slip', mu_wall=0.3, velocity=[1.0, 0.0]}"], "boundaries.y_lo.velocity",
     "a friction wall (mu_wall) cannot also move"),
    (["boundaries.x_lo={type='inlet', component='water', velocity=0.5, tangential_velocity=[0.1, 0.2]}"],
     "boundaries.x_lo.tangential_velocity", "needs 1 entries, one per tangential axis (y)"),
    (["physics.pressure_reference=[0.5,0.45]"], "physics.pressure_reference",
     "p = 0 on the open side y_hi already fixes the pressure's level"),
    (["boundaries.y_hi={type='no_slip'}", "physics.pressure_reference=[0.5]"], "physics.pressure_reference",
     "needs 2 entries"),
    (["boundaries.y_hi={type='no_slip'}", "physics.pressure_reference=[0.5,7.0]"], "physics.pressure_reference",
     "point outside the domain"),
])
def test_other_rules(overrides, field, part):
    msg = error_of(overrides=overrides)
    assert msg.startswith(f"{field}: ") and part in msg and "(got " in msg and "allowed: " in msg


def test_output_interval_limit_is_time_end_over_max_outputs():
    """An interval that would stop the time step on 1e5 output times is refused; the limit's own
    value (time.end / MAX_FIELD_OUTPUTS) is accepted."""
    from slidewave.io.case import MAX_FIELD_OUTPUTS

    end = load_case(DAM).time.end
    assert load_case(DAM, [f"output.every={end / MAX_FIELD_OUTPUTS!r}"]).output.every == end / MAX_FIELD_OUTPUTS
    msg = error_of(overrides=[f"output.every={end / (10 * MAX_FIELD_OUTPUTS)!r}"])
    assert msg.startswith("output.every: ") and f"allowed: output.every >= time.end / {MAX_FIELD_OUTPUTS}" in msg


def test_axisymmetric_x_lo_must_be_axis():
    msg = error_of(AXI, ["boundaries.x_lo={type='no_slip'}"])
    assert msg.startswith("boundaries.x_lo.type: x_lo must be the axis")


def test_rheology_registry_errors_name_the_material(monkeypatch):
    class RheologyError(Exception):
        pass

    def make_viscosity(spec):
        if spec["model"] != "newtonian":
            raise RheologyError(f"mu_i: missing parameter 'mu_s' for model {spec['model']}")
        return object()

    reg = types.SimpleNamespace(make_viscosity=make_viscosity, RheologyError=RheologyError)
    monkeypatch.setattr(case_mod, "_rheology_registry", lambda: reg)
    load_case(DAM)  # newtonian passes through the registry
    msg = error_of(overrides=["materials.water.viscosity={model='mu_i'}"])
    assert msg.startswith("materials.water.viscosity: mu_i: missing parameter 'mu_s'")
    assert 'got {"model": "mu_i"}' in msg


def test_registry_gets_the_density_when_it_asks_for_it(monkeypatch):
    seen = []
    reg = types.SimpleNamespace(make_viscosity=lambda spec, density=None: seen.append((spec["model"], density)))
    monkeypatch.setattr(case_mod, "_rheology_registry", lambda: reg)
    load_case(DAM)
    assert seen == [("newtonian", 1.0), ("newtonian", 1000.0)]


@pytest.mark.parametrize("path", [DAM, AXI, TANK])
def test_probe_specs_are_accepted_by_the_probes_module(path):
    probes = pytest.importorskip("slidewave.probes.core")
    c = load_case(path)
    built = [probes.make_probe(spec, c.grid(), list(c.component_names)) for spec in c.probe_specs()]
    assert [p.name for p in built] == [p.name for p in c.probes]


def test_newtonian_fallback_without_registry(monkeypatch):
    monkeypatch.setattr(case_mod, "_rheology_registry", lambda: None)
    load_case(DAM)
    msg = error_of(overrides=["materials.water.viscosity={model='newtonian', nu=1e-6, mu=1e-3}"])
    assert msg.startswith("materials.water.viscosity: give exactly one of nu or mu")
    assert "allowed: nu > 0 (m2/s) or mu > 0 (Pa s)" in msg
    msg = error_of(overrides=["materials.water.viscosity={model='mu_I'}"])
    assert msg.startswith("materials.water.viscosity: unknown viscosity model 'mu_I'")


def test_structured_rheology_errors_extend_the_path(monkeypatch):
    class RheologyError(ValueError):
        def __init__(self, field, value, allowed):
            self.field, self.value, self.allowed = field, value, allowed
            super().__init__(f"{field}: value {value!r} is not allowed ({allowed})")

    def make_viscosity(spec, section="viscosity"):
        if spec["model"] != "newtonian":
            raise RheologyError(f"{section}.model", spec["model"], "one of: newtonian, mu_I")

    reg = types.SimpleNamespace(make_viscosity=make_viscosity, RheologyError=RheologyError)
    monkeypatch.setattr(case_mod, "_rheology_registry", lambda: reg)
    msg = error_of(overrides=["materials.water.viscosity.model=bogus"])
    assert msg == 'materials.water.viscosity.model: not allowed (got "bogus"; allowed: one of: newtonian, mu_I)'


def test_real_registry_is_used_when_present():
    pytest.importorskip("slidewave.rheology.registry")
    msg = error_of(overrides=["materials.water.viscosity.model=bogus"])
    assert msg.startswith('materials.water.viscosity.model: not allowed (got "bogus"; allowed:')
    assert "newtonian" in msg
