"""A design's checkpoint: one pickle rewritten atomically after every generation.

It holds the `cma.CMAEvolutionStrategy` (pickled whole), numpy's global generator state (which
`cma` samples from), the generation count, the history and the best candidate so far, and the
design's configuration, which a resume must match. Written to ``PATH.tmp`` then renamed, so a
kill -9 at any moment leaves the previous generation's checkpoint or the new one, never half.
"""
from __future__ import annotations

import os
import pickle
from pathlib import Path

FORMAT = 1
IGNORED = ("generations",)  # settings a resume may change (a checkpoint of an older version recorded them)


class CheckpointError(ValueError):
    """A checkpoint that cannot be read or is another design's; one line."""


def save(path, state: dict):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        pickle.dump({"format": FORMAT, **state}, fh, protocol=pickle.HIGHEST_PROTOCOL)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def load(path, config: dict) -> dict:
    """The state at `path`; CheckpointError if unreadable or its configuration is not `config`."""
    try:
        with open(path, "rb") as fh:
            state = pickle.load(fh)
    except FileNotFoundError:
        raise CheckpointError(f"--resume: no checkpoint {path}") from None
    except Exception as err:  # a truncated or foreign file
        raise CheckpointError(f"checkpoint {path}: cannot be read ({type(err).__name__}: {err})") from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path}: not a design checkpoint (format {FORMAT})")
    stored = {k: v for k, v in (state.get("config") or {}).items() if k in config or k not in IGNORED}
    if stored != config:
        diff = sorted(k for k in set(config) | set(stored) if config.get(k) != stored.get(k))
        raise CheckpointError(f"checkpoint {path}: made by another design (differs in {', '.join(diff)})")
    return state
