"""The compiled step map (numba). See `fast.kernels` for the modules and `fast.stepmap` for the API.

numba's on-disk cache (cache=True) keys each compiled function by its own source file only,
so a function that calls into another module of this package would keep a stale copy of its
callee after that module changes. `_drop_stale_cache` (run on import, before any kernel module
is loaded) therefore keys the whole package's cache by a digest of all its sources: when the
digest differs from the one stamped in the cache folder, that folder's files of this package
are removed and numba recompiles. In the common case (numba's in-tree folder, no
NUMBA_CACHE_DIR) a current stamp is recognised without importing numba, which costs ~0.25 s of
every command that only needs this package's constants (e.g. `analysis.mesh.build.model_hash`).
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_STAMP = "fivelink_fast.sources.sha256"


def _cache_dir() -> Path | None:
    """The folder numba caches this package's functions in (as numba chooses it), or None."""
    try:
        from numba.core.caching import CacheImpl
        src = str(_HERE / "step.py")
        for cls in CacheImpl._locator_classes:
            loc = cls.from_function(_drop_stale_cache, src)
            if loc is not None:
                return Path(loc.get_cache_path())
    except Exception:  # noqa: BLE001 - numba internals moved: fall back to the in-tree folder
        pass
    return _HERE / "__pycache__"


def _in_tree_stamp_current(digest: str) -> bool:
    """Whether numba would cache in the in-tree folder (its first locator: no NUMBA_CACHE_DIR,
    the folder writable) and that folder's stamp is `digest` — checked without importing numba."""
    folder = _HERE / "__pycache__"
    stamp = folder / _STAMP
    try:
        return (not os.environ.get("NUMBA_CACHE_DIR") and os.access(folder, os.W_OK)
                and stamp.read_text() == digest)
    except OSError:
        return False


def _drop_stale_cache() -> None:
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sorted(_HERE.glob("*.py")))).hexdigest()
    if _in_tree_stamp_current(digest):
        return
    folder = _cache_dir()
    if folder is None:
        return
    stamp = folder / _STAMP
    try:
        if stamp.exists() and stamp.read_text() == digest:
            return
        modules = {p.stem for p in _HERE.glob("*.py")}
        for f in list(folder.glob("*.nb[ic]")):
            if f.name.split(".", 1)[0] in modules:
                f.unlink(missing_ok=True)
        folder.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only cache folder: numba will not write there either
        pass


_drop_stale_cache()
