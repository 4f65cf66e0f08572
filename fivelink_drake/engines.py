"""The engines behind one API.

``make_walker("drake")`` is the reference Drake diagram (`sim.walker.Walker`: the visual path
and the source of playback); ``make_walker("fast")`` is the compiled engine
(`fast.walker.FastWalker`); ``make_walker("contact")`` is Drake's compliant contact with no
impact map (`sim.contact.ContactWalker`: the rigid-impact idealization tested). All offer
``step(x_pre, controller, slope_deg) -> StepRecord`` and
``walk(x0, steps, controller_or_policy, terrain, seed, progress) -> WalkLog``.
`step_rows` runs a batch of rows on either engine and returns a `records.BatchResult`.

Both take ``model=``: a model file's name, path or `model.spec.ModelSpec` (None: the literal
model, models/literal.toml), whose plant, controllers and failure set
(`model.spec.FailureSet`) both engines then use; the failure codes of a model's optional
failures (slip, impact_slip, scuff, no_liftoff, stance_liftoff) follow the step map's
(`records.FAILURE_NAMES`).
"""
from __future__ import annotations

import numpy as np

from .errors import UserError

ENGINES = ("drake", "fast", "contact")


def make_walker(engine: str = "drake", model=None, **kwargs):
    """`sim.walker.Walker` ("drake"), `fast.walker.FastWalker` ("fast") or
    `sim.contact.ContactWalker` ("contact") of `model` (a `model.spec.ModelSpec`, a model file's
    name or path; None: the literal model); kwargs go to the walker, ``controllers`` a
    `control.sets.ControllerSet` or {id: ControllerParams} (module docstring)."""
    from .model.spec import load_model
    kwargs["model"] = load_model(model)
    if engine == "drake":
        from .sim.walker import Walker
        return Walker(**kwargs)
    if engine == "fast":
        from .fast.walker import FastWalker
        return FastWalker(**kwargs)
    if engine == "contact":
        from .sim.contact import ContactWalker
        return ContactWalker(**kwargs)
    raise UserError(f"unknown engine {engine!r}: choose one of {ENGINES}")


def step_rows(engine: str, X, controllers, slopes_deg, progress=None, model=None, controller_set=None):
    """One step per row on the chosen engine: a `records.BatchResult` (drake and contact rows run one
    by one; the contact engine feels the model's friction and contact keys instead of checking a
    failure set).

    model: as `make_walker`'s; its failure set is applied on both engines (the compiled map's
    rows by `FastStepMap.apply_failures`; the Drake walker's by its feasibility options,
    `sim.walker.options_for_model`). controller_set: the `ControllerSet` whose ids the rows'
    controllers are (None: the model's own controllers)."""
    from .fast.stepmap import FastStepMap
    fast = FastStepMap(controller_set, model=model)
    if engine == "fast":
        return fast.step_batch(X, controllers, slopes_deg)
    X, _, s, c = fast.validate(X, controllers, slopes_deg)  # same checks before any work
    walker = make_walker(engine, model=fast.model, controllers=fast.controllers)
    records = []
    for x, cid, slope in zip(X, c, s):
        records.append(walker.step(x, int(cid), float(slope)) if np.all(np.isfinite(x)) else None)
        if progress is not None:
            progress(1)
    return batch_from_records(records, X, c, s)


def batch_from_records(records, X, controllers, slopes_deg):
    """A `records.BatchResult` from Drake `StepRecord`s (None = a non-finite input row); a failure
    name gets its code of `records.FAILURE_NAMES` (integrator errors: non_finite's)."""
    from .records import FAILURE_CODES, BatchResult
    out = BatchResult.unknown(X, controllers, slopes_deg)
    for i, rec in enumerate(records):
        if rec is None:
            out.codes[i] = FAILURE_CODES["invalid_state"]
        else:
            out.set_row(i, rec)
    return out
