"""Level-ground gaits of a controller set: which controllers walk, and their nominal step.

Each controller of a `control.sets.ControllerSet` is settled on level ground from its
reference guess with the compiled map (`nominal.settle`, as every nominal state is) until
successive pre-impact states agree to `SETTLE_TOL`, for at most `SETTLE_STEPS` steps (100:
more than `nominal_state`'s 15, so a controller that falls later, or drifts, shows it; the
paper's controller 2 needs 28); one more step from the settled state gives its nominal step length (m,
stance foot to swing foot at touchdown) and time (s). A controller that falls has no
level-ground gait: `check_level_gaits` refuses the set with one line naming it and how it fell
(``controller file F: c7: no level-ground gait: falls at step 3 (swing_knee)``), and
`settle_family` drops it from a generated family, reporting that line. The model's failure set
applies while settling, as to every step of the compiled map (`FastStepMap.apply_failures`).

Sits above `fast` and `sim` (the engines' layer): `control.sets` reads files without a step map.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .control.sets import ControllerSet, ControllerSetError, load_controller_set

SETTLE_STEPS = 100
SETTLE_TOL = 1e-6   # rad, rad/s (max norm between successive pre-impact states), as `nominal_state`'s


@dataclasses.dataclass(frozen=True)
class Gait:
    """A controller's level-ground gait: x the settled pre-impact state (rad, rad/s), step_length
    (m) and step_time (s) of one step from it, settle_steps taken, converged within SETTLE_TOL
    (False: it walked SETTLE_STEPS steps without settling to a fixed point, e.g. a 2-cycle)."""

    name: str
    cid: int
    x: np.ndarray
    step_length: float
    step_time: float
    settle_steps: int
    converged: bool


def step_map(cset: ControllerSet, model):
    """A `FastStepMap` of the set's controllers (ids 1..K) on `model` (a `model.spec.ModelSpec`)."""
    from .fast.stepmap import FastStepMap
    return FastStepMap(controllers=cset.by_id(), model=model)


def level_gaits(cset: ControllerSet, fast, require_converged: bool = False):
    """({name: Gait} of the controllers that walk, {name: one-line reason} of those that do not)
    on `fast`, the set's step map under its model (`step_map`). require_converged: also refuse a
    controller that does not settle to a fixed point within SETTLE_STEPS steps (what a generated
    family asks: a step length and time of its own)."""
    from .nominal import settle
    gaits, refused = {}, {}
    for cid, name in enumerate(cset.names, start=1):
        s = settle(cid, fast.step, cset.by_id(), SETTLE_STEPS, SETTLE_TOL)
        if s.failure:
            refused[name] = f"{name}: no level-ground gait: falls at step {s.steps} ({s.failure})"
            continue
        if require_converged and not s.converged:
            refused[name] = (f"{name}: no level-ground gait: not settled after {s.steps} steps "
                             f"(successive states differ by {s.residual:.1e})")
            continue
        rec = fast.step(s.x, cid, 0.0)
        if rec.failure:
            refused[name] = f"{name}: no level-ground gait: falls at step {s.steps + 1} ({rec.failure})"
            continue
        gaits[name] = Gait(name, cid, s.x, rec.diagnostics.length, rec.diagnostics.duration, s.steps, s.converged)
    return gaits, refused


def check_level_gaits(cset: ControllerSet, model) -> dict:
    """{name: Gait} of every controller, or ControllerSetError naming the first that cannot walk."""
    gaits, refused = level_gaits(cset, step_map(cset, model))
    if refused:
        more = f" (and {len(refused) - 1} more: {', '.join(list(refused)[1:])})" if len(refused) > 1 else ""
        raise ControllerSetError(f"controller file {cset.source or cset.name}: {next(iter(refused.values()))}{more}")
    return gaits


def load_walking_set(name_or_path, model):
    """(ControllerSet, {name: Gait}): `load_controller_set` then `check_level_gaits`; every
    problem a ControllerSetError of one line (what `--controllers FILE` should call)."""
    cset = load_controller_set(name_or_path, model=model)
    return cset, check_level_gaits(cset, model)


def settle_family(cset: ControllerSet, model, require_converged: bool = True):
    """(the family without the controllers that cannot walk, {name: Gait}, [one line per dropped
    controller]); ControllerSetError if none walks."""
    gaits, refused = level_gaits(cset, step_map(cset, model), require_converged=require_converged)
    if not gaits:
        raise ControllerSetError(f"controller set {cset.name}: no candidate walks on level ground "
                                 f"({len(refused)} tried; first: {next(iter(refused.values()), '-')})")
    kept = cset.subset([n for n in cset.names if n in gaits])
    return kept, {n: dataclasses.replace(g, cid=kept.id_of(n)) for n, g in gaits.items()}, list(refused.values())
