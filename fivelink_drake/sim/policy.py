"""Controller-choice hooks for walks: called at every impact as ``policy(x_pre, ground, step)``
with the pre-impact state, the coming step's `Ground` and the step index; return a controller id.
"""
from __future__ import annotations

import numpy as np

from ..checks import check_seed


def checked_choice(cid, ids):
    """`cid` if it is one of `ids`, else the one-line error a policy's bad answer gets."""
    if isinstance(cid, bool) or cid not in ids:
        raise ValueError(f"policy returned unknown controller {cid!r}: choose one of {sorted(ids)}")
    return cid


def make_policy(spec, controllers, seed: int = 0):
    """A policy from an id (fixed controller), ``"random"`` (uniform per step from
    ``default_rng([seed, step])``), or a callable (checked at each call)."""
    ids = sorted(controllers)
    seed = check_seed(seed)
    if callable(spec):
        return lambda x, ground, step: checked_choice(spec(x, ground, step), ids)
    if isinstance(spec, str) and spec == "random":
        return lambda x, ground, step: ids[int(np.random.default_rng([seed, step]).integers(len(ids)))]
    if isinstance(spec, str) and spec.strip().isdigit():
        spec = int(spec)
    if isinstance(spec, bool) or spec not in controllers:
        raise ValueError(f"unknown controller {spec!r}: choose one of {ids} or 'random'")
    return lambda x, ground, step: spec
