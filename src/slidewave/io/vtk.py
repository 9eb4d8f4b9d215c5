"""VTK XML output: RectilinearGrid files (``.vtr``) with cell data, and a ParaView ``.pvd``
time-series index.

File layout (what ParaView sees)
--------------------------------
- 3D grids map axes (x, y, z) to VTK (X, Y, Z).
- 2D grids (planar (x, z) and axisymmetric (r, z)) map the horizontal/radial axis to VTK X and
  the vertical axis to VTK Y, with a single cell layer in VTK Z (nodes at -h/2 and h/2, h the
  smallest cell size), so ParaView's default 2D view shows the vertical upwards and a "Slice" at
  Z = 0 works. Axisymmetric files hold the r-z plane only.
- Every field is CellData. Scalars (``grid.shape``) are one component; vectors
  (``(ndim, *grid.shape)``) have three components, 2D vectors padded with a zero third
  component (so (u_x, u_z, 0) lies in the X-Y plane, like the coordinates); any other leading
  shape ``(k, ...)`` / ``(a, b, ...)`` is written with ``prod(lead)`` components (9 = a tensor).
- Data are ``format="binary"``: base64 of little-endian Float64 (Int64 for integer arrays) with
  a UInt64 byte-count header (``header_type="UInt64"``), optionally zlib-compressed
  (``vtkZLibDataCompressor``, block header as VTK writes it).
- FieldData holds ``TimeValue`` (ParaView uses it), ``slidewave_ndim`` and
  ``slidewave_axisymmetric``; each DataArray of a non-scalar field carries an extra
  ``slidewave_shape`` attribute (ignored by VTK) so :func:`read_vtr` restores the exact shape.

:func:`read_vtr` reads these files back bit-exactly (and also plain VTK-written ``.vtr`` files
with inline ascii/binary data, zlib or uncompressed, UInt32 or UInt64 headers).
"""
from __future__ import annotations

import base64
import math
import os
import re
import struct
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path
from typing import Mapping
from xml.sax.saxutils import quoteattr

import numpy as np

from .atomic import atomic_open, atomic_write_text

__all__ = ["write_vtr", "read_vtr", "read_vtr_meta", "read_pvd", "PvdSeries"]

_BLOCK = 1 << 16  # uncompressed bytes per zlib block

_VTK_TYPES = {
    "Float64": "<f8", "Float32": "<f4", "Int8": "<i1", "Int16": "<i2", "Int32": "<i4",
    "Int64": "<i8", "UInt8": "<u1", "UInt16": "<u2", "UInt32": "<u4", "UInt64": "<u8",
}


# --------------------------------------------------------------------------------------------
# encoding
# --------------------------------------------------------------------------------------------
def _encode(raw: bytes, compress: int) -> bytes:
    if not compress:
        return base64.b64encode(struct.pack("<Q", len(raw)) + raw)
    n = len(raw)
    nblocks = -(-n // _BLOCK)
    blocks = [zlib.compress(raw[i:i + _BLOCK], compress) for i in range(0, n, _BLOCK)]
    last = n % _BLOCK  # 0 means "the last block is full"
    header = struct.pack(f"<{3 + nblocks}Q", nblocks, _BLOCK, last, *[len(b) for b in blocks])
    return base64.b64encode(header) + base64.b64encode(b"".join(blocks))


def _decode(text: str, dtype: str, header_type: str, compressed: bool) -> np.ndarray:
    text = "".join(text.split())
    hsize = 8 if header_type == "UInt64" else 4
    hfmt = "Q" if hsize == 8 else "I"
    if not compressed:
        raw = base64.b64decode(text)
        (nbytes,) = struct.unpack("<" + hfmt, raw[:hsize])
        data = raw[hsize:hsize + nbytes]
    else:
        first = base64.b64decode(text[:4 * math.ceil(hsize / 3)])
        (nblocks,) = struct.unpack("<" + hfmt, first[:hsize])
        hlen = 4 * math.ceil(hsize * (3 + nblocks) / 3)
        head = struct.unpack(f"<{3 + nblocks}{hfmt}", base64.b64decode(text[:hlen])[:hsize * (3 + nblocks)])
        raw = base64.b64decode(text[hlen:])
        out, pos = [], 0
        for csize in head[3:]:
            out.append(zlib.decompress(raw[pos:pos + csize]))
            pos += csize
        data = b"".join(out)
    return np.frombuffer(data, dtype=dtype)


# --------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------
def _vtk_coords(grid) -> list[np.ndarray]:
    coords = [np.asarray(grid.nodes(d), dtype="<f8") for d in range(grid.ndim)]
    if grid.ndim == 2:
        h = float(min(grid.dx))
        coords.append(np.array([-0.5 * h, 0.5 * h], dtype="<f8"))
    return coords


def _prepare(name: str, value, grid) -> tuple[np.ndarray, str, int, tuple[int, ...]]:
    """Return (flat VTK-ordered array, VTK type, number of components, leading shape)."""
    arr = np.asarray(value)
    shape = tuple(grid.shape)
    nd = len(shape)
    if arr.shape == shape:
        lead: tuple[int, ...] = ()
    elif arr.ndim > nd and arr.shape[-nd:] == shape:
        lead = tuple(arr.shape[:-nd])
    else:
        raise ValueError(f"write_vtr: field {name!r} has shape {arr.shape}, expected {shape} "
                         f"or (k, *{shape})")
    if arr.dtype.kind in "iu":
        arr, vtype = arr.astype("<i8", copy=False), "Int64"
    elif arr.dtype.kind in "fb":
        arr, vtype = arr.astype("<f8", copy=False), "Float64"
    else:
        raise ValueError(f"write_vtr: field {name!r} has unsupported dtype {arr.dtype}")
    ncomp = int(np.prod(lead)) if lead else 1
    a = arr.reshape((ncomp,) + shape)
    if lead == (nd,) and nd == 2:  # pad 2D vectors to 3 components
        a = np.concatenate([a, np.zeros((1,) + shape, dtype=a.dtype)], axis=0)
        ncomp = 3
    # VTK order: x fastest, then y, then z; components interleaved per cell.
    a = np.transpose(a, tuple(range(nd, 0, -1)) + (0,))
    return np.ascontiguousarray(a).reshape(-1), vtype, ncomp, lead


def write_vtr(path: str | os.PathLike, grid, fields: Mapping[str, np.ndarray], time: float,
              compress: int | bool = False) -> Path:
    """Write ``fields`` (cell-centred NumPy arrays on ``grid``) to a ``.vtr`` file, atomically.

    ``compress``: False (raw base64, fastest) or a zlib level 1-9 (True = 1); compressed files
    are much smaller for volume fractions, at some CPU cost.
    """
    level = 1 if compress is True else int(compress or 0)
    coords = _vtk_coords(grid)
    ncell = [len(c) - 1 for c in coords]
    extent = " ".join(f"0 {n}" for n in ncell)
    comp_attr = ' compressor="vtkZLibDataCompressor"' if level else ""
    prepared = [(k,) + _prepare(k, v, grid) for k, v in fields.items()]
    active = ""
    for k, _, _, ncomp, lead in prepared:
        if lead == (grid.ndim,):
            active = f" Vectors={quoteattr(k)}"
            if k == "u":
                break

    with atomic_open(path, "wb") as f:
        w = f.write
        w(b'<?xml version="1.0"?>\n')
        w(f'<VTKFile type="RectilinearGrid" version="1.0" byte_order="LittleEndian" '
          f'header_type="UInt64"{comp_attr}>\n'.encode())
        w(f'  <RectilinearGrid WholeExtent="{extent}">\n'.encode())
        w(b"    <FieldData>\n")
        w(f'      <DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">'
          f"{float(time)!r}</DataArray>\n".encode())
        w(f'      <DataArray type="Int32" Name="slidewave_ndim" NumberOfTuples="1" format="ascii">'
          f"{grid.ndim}</DataArray>\n".encode())
        w(f'      <DataArray type="Int32" Name="slidewave_axisymmetric" NumberOfTuples="1" '
          f'format="ascii">{int(bool(grid.axisymmetric))}</DataArray>\n'.encode())
        w(b"    </FieldData>\n")
        w(f'    <Piece Extent="{extent}">\n'.encode())
        w(f"      <CellData{active}>\n".encode())
        for k, flat, vtype, ncomp, lead in prepared:
            shape_attr = f' slidewave_shape="{" ".join(map(str, lead))}"' if lead else ""
            w(f'        <DataArray type="{vtype}" Name={quoteattr(k)} NumberOfComponents="{ncomp}"'
              f'{shape_attr} format="binary">'.encode())
            w(_encode(flat.tobytes(), level))
            w(b"</DataArray>\n")
        w(b"      </CellData>\n")
        w(b"      <Coordinates>\n")
        for name, c in zip("xyz", coords):
            w(f'        <DataArray type="Float64" Name="{name}" NumberOfComponents="1" '
              f'format="binary">'.encode())
            w(_encode(c.tobytes(), level))
            w(b"</DataArray>\n")
        w(b"      </Coordinates>\n")
        w(b"    </Piece>\n  </RectilinearGrid>\n</VTKFile>\n")
    return Path(path)


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------
def _read_array(el: ET.Element, header_type: str, compressed: bool, big_endian: bool) -> np.ndarray:
    vtype = el.get("type")
    if vtype not in _VTK_TYPES:
        raise ValueError(f"read_vtr: unsupported DataArray type {vtype!r}")
    dtype = _VTK_TYPES[vtype]
    if big_endian:
        dtype = dtype.replace("<", ">")
    fmt = el.get("format", "ascii")
    text = el.text or ""
    if fmt == "ascii":
        return np.array(text.split(), dtype=float).astype(dtype)
    if fmt == "binary":
        return _decode(text, dtype, header_type, compressed)
    raise ValueError(f"read_vtr: DataArray format {fmt!r} is not supported (only inline data)")


def _field_data(rg: ET.Element, header_type: str, compressed: bool, big: bool) -> dict:
    out = {}
    fd = rg.find("FieldData")
    if fd is not None:
        for el in fd.findall("DataArray"):
            out[el.get("Name")] = _read_array(el, header_type, compressed, big)
    return out


def _parse_root(path) -> tuple[ET.Element, str, bool, bool]:
    root = ET.parse(os.fspath(path)).getroot()
    if root.tag != "VTKFile" or root.get("type") != "RectilinearGrid":
        raise ValueError(f"read_vtr: {path} is not a VTK RectilinearGrid file")
    header_type = root.get("header_type", "UInt32")
    compressor = root.get("compressor", "")
    if compressor and compressor != "vtkZLibDataCompressor":
        raise ValueError(f"read_vtr: compressor {compressor!r} is not supported")
    return root, header_type, bool(compressor), root.get("byte_order", "LittleEndian") == "BigEndian"


def _meta_from(fd: dict, ncoords: int) -> dict:
    ndim = int(fd["slidewave_ndim"][0]) if "slidewave_ndim" in fd else ncoords
    return {
        "time": float(fd["TimeValue"][0]) if "TimeValue" in fd else None,
        "ndim": ndim,
        "axisymmetric": bool(fd["slidewave_axisymmetric"][0]) if "slidewave_axisymmetric" in fd else False,
    }


def read_vtr_meta(path: str | os.PathLike) -> dict:
    """``{"time", "ndim", "axisymmetric"}`` of a ``.vtr`` file (time None if absent)."""
    root, ht, comp, big = _parse_root(path)
    rg = root.find("RectilinearGrid")
    return _meta_from(_field_data(rg, ht, comp, big), 3)


def read_vtr(path: str | os.PathLike) -> tuple[tuple[np.ndarray, ...], dict[str, np.ndarray]]:
    """Read a ``.vtr`` file: (node coordinates per grid axis, cell fields).

    For files written by :func:`write_vtr` the result is exactly what was written: 2D files give
    two coordinate arrays and fields of the 2D grid shape, vectors lose their zero padding.
    """
    root, ht, comp, big = _parse_root(path)
    rg = root.find("RectilinearGrid")
    meta = _meta_from(_field_data(rg, ht, comp, big), 3)
    piece = rg.find("Piece")
    coords = [_read_array(el, ht, comp, big).astype("<f8", copy=False)
              for el in piece.find("Coordinates").findall("DataArray")]
    ncell = [max(len(c) - 1, 1) for c in coords]
    ndim = meta["ndim"]
    fields: dict[str, np.ndarray] = {}
    cd = piece.find("CellData")
    for el in (cd.findall("DataArray") if cd is not None else []):
        name = el.get("Name")
        ncomp = int(el.get("NumberOfComponents", "1"))
        a = _read_array(el, ht, comp, big)
        a = a.reshape(ncell[2], ncell[1], ncell[0], ncomp)
        a = np.transpose(a, (3, 2, 1, 0))  # (comp, x, y, z)
        if ndim == 2:
            a = a[..., 0]
        spatial = a.shape[1:]
        lead_attr = el.get("slidewave_shape")
        if lead_attr is not None:
            lead = tuple(int(s) for s in lead_attr.split())
            a = a[: int(np.prod(lead))].reshape(lead + spatial)
        elif ncomp == 1:
            a = a[0]
        fields[name] = np.ascontiguousarray(a)
    return tuple(coords[:ndim]), fields


# --------------------------------------------------------------------------------------------
# .pvd time series
# --------------------------------------------------------------------------------------------
def _pvd_entries(pvd_path: Path) -> list[tuple[float, str]]:
    root = ET.parse(os.fspath(pvd_path)).getroot()
    coll = root.find("Collection")
    out = []
    for ds in (coll.findall("DataSet") if coll is not None else []):
        out.append((float(ds.get("timestep", "0")), ds.get("file")))
    return out


def read_pvd(path: str | os.PathLike) -> list[tuple[float, Path]]:
    """(time, absolute file path) entries of a ``.pvd`` collection, in file order."""
    path = Path(path)
    return [(t, (path.parent / f)) for t, f in _pvd_entries(path)]


class PvdSeries:
    """A time series of ``.vtr`` files plus the ``.pvd`` index ParaView opens.

    Files are ``out_dir/<name>/<name>_000000.vtr`` …; the index ``out_dir/<name>.pvd`` refers
    to them relatively and is rewritten atomically after each file, so it is always valid.

    ``restart_time``: None starts a new series (an existing index is overwritten at the first
    write); a number re-opens an existing index, keeps the entries with time <= restart_time
    and continues the numbering after them (files of dropped entries are overwritten as the
    run reaches them again; none is deleted).
    """

    def __init__(self, out_dir: str | os.PathLike, name: str = "fields",
                 restart_time: float | None = None, compress: int | bool = False):
        if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
            raise ValueError(f"PvdSeries: name {name!r} must be letters, digits, '_', '.', '-'")
        self.out_dir = Path(out_dir)
        self.name = name
        self.compress = compress
        self.pvd_path = self.out_dir / f"{name}.pvd"
        self.data_dir = self.out_dir / name
        self._entries: list[tuple[float, str]] = []
        self._next = 0
        if restart_time is not None and self.pvd_path.exists():
            self._entries = [(t, f) for t, f in _pvd_entries(self.pvd_path) if t <= restart_time]
            self._write_index()
        pat = re.compile(rf"{re.escape(name)}_(\d+)\.vtr$")
        idx = [int(m.group(1)) for _, f in self._entries if (m := pat.search(f))]
        self._next = max(idx) + 1 if idx else len(self._entries)

    @property
    def entries(self) -> list[tuple[float, str]]:
        """(time, path relative to out_dir) of every file in the index, in order."""
        return list(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def write(self, grid, fields: Mapping[str, np.ndarray], time: float) -> Path:
        """Write one output time and update the index. Times must not decrease; writing the
        same time as the last entry again replaces that entry's file."""
        time = float(time)
        if self._entries and time < self._entries[-1][0]:
            raise ValueError(f"PvdSeries: time {time!r} is before the last entry "
                             f"{self._entries[-1][0]!r}")
        if self._entries and time == self._entries[-1][0]:
            rel = self._entries.pop()[1]
        else:
            rel = f"{self.name}/{self.name}_{self._next:06d}.vtr"
            self._next += 1
        path = self.out_dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        write_vtr(path, grid, fields, time, compress=self.compress)
        self._entries.append((time, rel))
        self._write_index()
        return path

    def _write_index(self) -> None:
        lines = ['<?xml version="1.0"?>',
                 '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
                 "  <Collection>"]
        for t, f in self._entries:
            lines.append(f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(f)}/>')
        lines += ["  </Collection>", "</VTKFile>", ""]
        atomic_write_text(self.pvd_path, "\n".join(lines))
