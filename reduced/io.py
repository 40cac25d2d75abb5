"""One JSON encoding for every file and printout of the package, and atomic writes.

JSON has no inf or nan: they are written as null. numpy scalars and arrays become numbers and lists,
paths become strings, dataclasses their fields. Files are written to a temporary name in the same
directory and renamed, so a killed run never leaves half a file behind.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["jsonable", "dumps", "write_text_atomic", "write_json"]


def jsonable(o):
    """A JSON-ready copy of ``o``: non-finite floats -> None, numpy -> Python, Path -> str."""
    if isinstance(o, bool) or o is None or isinstance(o, (int, str)):
        return o
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return jsonable(o.item())
    if isinstance(o, np.ndarray):
        return jsonable(o.tolist())
    if isinstance(o, dict):
        return {str(k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, Path):
        return str(o)
    if dataclasses.is_dataclass(o) and not isinstance(o, type):
        if hasattr(o, "to_dict"):
            return jsonable(o.to_dict())
        # field by field, so that a nested dataclass's own to_dict is honoured
        return {f.name: jsonable(getattr(o, f.name)) for f in dataclasses.fields(o)}
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def dumps(o, indent=None) -> str:
    """``json.dumps`` of :func:`jsonable` (strict: no NaN tokens)."""
    return json.dumps(jsonable(o), indent=indent, allow_nan=False)


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same directory and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())      # mkstemp makes 0600; give the file the usual permissions
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def write_json(path, o, indent: int = 2) -> Path:
    """Write ``o`` as JSON (:func:`dumps`) atomically."""
    return write_text_atomic(path, dumps(o, indent=indent) + "\n")
