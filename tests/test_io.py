"""Output layer: atomic writes, VTK .vtr/.pvd, checkpoints, summary.json, plots."""
from __future__ import annotations

import json
import math
import os
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from slidewave.grid.mac import Grid
from slidewave.io.atomic import atomic_open, atomic_write_bytes, atomic_write_text
from slidewave.io.checkpoint import load_checkpoint, save_checkpoint
from slidewave.io.summary import read_summary, to_jsonable, validate_summary, write_summary
from slidewave.io.vtk import PvdSeries, read_pvd, read_vtr, read_vtr_meta, write_vtr

GRIDS = {
    "planar": Grid((7, 5), (0.0, -0.1), (0.7, 0.4)),
    "axisym": Grid((6, 4), (0.0, 0.0), (0.3, 0.2), axisymmetric=True),
    "3d": Grid((4, 3, 5), (0.0, 0.0, 0.0), (0.4, 0.3, 0.5)),
}


def _fields(grid, seed=0):
    rng = np.random.default_rng(seed)
    sh = grid.shape
    p = rng.standard_normal(sh) * 1e3
    p.flat[0] = np.nan
    p.flat[1] = -0.0
    p.flat[2] = np.inf
    return {
        "alpha.water": rng.random(sh),
        "alpha.slide": (rng.random(sh) > 0.5).astype(float),
        "p": p,
        "u": rng.standard_normal((grid.ndim,) + sh),
        "tensor": rng.standard_normal((grid.ndim, grid.ndim) + sh),
        "cell_id": np.arange(grid.ncells, dtype=np.int64).reshape(sh),
    }


def _bits_equal(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


# ---------------------------------------------------------------------------------- atomic
def test_atomic_write_replaces_and_keeps_old_on_error(tmp_path):
    path = tmp_path / "sub" / "file.txt"
    atomic_write_text(path, "old content\n")
    assert path.read_text() == "old content\n"
    with pytest.raises(RuntimeError):
        with atomic_open(path, "wb") as f:
            f.write(b"half of the new conte")
            raise RuntimeError("writer crashed")
    assert path.read_text() == "old content\n"
    assert sorted(p.name for p in path.parent.iterdir()) == ["file.txt"]  # no temp file left
    atomic_write_bytes(path, b"new")
    assert path.read_bytes() == b"new"
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600


# ---------------------------------------------------------------------------------- VTK
@pytest.mark.parametrize("kind", list(GRIDS))
@pytest.mark.parametrize("compress", [False, 6])
def test_vtr_round_trip_bitwise_and_wellformed_xml(tmp_path, kind, compress):
    grid = GRIDS[kind]
    fields = _fields(grid)
    path = write_vtr(tmp_path / "f.vtr", grid, fields, time=0.1, compress=compress)
    coords, back = read_vtr(path)
    assert len(coords) == grid.ndim
    for d in range(grid.ndim):
        assert _bits_equal(coords[d], grid.nodes(d))
    assert set(back) == set(fields)
    for k in fields:
        expect = fields[k].astype(np.int64 if fields[k].dtype.kind == "i" else np.float64)
        assert _bits_equal(back[k], expect), k
    meta = read_vtr_meta(path)
    assert meta == {"time": 0.1, "ndim": grid.ndim, "axisymmetric": grid.axisymmetric}

    root = ET.parse(path).getroot()  # well-formed XML
    assert root.tag == "VTKFile" and root.get("type") == "RectilinearGrid"
    assert root.get("header_type") == "UInt64" and root.get("byte_order") == "LittleEndian"
    rg = root.find("RectilinearGrid")
    n = list(grid.shape) + ([1] if grid.ndim == 2 else [])
    assert rg.get("WholeExtent") == " ".join(f"0 {k}" for k in n)
    arrays = {el.get("Name"): el for el in rg.find("Piece/CellData").findall("DataArray")}
    assert arrays["u"].get("NumberOfComponents") == "3"  # 2D vectors padded
    assert arrays["p"].get("NumberOfComponents") == "1"
    assert arrays["p"].get("type") == "Float64" and arrays["p"].get("format") == "binary"
    assert arrays["tensor"].get("NumberOfComponents") == str(grid.ndim ** 2)
    assert rg.find("Piece/CellData").get("Vectors") == "u"
    zc = rg.find("Piece/Coordinates").findall("DataArray")
    assert len(zc) == 3


def test_vtr_binary_layout_is_vtk_order(tmp_path):
    """Decode the raw base64 by hand: UInt64 byte count, then x-fastest little-endian doubles."""
    import base64
    import struct
    grid = GRIDS["3d"]
    p = np.arange(grid.ncells, dtype=float).reshape(grid.shape)
    write_vtr(tmp_path / "f.vtr", grid, {"p": p}, 0.0)
    el = ET.parse(tmp_path / "f.vtr").getroot().find(".//CellData/DataArray")
    raw = base64.b64decode(el.text)
    (nbytes,) = struct.unpack("<Q", raw[:8])
    assert nbytes == 8 * grid.ncells
    flat = np.frombuffer(raw[8:], "<f8")
    nx, ny, nz = grid.shape
    i, j, k = 1, 2, 3
    assert flat[i + nx * (j + ny * k)] == p[i, j, k]


def test_vtr_opens_in_vtk_if_available(tmp_path):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy
    grid = GRIDS["planar"]
    f = _fields(grid)
    write_vtr(tmp_path / "f.vtr", grid, f, 0.5, compress=1)
    r = vtk.vtkXMLRectilinearGridReader()
    r.SetFileName(str(tmp_path / "f.vtr"))
    r.Update()
    out = r.GetOutput()
    assert out.GetNumberOfCells() == grid.ncells
    u = vtk_to_numpy(out.GetCellData().GetArray("u")).reshape(grid.shape[1], grid.shape[0], 3)
    assert np.array_equal(u[..., 0].T, f["u"][0]) and np.all(u[..., 2] == 0)


def test_pvd_series_order_and_restart(tmp_path):
    grid = GRIDS["planar"]
    s = PvdSeries(tmp_path)
    times = [0.0, 0.05, 0.1, 0.15000000000000002, 0.2]
    for i, t in enumerate(times):
        path = s.write(grid, _fields(grid, seed=i), t)
        assert path == tmp_path / "fields" / f"fields_{i:06d}.vtr"
    entries = read_pvd(tmp_path / "fields.pvd")
    assert [t for t, _ in entries] == times  # exact, in order
    assert [p for _, p in entries] == [tmp_path / "fields" / f"fields_{i:06d}.vtr" for i in range(5)]
    root = ET.parse(tmp_path / "fields.pvd").getroot()
    assert root.get("type") == "Collection"
    assert root.find("Collection/DataSet").get("file") == "fields/fields_000000.vtr"  # relative
    with pytest.raises(ValueError):
        s.write(grid, _fields(grid), 0.1)  # time going backwards

    # restart at t = 0.1: later entries are dropped, numbering continues after the kept ones
    s2 = PvdSeries(tmp_path, restart_time=0.1)
    assert [t for t, _ in s2.entries] == [0.0, 0.05, 0.1]
    assert [t for t, _ in read_pvd(tmp_path / "fields.pvd")] == [0.0, 0.05, 0.1]
    new = s2.write(grid, _fields(grid, seed=9), 0.125)
    assert new.name == "fields_000003.vtr"
    _, back = read_vtr(new)
    assert _bits_equal(back["p"], _fields(grid, seed=9)["p"])
    assert [t for t, _ in read_pvd(tmp_path / "fields.pvd")] == [0.0, 0.05, 0.1, 0.125]
    # a new (non-restart) series starts from scratch
    s3 = PvdSeries(tmp_path)
    s3.write(grid, _fields(grid), 1.0)
    assert [t for t, _ in read_pvd(tmp_path / "fields.pvd")] == [1.0]


# ---------------------------------------------------------------------------------- checkpoint
def test_checkpoint_bitwise_round_trip_and_atomic(tmp_path, monkeypatch):
    rng = np.random.default_rng(3)
    a = rng.standard_normal((5, 6))
    a[0, 0] = np.nan
    a[0, 1] = -0.0
    a[0, 2] = -np.inf
    a.view(np.uint64)[1, 0] = 0x7FF8DEADBEEF0001  # NaN with a payload
    arrays = {"u": a, "v": rng.standard_normal((2, 3, 4)), "step": np.array(123456789012, dtype=np.int64),
              "mask": rng.random((3, 3)) > 0.5, "i32": np.arange(7, dtype=np.int32)}
    meta = {"t": 0.30000000000000004, "step": np.int64(17), "dt": np.float64(1e-5),
            "case": "C4", "nested": {"x": (1, 2)}, "bad": float("nan")}
    path = tmp_path / "checkpoint.npz"
    save_checkpoint(path, arrays, meta)
    back, m = load_checkpoint(path)
    assert set(back) == set(arrays)
    for k in arrays:
        assert _bits_equal(back[k], arrays[k]), k
    assert m["t"] == 0.30000000000000004 and m["step"] == 17 and m["dt"] == 1e-5
    assert m["nested"] == {"x": [1, 2]} and math.isnan(m["bad"]) and m["case"] == "C4"

    # a failing save leaves the previous checkpoint intact and loadable
    def broken_savez(f, **kw):
        f.write(b"PK\x03\x04 garbage")
        raise OSError("disk full")
    monkeypatch.setattr(np, "savez", broken_savez)
    with pytest.raises(OSError):
        save_checkpoint(path, {"u": np.zeros(3)}, {"t": 1.0})
    back, m = load_checkpoint(path)
    assert _bits_equal(back["u"], a) and m["t"] == 0.30000000000000004
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.npz"]


# ---------------------------------------------------------------------------------- summary
def _summary():
    return {
        "slidewave_version": "0.1.0", "case": "c4", "cells": np.int64(1200), "steps": 40,
        "sim_time_s": np.float64(0.8), "wall_time_s": 12.5, "compile_time_s": 3.25,
        "dt": {"min": np.float64(1e-4), "mean": 2e-4, "max": float("inf")},
        "volumes": {"slide": {"initial": 0.02, "final": np.float32(0.5)}},
        "probes": {"P1": float("nan"), "profile": np.array([[0.0, 1.0], [0.5, np.nan]]), "n": np.int32(3)},
        "extra": {"path": __import__("pathlib").Path("/tmp/x"), "flag": np.bool_(True), "t": (1, 2)},
    }


def test_summary_strict_json(tmp_path):
    path = write_summary(tmp_path / "summary.json", _summary(), validate=True)

    def no_constants(name):
        raise AssertionError(f"non-strict JSON constant {name}")
    data = json.loads(path.read_text(), parse_constant=no_constants)
    assert data == read_summary(path)
    assert data["cells"] == 1200 and isinstance(data["cells"], int)
    assert data["dt"] == {"min": 1e-4, "mean": 2e-4, "max": None}
    assert data["volumes"]["slide"]["final"] == 0.5
    assert data["probes"] == {"P1": None, "profile": [[0.0, 1.0], [0.5, None]], "n": 3}
    assert data["extra"] == {"path": "/tmp/x", "flag": True, "t": [1, 2]}
    bad = _summary()
    del bad["dt"]
    with pytest.raises(ValueError, match="dt"):
        validate_summary(bad)
    with pytest.raises(ValueError, match="dt"):
        write_summary(tmp_path / "s2.json", bad, validate=True)
    assert to_jsonable(np.float64("nan")) is None


# ---------------------------------------------------------------------------------- plots
def test_plot_run_writes_pngs(tmp_path):
    from slidewave.io.plots import plot_run
    from slidewave.probes import ProbeWriter, make_probe

    grid = Grid((24, 12), (0.0, 0.0), (0.6, 0.3))
    X, Z = grid.mesh()
    probes = [make_probe({"type": "gauge", "name": "P1", "x": 0.4, "level": 0.15}, grid, ["water", "slide"]),
              make_probe({"type": "line", "name": "S1", "start": [0.1, 0.0], "end": [0.1, 0.3], "n": 10,
                          "fields": ["alpha.slide", "u"]}, grid, ["water", "slide"])]
    series = PvdSeries(tmp_path)
    with ProbeWriter(tmp_path, probes) as pw:
        for i, t in enumerate([0.0, 0.1, 0.2]):
            h = 0.15 + 0.02 * np.sin(10 * X - t)
            slide = ((X < 0.15 + 0.2 * t) & (Z < 0.08)).astype(float)
            water = np.clip(0.5 + (h - Z) / 0.05, 0, 1) * (1 - slide)
            u = np.stack([np.sin(Z * 10), -np.cos(X * 10)]) * 0.1 * (t > 0)  # at rest at t = 0
            rock = (Z < 0.05 - 0.2 * (X - 0.5)) & (X > 0.5)  # a solid: closed cells, as a run with solids writes
            fields = {"alpha.water": water, "alpha.slide": slide, "alpha.air": 1 - water - slide,
                      "p": 1e3 * 9.81 * (0.3 - Z), "u": u * ~rock, "D_norm": np.abs(np.cos(Z * 10)),  # as every run
                      "open_frac": np.where(rock, 0.0, 1.0)}
            series.write(grid, fields, t)
            pw.sample(fields, t)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # e.g. quiver's autoscale of an all-zero field
        paths = plot_run(tmp_path, max_snapshots=2)
    names = sorted(p.name for p in paths)
    assert names == ["fields_000000.png", "fields_000002.png", "probe_P1.png", "probe_S1.png"]
    for p in paths:
        assert p.parent == tmp_path / "plots"
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_gauge_plot_marks_the_first_crest(tmp_path):
    """A gauge record with a crest: the plot takes the path that marks it (no warning, a PNG)."""
    from slidewave.io.plots import plot_probe_csv

    t = np.arange(0.0, 2.0, 0.01)
    eta = 0.08 * np.exp(-(((t - 1.0) / 0.1) ** 2))
    csv = tmp_path / "P1.csv"
    csv.write_text("t,eta\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, eta)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p = plot_probe_csv(csv, tmp_path / "P1.png", units=["m"], kind="gauge")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
