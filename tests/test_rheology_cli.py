"""``slidewave rheology element-test`` and ``plot`` through the Typer app."""
import json

import pytest
from typer.testing import CliRunner

from slidewave.rheology.cli import app
from slidewave.rheology.element_test import THESIS_TABLE_I1

runner = CliRunner()


def test_element_test_json():
    r = runner.invoke(app, ["element-test", "--json"])
    assert r.exit_code == 0, r.output
    rows = json.loads(r.output)
    assert len(rows) == 9
    assert set(rows[0]) == {"lode_deg", "model", "eta_D_over_p", "Tdev_over_p", "Tdev_rel",
                            "T_over_p", "T_rel"}
    assert [(r["lode_deg"], r["model"]) for r in rows] == list(THESIS_TABLE_I1)
    mc = next(r for r in rows if (r["lode_deg"], r["model"]) == (-30, "MC"))
    assert mc["eta_D_over_p"] == pytest.approx(0.428, abs=0.0005)
    assert mc["Tdev_rel"] == pytest.approx(1.44, abs=0.005)


def test_element_test_table_and_phi():
    r = runner.invoke(app, ["element-test"])
    assert r.exit_code == 0 and r.output.count("\n") >= 11
    assert " -30°    MC     0.428     0.857     1.440     0.949     1.315" in r.output
    rows = json.loads(runner.invoke(app, ["element-test", "--phi", "30", "--json"]).output)
    assert rows[0]["eta_D_over_p"] == pytest.approx(0.25, rel=1e-12)  # sin(30)/2
    assert runner.invoke(app, ["element-test", "--phi", "95"]).exit_code != 0


def test_plot_writes_pngs(tmp_path):
    r = runner.invoke(app, ["plot", str(tmp_path / "figs")])
    assert r.exit_code == 0, r.output
    files = sorted((tmp_path / "figs").glob("*.png"))
    assert [f.name for f in files] == sorted(["yield_surfaces_I3.png", "alignment_I2.png",
                                              "particle_pressure_phi_I_II4.png",
                                              "particle_pressure_phi_J_II5.png",
                                              "drag_permeability_II6.png"])
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 10_000
