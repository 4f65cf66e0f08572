"""Both engines behind one API.

``make_walker("drake")`` is the reference Drake diagram (`sim.walker.Walker`: the visual path
and the source of playback); ``make_walker("fast")`` is the compiled engine
(`fast.walker.FastWalker`). Both offer ``step(x_pre, controller, slope_deg) -> StepRecord`` and
``walk(x0, steps, controller_or_policy, terrain, seed, progress) -> WalkLog``.
`step_rows` runs a batch of rows on either engine and returns a `fast.stepmap.BatchResult`.
"""
from __future__ import annotations

import numpy as np

ENGINES = ("drake", "fast")


def make_walker(engine: str = "drake", **kwargs):
    if engine == "drake":
        from .sim.walker import Walker
        return Walker(**kwargs)
    if engine == "fast":
        from .fast.walker import FastWalker
        return FastWalker(**kwargs)
    raise ValueError(f"unknown engine {engine!r}: choose one of {ENGINES}")


def step_rows(engine: str, X, controllers, slopes_deg, progress=None):
    """One step per row on the chosen engine: a `BatchResult` (drake rows run one by one)."""
    from .fast.stepmap import FastStepMap
    if engine == "fast":
        return FastStepMap().step_batch(X, controllers, slopes_deg)
    fast = FastStepMap()
    X, _, s, c = fast.validate(X, controllers, slopes_deg)  # same checks before any work
    walker = make_walker(engine)
    records = []
    for x, cid, slope in zip(X, c, s):
        records.append(walker.step(x, int(cid), float(slope)) if np.all(np.isfinite(x)) else None)
        if progress is not None:
            progress(1)
    return batch_from_records(records, X, c, s)


def batch_from_records(records, X, controllers, slopes_deg):
    """A `BatchResult` from Drake `StepRecord`s (None = a non-finite input row)."""
    from .fast.stepmap import FAILURE_CODES, BatchResult
    n = len(records)
    nan = np.full(n, np.nan)
    out = BatchResult(x_next=np.full((n, 10), np.nan), x_end=np.array(X, float), codes=np.zeros(n, np.int64),
                      duration=nan.copy(), length=nan.copy(), peak_torque=np.full((n, 4), np.nan),
                      max_friction_ratio=nan.copy(), min_normal_force=nan.copy(), impulse_ratio=nan.copy(),
                      liftoff_velocity=nan.copy(), scuff_depth=nan.copy(), rhs_evals=nan.copy(),
                      controllers=np.asarray(controllers), slopes_deg=np.asarray(slopes_deg, float))
    for i, rec in enumerate(records):
        if rec is None:
            out.codes[i] = FAILURE_CODES["invalid_state"]
            continue
        name = rec.failure.split(":")[0] if rec.failure else "ok"
        out.codes[i] = FAILURE_CODES.get(name, FAILURE_CODES["non_finite"])
        out.x_end[i] = rec.x_end
        if rec.x_pre is not None:
            out.x_next[i] = rec.x_pre
        d = rec.diagnostics
        for f in ("duration", "length", "max_friction_ratio", "min_normal_force", "impulse_ratio",
                  "liftoff_velocity", "scuff_depth"):
            getattr(out, f)[i] = getattr(d, f)
        out.peak_torque[i] = d.peak_torque
    return out
