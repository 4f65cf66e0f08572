"""Table I as numbers, without building a plant when the URDF has not changed.

`ModelParameters.from_plant` (`model.urdf`) parses ``models/rabbit.urdf`` into a Drake plant and
reads the masses, inertias, lengths and COM offsets back (SI units). That needs pydrake (~0.4 s
to import), which a question on a mesh (`fivelink analyze`) otherwise never loads. `table_i`
returns the same array, memoized in the user's cache directory under the SHA-256 of the URDF's
bytes and the Drake version: a changed URDF or Drake misses the cache and is read again.
An unreadable or damaged cache entry is ignored and rewritten; a cache that cannot be written
only costs the plant.
"""
from __future__ import annotations

import hashlib
import json
import os
from importlib import metadata
from pathlib import Path

import numpy as np

URDF_PATH = Path(__file__).resolve().parents[2] / "models" / "rabbit.urdf"


def cache_dir() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(root) / "fivelink-drake"


def _key() -> str:
    try:
        drake = metadata.version("drake")
    except metadata.PackageNotFoundError:
        drake = "unknown"
    return hashlib.sha256(URDF_PATH.read_bytes() + drake.encode()).hexdigest()[:24]


def table_i() -> np.ndarray:
    """`ModelParameters.from_plant().as_array()` (13 numbers, the order of `ModelParameters`)."""
    path = cache_dir() / f"table_i-{_key()}.json"
    try:
        values = np.array(json.loads(path.read_text()), dtype=float)
        if values.shape == (13,) and np.all(np.isfinite(values)):
            return values
    except (OSError, ValueError, TypeError):
        pass
    from .urdf import ModelParameters
    values = ModelParameters.from_plant().as_array()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(values.tolist()))
        os.replace(tmp, path)
    except OSError:
        pass
    return values
