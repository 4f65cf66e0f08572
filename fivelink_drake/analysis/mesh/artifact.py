"""The mesh artifact (one ``.npz``) and atomic file writes for checkpoints.

Arrays (documented in the README): ``P`` (n, 10) mesh points, rad and rad/s; ``M`` (n, columns)
int32 next-point index, ``n`` = the absorbing failure state; ``cause`` (n, columns) int8 failure
code (0 = ok, `fast.stepmap.FAILURE_NAMES`); ``dist`` (n, columns) float32 weighted distance
d of eq. 13 to the chosen point (NaN on failure); ``friction_ratio``, ``min_normal_force``,
``scuff_depth``, ``liftoff_velocity``, ``impulse_ratio``, ``duration`` (n, columns) float32
diagnostics; ``columns`` (columns, 2) = (controller id, slope deg); ``parent_iteration`` (n,)
the iteration that added each point (0 = seed); ``origin_parent``, ``origin_column`` (n,) the
transition that created each point (-1 for seeds; parent -2 for a guided walk's state,
`analysis.mesh.guide.walk_states`, with the column of its last step); ``iter_points``, ``iter_rows``,
``iter_failures`` per iteration; ``iter_wall_s`` (wall time, excluded from the checksum); and
``meta`` — a JSON string with the format version, config, seed, model/controller hash, package
versions, failure names, a checksum over every other array and one per array (``checksums``).
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ...errors import UserError

FORMAT_VERSION = 1
UNCHECKED = ("meta", "iter_wall_s")


class ArtifactError(UserError):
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


def _feed(h, name: str, a):
    a = np.ascontiguousarray(a)
    h.update(name.encode())
    h.update(str(a.dtype).encode())
    h.update(str(a.shape).encode())
    h.update(a.reshape(-1).view(np.uint8) if a.size else b"")  # the bytes of tobytes(), without its copy


def checksum(arrays) -> str:
    """SHA-256 over every checked array (name, dtype, shape, bytes), in name order."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        if name not in UNCHECKED:
            _feed(h, name, arrays[name])
    return h.hexdigest()


def array_checksums(arrays) -> dict:
    """The same digest per array, so one array can be checked without reading the others."""
    out = {}
    for name in sorted(arrays):
        if name not in UNCHECKED:
            h = hashlib.sha256()
            _feed(h, name, arrays[name])
            out[name] = h.hexdigest()
    return out


NPZ_ERRORS = (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError)


def _existing_npz(path, what: str) -> Path:
    path = Path(path)
    if not path.exists():
        raise ArtifactError(f"{what} {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise ArtifactError(f"{what} {path} is corrupt or truncated (not an .npz archive)")
    return path


def _npz_error(path, err, what: str = "mesh file") -> ArtifactError:
    return ArtifactError(f"{what} {path} is corrupt or truncated ({type(err).__name__}: {err})")


def load_npz(path, what: str = "file") -> dict:
    """All arrays of an npz, or an ArtifactError naming the file (missing, truncated, not npz)."""
    path = _existing_npz(path, what)
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except NPZ_ERRORS as err:
        raise _npz_error(path, err, what) from None


def save_mesh(path, arrays: dict, meta: dict):
    meta = {**meta, "format_version": FORMAT_VERSION, "checksum": checksum(arrays),
            "checksums": array_checksums(arrays)}
    atomic_savez(path, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)


def _read_meta(path) -> tuple[dict, list]:
    """(meta, the names of the other arrays) of a mesh file, format version checked."""
    path = _existing_npz(path, "mesh file")
    try:
        with np.load(path, allow_pickle=False) as z:
            raw = str(z["meta"]) if "meta" in z.files else None
            names = [k for k in z.files if k != "meta"]
    except NPZ_ERRORS as err:
        raise _npz_error(path, err) from None
    if raw is None:  # a readable .npz, but not a mesh (outside the try: not "corrupt or truncated")
        raise ArtifactError(f"mesh file {path} has no metadata: not a fivelink mesh (a file from `fivelink mesh`?)")
    try:
        meta = json.loads(raw)
    except json.JSONDecodeError:
        raise ArtifactError(f"mesh file {path}: metadata is not valid JSON") from None
    if meta.get("format_version") != FORMAT_VERSION:
        raise ArtifactError(f"mesh file {path} has format version {meta.get('format_version')!r}; "
                            f"this fivelink-drake reads version {FORMAT_VERSION}")
    return meta, names


class LazyMesh(Mapping):
    """A mesh file's arrays read on first use, each checked against its own checksum
    (``meta["checksums"]``): a question that needs P, M and dist does not read (or hash) the
    diagnostics. A damaged or modified array raises ArtifactError when it is first read."""

    def __init__(self, path, names, checksums: dict):
        self.path, self._names, self._sums, self._cache = Path(path), list(names), checksums, {}

    def __getitem__(self, name):
        if name not in self._cache:
            if name not in self._names:
                raise KeyError(name)
            try:
                with np.load(self.path, allow_pickle=False) as z:
                    a = z[name]
            except NPZ_ERRORS as err:
                raise _npz_error(self.path, err) from None
            if name not in UNCHECKED and array_checksums({name: a}).get(name) != self._sums.get(name):
                raise ArtifactError(f"mesh file {self.path}: checksum mismatch in array {name!r}, "
                                    "the arrays were modified or damaged")
            self._cache[name] = a
        return self._cache[name]

    def __iter__(self):
        return iter(self._names)

    def __len__(self):
        return len(self._names)


def load_mesh(path, expect_model_hash: str | None = None, lazy: bool = False) -> tuple[dict, dict]:
    """(arrays, meta) of a mesh file after checking its format version, checksum and hashes.
    ``lazy``: arrays as a `LazyMesh` (each read and checked on first use) when the file has
    per-array checksums (meshes written before them are read and checked whole)."""
    meta, names = _read_meta(path)
    if lazy and isinstance(meta.get("checksums"), dict) and set(meta["checksums"]) <= set(names):
        arrays = LazyMesh(path, names, meta["checksums"])
    else:
        arrays = load_npz(path, "mesh file")
        arrays.pop("meta")
        if checksum(arrays) != meta.get("checksum"):
            raise ArtifactError(f"mesh file {path}: checksum mismatch, the arrays were modified or damaged")
    if expect_model_hash is not None:
        check_model_hash(path, meta, expect_model_hash)
    return arrays, meta


def check_model_hash(path, meta: dict, expect_model_hash: str):
    """Refuse a mesh built for another model, controllers or integrator."""
    if meta.get("model_hash") != expect_model_hash:
        raise ArtifactError(f"mesh file {path} was built for model/controller hash {meta.get('model_hash')}, "
                            f"but the current model and controllers hash to {expect_model_hash}: rebuild it "
                            "(fivelink mesh --config ... --out ...)")


def mesh_records(model, cset) -> dict:
    """The meta entries that record a mesh's model and controller set, read back by `mesh_model`
    and `mesh_controller_set`: ``model`` (its summary and file text) unless it is the literal
    model, ``controller_set`` unless it is the model's own set (`control.sets.is_model_set`), so
    that a mesh of the literal model and its own controllers is written as before models and sets
    were data."""
    from ...control.sets import is_model_set
    out = {}
    if model.digest() != _literal_digest():
        out["model"] = {**model.summary(), "toml": model.to_toml()}
    if not is_model_set(cset, model):
        out["controller_set"] = {**cset.summary(), "toml": cset.to_toml()}
    return out


def mesh_model(meta: dict | None):
    """The `model.spec.ModelSpec` a mesh was built with: its record's (`mesh_records`), else the
    literal model."""
    from ...model.spec import ModelFileError, load_model, parse_model
    entry = (meta or {}).get("model")
    if not entry:
        return load_model()
    try:
        spec = parse_model(entry["toml"], source=f"mesh model {entry.get('name')}")
    except (KeyError, ModelFileError) as err:
        raise ArtifactError(f"the mesh's model record is damaged ({err}); rebuild the mesh") from None
    if spec.digest() != entry.get("digest"):
        raise ArtifactError(f"the mesh's model {entry.get('name')} no longer has digest {entry.get('digest')} "
                            "(its model file format changed); rebuild the mesh")
    return spec


def check_mesh_model(model, meta: dict):
    """Refuse `model` (a ModelSpec the caller names) unless it is the mesh's (`mesh_model`): its
    transitions would be another robot's."""
    built = mesh_model(meta)
    if model.digest() != built.digest():
        raise UserError(f"model {model.name} ({model.digest()}) is not the mesh's model {built.name}: pass --model "
                        f"{built.name} or build a mesh for this model (fivelink mesh --model ...)")


def check_given(meta: dict, model=None, controllers=None):
    """Refuse a `model` (a ModelSpec) or `controllers` (a ControllerSet) a caller names on a mesh
    unless it is the mesh's own (`check_mesh_model`, `check_mesh_controllers`); what is not given
    is the mesh's."""
    if model is not None:
        check_mesh_model(model, meta)
    if controllers is not None:
        check_mesh_controllers(controllers, meta)


def mesh_controller_set(meta: dict | None):
    """The `control.sets.ControllerSet` a mesh was built with: its record's (`mesh_records`, read
    under the mesh's model), else the mesh model's own set (`control.sets.model_controllers`)."""
    from ...control.sets import ControllerSetError, model_controllers, parse_controller_set
    entry = (meta or {}).get("controller_set")
    if not entry:
        return model_controllers(mesh_model(meta))
    try:
        cset = parse_controller_set(entry["toml"], source=f"mesh controller set {entry.get('name')}",
                                    model=mesh_model(meta))
    except (KeyError, ControllerSetError) as err:
        raise ArtifactError(f"the mesh's controller-set record is damaged ({err}); rebuild the mesh") from None
    if cset.digest() != entry.get("digest"):
        raise ArtifactError(f"the mesh's controller set {entry.get('name')} no longer has digest {entry.get('digest')} "
                            "(its file format changed); rebuild the mesh")
    return cset


def check_mesh_controllers(controllers, meta: dict):
    """Refuse `controllers` (a ControllerSet the caller names) unless it is the mesh's set
    (`mesh_controller_set`; any file with the same controllers is): its ids would name other
    controllers than the mesh's transitions were stepped with."""
    from ...control.sets import is_model_set
    built = mesh_controller_set(meta)
    if controllers.digest() != built.digest():
        if is_model_set(built, mesh_model(meta)):
            mine = "the model's own controllers: drop --controllers (or pass --controllers paper)"
        else:
            from ...control.sets import SETS_DIR
            source = meta["controller_set"].get("source") or built.name
            shipped = Path(source).parent == SETS_DIR and Path(source).stem == built.name
            mine = (f"{built.name} ({built.digest()}): drop --controllers, or pass --controllers "
                    f"{built.name if shipped else source}")
        raise UserError(f"controller set {controllers.name} ({controllers.digest()}) is not the mesh's set, {mine}; "
                         "or build a mesh for this set (fivelink mesh --controllers ...)")


@functools.lru_cache(maxsize=1)
def _literal_digest() -> str:
    """The literal model's digest (its file read once per process)."""
    from ...model.spec import load_model
    return load_model().digest()
