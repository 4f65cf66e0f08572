"""Lives on Drake's compliant contact (`sim.contact.ContactWalker`): ``montecarlo --engine contact``.

The question is the rigid Monte Carlo's (`montecarlo.simulate_lives`): lives from a pre-impact
state, each step on a ramp of slope s_k (deg) drawn per step from `SlopeSampler` (continuous
N(µ, σ), or a mesh's columns, eq. 14), the controller chosen per step. Here each life is one
walk of the contact engine (no pin, no impact map; friction felt), one life after another in
this process (the engine walks a few steps per CPU second).

Pairing: life i draws from ``default_rng([seed, i])`` exactly as `simulate_lives` does — each
step its slope first, then the controller (`controller_chooser`) — so for the same seed a fixed
controller's life i walks the same slope sequence on both engines (common random numbers; a
policy's choices stay paired until the two engines' states part).

Every life runs to its failure or to ``max_steps`` (censored); `chain.lives.LifeTable` then
reports the sample mean, or with censored lives the exponential (constant hazard) maximum-
likelihood mean Σ lengths / failures, and names it. A life's length counts the failing step
(the chain's m = 1 + Q m). Failures carry the contact engine's names: ``stance_knee``,
``swing_knee``, ``hip``, ``torso_top``, ``timeout``, ``non_finite``, ``slip`` (the stance foot
slid more than ``[contact] slip_distance_m`` within a step) and ``integrator_error``. The
contact engine ends a step at any touchdown of the swing foot past the stance foot, so a
stumbling walker can take "steps" a few cm long before it falls: they count in the life (the
rigid engines count theirs too) and their number is reported (``short_steps``: completed steps
shorter than `SHORT_STEP_M`).

Checkpoint: with a `checkpoint` path every finished life is written to it (JSON, atomically);
a run given the same path and question resumes after the lives it holds, and since each life
has its own generator the result is the one an uninterrupted run gives. A checkpoint of another
question is refused in one line.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from ...errors import UserError
from ...model.terrain import Terrain, ramp
from ..chain.lives import LifeTable
from .life_progress import LifeProgress
from .sampling import SlopeSampler, controller_chooser


SHORT_STEP_M = 0.1  # m: a completed "step" shorter than this is a shuffle (the gaits' steps are 0.35-0.55 m), counted


class LifeSlopes(Terrain):
    """A life's ramps: step k's slope is the k-th draw of the life's generator from `slopes`,
    taken when the walker first asks for step k's ground (the steps come in order; asking again
    gives the same slope)."""

    name = "life slopes"

    def __init__(self, slopes: SlopeSampler, rng: np.random.Generator):
        self.slopes, self.rng, self.drawn = slopes, rng, []

    def ground_for_step(self, step, stance_foot):
        if step > len(self.drawn):
            raise RuntimeError(f"life slopes are drawn in step order: asked for step {step} after {len(self.drawn)}")
        if step == len(self.drawn):
            self.drawn.append(float(self.slopes.draw(self.rng, 1, step)[0]))
        return ramp(self.drawn[step], stance_foot)


def contact_life(walker, x0, slopes: SlopeSampler, choose, rng, max_steps: int, progress=None):
    """One life of `walker` (a `ContactWalker`, or the Drake diagram's `sim.walker.Walker`) from x0: (length including the failing step,
    censored, failure name or None, Σ work/(m g) of the completed steps in m, their Σ length in m,
    the number of completed steps shorter than `SHORT_STEP_M`)."""
    terrain = LifeSlopes(slopes, rng)

    def policy(x, ground, step):
        return choose(rng, x, ground.slope_deg)

    log = walker.walk(np.asarray(x0, float), int(max_steps), policy, terrain,
                      progress=None if progress is None else (lambda event: progress(1)))
    cause = log.failure
    if cause is not None and cause.startswith("integrator_error"):
        cause = "integrator_error"
    walked = [r.diagnostics for r in log.steps if math.isfinite(r.diagnostics.cost_of_transport)]
    work = float(sum(d.cost_of_transport * d.length for d in walked))
    short = sum(1 for r in log.steps if not r.diagnostics.length >= SHORT_STEP_M)
    return len(log.records), cause is None, cause, work, float(sum(d.length for d in walked)), short


def contact_lives(starts, lives: int, slopes: SlopeSampler, controller="1", *, ids=(1, 2), max_steps: int = 1_000_000,
                  seed: int = 0, model=None, controller_set=None, progress=False, checkpoint=None, gaps=None,
                  check_liftoff=False, walkers=None, engine: str = "contact") -> LifeTable:
    """`lives` lives of the contact engine of `model` (module docstring), as a `LifeTable`;
    engine="drake": the same lives on the reference Drake diagram (`sim.walker.Walker`, the
    model's failure set), as slowly.

    starts, lives, slopes, controller, ids, max_steps, seed, model, controller_set: as
    `montecarlo.simulate_lives` (a `montecarlo.life_job` dict fits; its ``walkers`` is unused and
    ``check_liftoff`` is physics here, not a check). gaps: refused (the footstep task is the
    rigid engines'). checkpoint: a path (module docstring). progress: a tqdm bar of steps when
    true (a string is its label)."""
    from ...engines import make_walker
    if gaps is not None:
        raise UserError(f"the {engine} engine's lives do not walk the footstep task's gaps: use --engine fast")
    lives, max_steps = int(lives), int(max_steps)
    starts = np.broadcast_to(np.asarray(starts, float), (lives, 10))
    choose = controller_chooser(controller, ids)
    walker = make_walker(engine, model=model, controllers=controller_set)
    store = _Checkpoint(checkpoint, _question(starts, lives, slopes, controller, max_steps, seed, walker, engine))
    bar, t0, steps = LifeProgress(lives, max_steps, progress), time.perf_counter(), 0
    for i in range(lives):
        resumed = i in store.lives
        if not resumed:
            store.add(i, contact_life(walker, starts[i], slopes, choose, np.random.default_rng([seed, i]), max_steps,
                                      progress=bar.update))
        length, censored = store.lives[i][:2]
        steps += length
        bar.update(length if resumed else int(not censored), [length])  # the failing step has no touchdown
    bar.close()
    rows = [store.lives[i] for i in range(lives)]
    causes = {}
    for r in rows:
        if r[2] is not None:
            causes[r[2]] = causes.get(r[2], 0) + 1
    table = LifeTable(np.array([r[0] for r in rows], np.int64), np.array([r[1] for r in rows], bool), causes,
                      time.perf_counter() - t0, steps, work_per_mg=float(sum(r[3] for r in rows)),
                      distance=float(sum(r[4] for r in rows)))
    table.short_steps = int(sum(r[5] for r in rows))  # reported by `montecarlo.run_question`
    return table


def _question(starts, lives, slopes, controller, max_steps, seed, walker, engine) -> dict:
    """What a checkpoint's lives depend on (a resumed run must ask the same)."""
    from dataclasses import asdict
    spec = controller if isinstance(controller, (str, int, np.integer)) else type(controller).__name__
    contact = getattr(walker, "contact", None)
    engine_key = {} if engine == "contact" else {"engine": engine}  # (contact checkpoints predate the key)
    return {**engine_key, "controller": str(spec), "slopes": [slopes.mu, slopes.sigma, list(slopes.columns or []), slopes.stretch],
            "seed": int(seed), "max_steps": max_steps, "model": walker.model.digest(),
            "contact": None if contact is None else asdict(contact), "controllers": sorted(str(c) for c in walker.controllers),
            "starts": np.round(starts[: min(lives, 1)], 12).tolist()}


class _Checkpoint:
    """{life: (length, censored, cause, work, distance, short steps)}, kept in a JSON file when a path is given."""

    def __init__(self, path, question: dict):
        self.path, self.question, self.lives = (Path(path) if path else None), question, {}
        if self.path is None or not self.path.exists():
            return
        try:
            data = json.loads(self.path.read_text())
            same = data["question"] == json.loads(json.dumps(question))
            lives = {int(k): tuple(v) for k, v in data["lives"].items()}
        except (ValueError, KeyError, TypeError, AttributeError):
            raise UserError(f"checkpoint {self.path} is corrupt (not a contact-lives checkpoint): delete it") from None
        if not same:
            raise UserError(f"checkpoint {self.path} holds the lives of another question: delete it or give another path")
        self.lives = lives

    def add(self, i: int, life: tuple):
        self.lives[i] = life
        if self.path is None:
            return
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(json.dumps({"question": self.question, "lives": {str(k): list(v) for k, v in self.lives.items()}}))
        tmp.replace(self.path)
