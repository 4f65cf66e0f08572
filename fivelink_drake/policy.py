"""Controller-choice hooks for walks: called at every impact as ``policy(x_pre, ground, step)``
with the pre-impact state, the coming step's `Ground` and the step index; return a controller id.

`make_policy` builds one from an id, ``"random"``, such a callable, or a `Chooser`: the
interface of the analysis policies (`analysis.questions.policies.Policy` derives from it), so that both
walkers walk with the same policy objects as the chain and the Monte Carlo.
"""
from __future__ import annotations

import numpy as np

from .checks import check_seed
from .control.sets import controller_id

CHOOSER_STREAM = 1  # third word of a chooser's per-step seed: its draws are not the terrain's


class Chooser:
    """A controller choice that sees the coming step's slope: ``chooser(rng, x_pre, slope_deg)
    -> controller id``, given a generator for its own randomness (e.g. the noise of a slope
    estimate), the pre-impact state that starts the step (rad, rad/s) and the step's true
    slope (deg). In a walk (`make_policy`) step k's call gets ``chooser_rng(seed, k)`` and the
    slope of the step's ground (``Ground.slope_deg``: the ramp's slope, or for a height field the
    local slope under the stance foot), so a walk's choices depend only on (seed, k, state, slope)."""

    def __call__(self, rng, x_pre, slope_deg) -> int:
        raise NotImplementedError


def chooser_rng(seed: int, step: int) -> np.random.Generator:
    """The generator of a `Chooser` at step `step` of a walk seeded `seed`: ``default_rng([seed,
    step, CHOOSER_STREAM])``, independent of `model.terrain.RandomSlopes`' ``[seed, step]``."""
    return np.random.default_rng([seed, step, CHOOSER_STREAM])


def checked_choice(cid, ids):
    """`cid` (a numpy integer as an int) if it is one of `ids`, else the one-line error a
    policy's bad answer gets."""
    if isinstance(cid, bool) or cid not in ids:
        raise ValueError(f"policy returned unknown controller {cid!r}: choose one of {sorted(ids)}")
    return int(cid) if isinstance(cid, np.integer) else cid


def make_policy(spec, controllers, seed: int = 0):
    """A policy from an id (fixed controller), ``"random"`` (uniform per step from
    `chooser_rng` ``(seed, step)``, the choosers' stream, not the terrain's), a `Chooser` (see
    there), or a callable ``(x_pre, ground, step) -> id`` (checked at each call)."""
    ids = sorted(controllers)
    seed = check_seed(seed)
    if isinstance(spec, Chooser):
        return lambda x, ground, step: checked_choice(spec(chooser_rng(seed, step), x, ground.slope_deg), ids)
    if callable(spec):
        return lambda x, ground, step: checked_choice(spec(x, ground, step), ids)
    if isinstance(spec, str) and spec == "random":
        return lambda x, ground, step: ids[int(chooser_rng(seed, step).integers(len(ids)))]
    spec = controller_id(spec, controllers)  # an id, "2" or a name (e.g. "c2"); else the choices
    return lambda x, ground, step: spec
