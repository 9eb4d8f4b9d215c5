"""CSV output of probes: ``out_dir/probes/NAME.csv`` with a header row ``t,<columns>``.

Rows are buffered in memory and appended on :meth:`ProbeWriter.flush` with one ``os.write`` of
complete lines followed by fsync; if that write fails part-way the file is truncated back to
its previous length, so the file always ends with a complete row. (Only an OS crash or power
loss in the middle of an append could leave a torn last line; re-opening the writer with
``restart_time`` drops any incomplete row.) Values are written with ``repr`` (shortest exact
round trip, ``nan`` for NaN).

``out_dir/probes/probes.json`` lists each probe's type, columns and units (used by the plots).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..io.atomic import atomic_write_text, fsync_dir
from .core import Probe

__all__ = ["ProbeWriter", "read_probe_csv"]


def _fmt(row: Iterable[float]) -> str:
    return ",".join(repr(float(v)) for v in row) + "\n"


def read_probe_csv(path: str | os.PathLike) -> tuple[list[str], list[list[float]]]:
    """(header, rows) of a probe CSV; an incomplete or unparsable row ends the read."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    lines = text.split("\n")
    if not lines or not lines[0]:
        return [], []
    header = lines[0].split(",")
    complete = lines[1:-1] if not text.endswith("\n") else lines[1:]
    rows = []
    for line in complete:
        if not line:
            continue
        parts = line.split(",")
        if len(parts) != len(header):
            break
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            break
    return header, rows


class ProbeWriter:
    """Writes the rows of ``probes`` to ``out_dir/probes/NAME.csv``.

    ``restart_time`` None starts new files (existing ones are replaced); a number re-opens the
    existing files, keeps the rows with t <= restart_time (rewritten atomically), restores each
    probe's ``final_value`` from them, and appends after them. A file whose header does not
    match the probe's columns raises ValueError. ``flush_rows``: flush automatically once this
    many rows are buffered.
    """

    def __init__(self, out_dir: str | os.PathLike, probes: Iterable[Probe],
                 restart_time: float | None = None, flush_rows: int = 10000):
        self.dir = Path(out_dir) / "probes"
        self.probes = list(probes)
        names = [p.name for p in self.probes]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"ProbeWriter: probe names must be unique, repeated: {dup}")
        self.flush_rows = int(flush_rows)
        self._buf: dict[str, list[str]] = {p.name: [] for p in self.probes}
        self._nbuf = 0
        self.dir.mkdir(parents=True, exist_ok=True)
        for p in self.probes:
            path = self.path(p)
            header = ["t"] + list(p.columns)
            head_line = ",".join(header) + "\n"
            if restart_time is not None and path.exists():
                old_header, rows = read_probe_csv(path)
                if old_header != header:
                    raise ValueError(f"ProbeWriter: {path} has columns {old_header}, the probe "
                                     f"now has {header}; move the file away to restart")
                rows = [r for r in rows if r[0] <= restart_time]
                atomic_write_text(path, head_line + "".join(_fmt(r) for r in rows))
                p.restore(rows)
            else:
                atomic_write_text(path, head_line)
        if self.probes:
            meta = {p.name: {"type": p.type, "columns": list(p.columns), "units": list(p.units)}
                    for p in self.probes}
            atomic_write_text(self.dir / "probes.json", json.dumps(meta, indent=2) + "\n")

    def path(self, probe: Probe | str) -> Path:
        name = probe if isinstance(probe, str) else probe.name
        return self.dir / f"{name}.csv"

    def sample(self, fields: Mapping[str, Any], t: float) -> None:
        """Sample every probe at time t (rows are buffered)."""
        for p in self.probes:
            rows = p.sample(fields, t)
            self._buf[p.name].extend(_fmt(r) for r in rows)
            self._nbuf += len(rows)
        if self._nbuf >= self.flush_rows:
            self.flush()

    def flush(self) -> None:
        """Append the buffered rows to the files (fsynced)."""
        for p in self.probes:
            lines = self._buf[p.name]
            if not lines:
                continue
            data = "".join(lines).encode("utf-8")
            fd = os.open(self.path(p), os.O_WRONLY | os.O_APPEND)
            try:
                size = os.fstat(fd).st_size
                try:
                    view = memoryview(data)
                    while view:
                        n = os.write(fd, view)
                        view = view[n:]
                    os.fsync(fd)
                except BaseException:
                    os.ftruncate(fd, size)
                    raise
            finally:
                os.close(fd)
            lines.clear()
        self._nbuf = 0

    def final_values(self) -> dict[str, Any]:
        """{probe name: final value} for summary.json."""
        return {p.name: p.final_value for p in self.probes}

    def close(self) -> None:
        self.flush()
        fsync_dir(self.dir)

    def __enter__(self) -> "ProbeWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
