"""Writing results: atomic JSON/NPZ/CSV writers (a crash never leaves a half-written file)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np


def _atomic_write_bytes(path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray) or hasattr(obj, "__array__"):
        arr = np.asarray(obj)
        return arr.tolist() if arr.ndim else arr.item()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    return obj


def write_text_atomic(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (temp file + rename)."""
    _atomic_write_bytes(path, text.encode())


def write_json_atomic(path, obj, indent: int = 2) -> None:
    """Write ``obj`` (numpy values allowed) as JSON to ``path`` atomically (temp file + rename)."""
    _atomic_write_bytes(path, (json.dumps(_jsonable(obj), indent=indent) + "\n").encode())


def write_npz_atomic(path, arrays: dict) -> None:
    """Write a dict of arrays to ``path`` (``.npz``) atomically."""
    import io

    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    _atomic_write_bytes(path, buf.getvalue())


def write_csv_atomic(path, arrays: dict) -> None:
    """Write time-series channels as one CSV, flattening each channel's trailing axes into columns.

    A channel ``root_force`` of shape (N, 2, 3) becomes columns ``root_force[0][0] .. root_force[1][2]``.
    """
    cols, names = [], []
    n = None
    for key, val in arrays.items():
        a = np.asarray(val, dtype=float)
        if a.ndim == 0:
            continue
        n = a.shape[0] if n is None else n
        if a.shape[0] != n:
            continue
        flat = a.reshape(n, int(np.prod(a.shape[1:], dtype=int)))  # (n, 0) for an empty channel
        if a.ndim == 1:
            names.append(key)
        else:
            for idx in np.ndindex(*a.shape[1:]):
                names.append(key + "".join(f"[{i}]" for i in idx))
        cols.append(flat)
    table = np.concatenate(cols, axis=1) if cols else np.zeros((0, 0))
    import io

    buf = io.StringIO()
    buf.write(",".join(names) + "\n")
    np.savetxt(buf, table, delimiter=",", fmt="%.10e")
    _atomic_write_bytes(path, buf.getvalue().encode())
