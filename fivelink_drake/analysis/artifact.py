"""The mesh artifact (one ``.npz``) and atomic file writes for checkpoints.

Arrays (documented in the README): ``P`` (n, 10) mesh points, rad and rad/s; ``M`` (n, columns)
int32 next-point index, ``n`` = the absorbing failure state; ``cause`` (n, columns) int8 failure
code (0 = ok, `fast.stepmap.FAILURE_NAMES`); ``dist`` (n, columns) float32 weighted distance
d of eq. 13 to the chosen point (NaN on failure); ``friction_ratio``, ``min_normal_force``,
``scuff_depth``, ``liftoff_velocity``, ``impulse_ratio``, ``duration`` (n, columns) float32
diagnostics; ``columns`` (columns, 2) = (controller id, slope deg); ``parent_iteration`` (n,)
the iteration that added each point (0 = seed); ``origin_parent``, ``origin_column`` (n,) the
transition that created each point (-1 for seeds); ``iter_points``, ``iter_rows``,
``iter_failures`` per iteration; ``iter_wall_s`` (wall time, excluded from the checksum); and
``meta`` — a JSON string with the format version, config, seed, model/controller hash, package
versions, failure names and the checksum of every other array.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

FORMAT_VERSION = 1
UNCHECKED = ("meta", "iter_wall_s")


class ArtifactError(ValueError):
    """A mesh file or checkpoint that cannot be used (named in the message)."""


def _temporary(path: Path) -> tuple[int, str]:
    """(fd, name) of a new temporary file beside `path`, with the permissions a plain open()
    would give (0666 minus the umask; mkstemp alone makes it 0600)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)
    return fd, tmp


def atomic_savez(path, **arrays):
    """np.savez to a temporary file in the same folder, then rename over `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _temporary(path)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def json_ready(value):
    """`value` with every non-finite float (inf, -inf, nan) replaced by None (JSON ``null``) and
    numpy scalars made plain, through dicts, lists and tuples."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def atomic_write_text(path, text: str):
    """Write `text` to a temporary file in the same folder, then rename over `path`."""
    path = Path(path)
    fd, tmp = _temporary(path)
    with os.fdopen(fd, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def checksum(arrays: dict) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        if name in UNCHECKED:
            continue
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def load_npz(path, what: str = "file") -> dict:
    """All arrays of an npz, or an ArtifactError naming the file (missing, truncated, not npz)."""
    path = Path(path)
    if not path.exists():
        raise ArtifactError(f"{what} {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise ArtifactError(f"{what} {path} is corrupt or truncated (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as err:
        raise ArtifactError(f"{what} {path} is corrupt or truncated ({type(err).__name__}: {err})") from None


def save_mesh(path, arrays: dict, meta: dict):
    meta = {**meta, "format_version": FORMAT_VERSION, "checksum": checksum(arrays)}
    atomic_savez(path, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)


def load_mesh(path, expect_model_hash: str | None = None) -> tuple[dict, dict]:
    """(arrays, meta) of a mesh file after checking its format version, checksum and hashes."""
    arrays = load_npz(path, "mesh file")
    if "meta" not in arrays:
        raise ArtifactError(f"mesh file {path} has no metadata: not a fivelink mesh")
    try:
        meta = json.loads(str(arrays.pop("meta")))
    except json.JSONDecodeError:
        raise ArtifactError(f"mesh file {path}: metadata is not valid JSON") from None
    if meta.get("format_version") != FORMAT_VERSION:
        raise ArtifactError(f"mesh file {path} has format version {meta.get('format_version')!r}; "
                            f"this fivelink-drake reads version {FORMAT_VERSION}")
    if checksum(arrays) != meta.get("checksum"):
        raise ArtifactError(f"mesh file {path}: checksum mismatch, the arrays were modified or damaged")
    if expect_model_hash is not None:
        check_model_hash(path, meta, expect_model_hash)
    return arrays, meta


def check_model_hash(path, meta: dict, expect_model_hash: str):
    """Refuse a mesh built for another model, controllers or integrator."""
    if meta.get("model_hash") != expect_model_hash:
        raise ArtifactError(f"mesh file {path} was built for model/controller hash {meta.get('model_hash')}, "
                            f"but the current model and controllers hash to {expect_model_hash}; rebuild the mesh")
