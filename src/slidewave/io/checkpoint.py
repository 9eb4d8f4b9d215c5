"""Restart checkpoints: one ``.npz`` file holding named arrays and a JSON metadata record.

The file is written to a temporary file in the same directory, fsynced and renamed over the
target, so the previous checkpoint stays intact (and loadable) until the new one is complete.
Arrays round-trip bit-exactly (float64 NaN payloads, -0.0, integer and boolean dtypes, 0-d
arrays); the metadata is JSON (tuples come back as lists; NaN and +-inf are preserved). No
pickling is used on either side.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .atomic import atomic_open
from .summary import to_jsonable

__all__ = ["save_checkpoint", "load_checkpoint", "CHECKPOINT_FORMAT"]

CHECKPOINT_FORMAT = 1
_META_KEY = "__slidewave_meta__"


def save_checkpoint(path: str | os.PathLike, arrays: Mapping[str, np.ndarray],
                    meta: Mapping[str, Any] | None = None, *, compress: bool = False) -> Path:
    """Save ``arrays`` (name -> array) and ``meta`` (JSON-able dict) to ``path`` atomically.

    ``meta`` gets ``"checkpoint_format"`` added. ``compress`` uses zip deflate (smaller, slower).
    """
    out: dict[str, np.ndarray] = {}
    for k, v in arrays.items():
        if k == _META_KEY:
            raise ValueError(f"save_checkpoint: array name {k!r} is reserved")
        a = np.asarray(v)
        if a.dtype.hasobject:
            raise ValueError(f"save_checkpoint: array {k!r} has object dtype (not storable without pickle)")
        out[k] = a
    m = dict(to_jsonable(dict(meta or {}), nonfinite_to_none=False))
    m["checkpoint_format"] = CHECKPOINT_FORMAT
    out[_META_KEY] = np.frombuffer(json.dumps(m, allow_nan=True).encode("utf-8"), dtype=np.uint8)
    saver = np.savez_compressed if compress else np.savez
    with atomic_open(path, "wb") as f:
        saver(f, **out)
    return Path(path)


def load_checkpoint(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Load a checkpoint written by :func:`save_checkpoint`: (arrays, meta)."""
    with np.load(os.fspath(path), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k != _META_KEY}
        meta = json.loads(z[_META_KEY].tobytes().decode("utf-8")) if _META_KEY in z.files else {}
    return arrays, meta
