"""``summary.json``: the machine-readable record of a run.

Contract keys (every run writes them; other layers may add more):

- ``slidewave_version`` (str), ``case`` (str), ``cells`` (int), ``steps`` (int)
- ``sim_time_s``, ``wall_time_s``, ``compile_time_s`` (numbers)
- ``dt``: ``{"min", "mean", "max"}`` (s)
- ``volumes``: ``{component: {"initial", "final"}}`` (m^3, m^2 per unit width in 2D planar)
- ``probes``: ``{probe name: final value}`` (a number or a list, see :mod:`slidewave.probes`)

:func:`to_jsonable` turns NumPy (and JAX) scalars and arrays, tuples, paths and dataclasses into
plain JSON values; NaN and +-inf become ``null`` so the file is strict JSON.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .atomic import atomic_write_text

__all__ = ["SUMMARY_CONTRACT_KEYS", "to_jsonable", "validate_summary", "write_summary", "read_summary"]

SUMMARY_CONTRACT_KEYS = ("slidewave_version", "case", "cells", "steps", "sim_time_s", "wall_time_s",
                         "compile_time_s", "dt", "volumes", "probes")


def _float(x: float, nonfinite_to_none: bool):
    if nonfinite_to_none and not math.isfinite(x):
        return None
    return x


def to_jsonable(obj: Any, nonfinite_to_none: bool = True) -> Any:
    """Plain-JSON copy of ``obj`` (dict keys become str; non-finite floats become None unless
    ``nonfinite_to_none`` is False; unknown objects become their ``str``)."""
    rec = lambda o: to_jsonable(o, nonfinite_to_none)  # noqa: E731
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, np.integer)) and not isinstance(obj, np.bool_):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (float, np.floating)):
        return _float(float(obj), nonfinite_to_none)
    if isinstance(obj, (complex, np.complexfloating)):
        return [rec(obj.real), rec(obj.imag)]
    if isinstance(obj, Mapping):
        return {str(k): rec(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [rec(v) for v in obj]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return rec(dataclasses.asdict(obj))
    if isinstance(obj, np.ndarray) or hasattr(obj, "__array__"):
        arr = np.asarray(obj)
        if arr.dtype.hasobject:
            return rec(arr.tolist())
        return rec(arr.item() if arr.ndim == 0 else arr.tolist())
    return str(obj)


def validate_summary(summary: Mapping[str, Any]) -> None:
    """Raise ValueError if a contract key is missing or malformed."""
    missing = [k for k in SUMMARY_CONTRACT_KEYS if k not in summary]
    if missing:
        raise ValueError(f"summary: missing contract keys {missing}")
    dt = summary["dt"]
    if not isinstance(dt, Mapping) or any(k not in dt for k in ("min", "mean", "max")):
        raise ValueError("summary: 'dt' must be a dict with 'min', 'mean', 'max'")
    vols = summary["volumes"]
    if not isinstance(vols, Mapping) or any(
            not isinstance(v, Mapping) or "initial" not in v or "final" not in v for v in vols.values()):
        raise ValueError("summary: 'volumes' must map each component to {'initial', 'final'}")
    if not isinstance(summary["probes"], Mapping):
        raise ValueError("summary: 'probes' must be a dict {probe name: final value}")


def write_summary(path: str | os.PathLike, summary: Mapping[str, Any], *, validate: bool = False) -> Path:
    """Write ``summary`` as strict JSON (indent 2), atomically. With ``validate`` the contract
    keys are checked first (:func:`validate_summary`)."""
    if validate:
        validate_summary(summary)
    text = json.dumps(to_jsonable(summary), indent=2, allow_nan=False) + "\n"
    return atomic_write_text(path, text)


def read_summary(path: str | os.PathLike) -> dict:
    with open(path, encoding="utf-8") as f:
        return json.load(f)
