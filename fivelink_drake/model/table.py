"""Table I as numbers, without building a plant when the model has not changed.

`model.urdf.parameters_from_plant` parses a model's URDF into a Drake plant and reads the
masses, inertias, lengths and COM offsets back (SI units). That needs pydrake (~0.4 s to
import), which a question on a mesh (`fivelink analyze`) otherwise never loads. `table_i(model)`
returns the same array, memoized in the user's cache directory under the SHA-256 of the URDF's
text, gravity and the Drake version: a changed model or Drake misses the cache and is read
again. An unreadable or damaged cache entry is ignored and rewritten; a cache that cannot be
written only costs the plant. Reading the numbers back through the plant (rather than from the
model file) keeps the compiled map on exactly the doubles the Drake diagram uses.
"""
from __future__ import annotations

import hashlib
import json
import os
from importlib import metadata
from pathlib import Path

import numpy as np

from .parameters import URDF_PATH


def cache_dir() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(root) / "fivelink-drake"


def _key(model) -> str:
    try:
        drake = metadata.version("drake")
    except metadata.PackageNotFoundError:
        drake = "unknown"
    text = URDF_PATH.read_bytes() if model is None else model.urdf().encode() + repr(model.parameters().g).encode()
    return hashlib.sha256(text + drake.encode()).hexdigest()[:24]


def table_i(model=None) -> np.ndarray:
    """`parameters_from_plant(make_floating_plant(model=model)).as_array()` (13 numbers, the
    order of `ModelParameters`); model: a `model.spec.ModelSpec`, None for models/rabbit.urdf."""
    path = cache_dir() / f"table_i-{_key(model)}.json"
    try:
        values = np.array(json.loads(path.read_text()), dtype=float)
        if values.shape == (13,) and np.all(np.isfinite(values)):
            return values
    except (OSError, ValueError, TypeError):
        pass
    from .urdf import make_floating_plant, parameters_from_plant
    values = parameters_from_plant(make_floating_plant(model=model)).as_array()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(values.tolist()))
        os.replace(tmp, path)
    except OSError:
        pass
    return values
