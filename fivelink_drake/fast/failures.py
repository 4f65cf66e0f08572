"""A model's failure set applied to completed steps of the compiled map, and the failure codes.

The step map (`fast.step`) ends a step at touchdown or at one of its own failures (codes 1–7 of
`fast.step.FAILURE_NAMES`: a knee, the hip or the torso top on the ground, the 3 s timeout,
non-finite, invalid input). The optional failures of a model file's ``[failures]``
(`model.spec.FailureSet`) and the unilateral-contact checks are read off the step's
diagnostics afterwards, here, by the map itself (`fast.stepmap.FastStepMap.apply_failures`,
which every user of the compiled map goes through: the mesh and Monte Carlo, `fast.walker.FastWalker`,
`engines.step_rows`), with the Drake walker's names (`sim.walker.WalkerOptions`):

* ``timeout``: the step took longer than ``timeout_s`` (only when timeout_s < the map's own
  limit, `model.spec.MAX_STEP_TIME_S`);
* ``scuff``: the swing foot reached deeper than ``scuff_tolerance_m`` below the ground before
  touchdown was armed (`StepDiagnostics.scuff_depth`, m);
* ``impact_slip``: the impulse of the impact that started the step needs |Ft/Fn| > µs (Table
  I's µs = 0.7 of Saglam & Byl 2013; Fn ≤ 0 counts as |Ft/Fn| = ∞);
* ``slip``: the stance foot needs |Ft/Fn| > µs at some sample of the swing (Fn ≤ 0 as ∞);
* ``stance_liftoff`` (liftoff): the stance foot's normal force reached Fn ≤ 0 N during the swing;
* ``no_liftoff`` (liftoff): the trailing foot's velocity along the ground normal after the
  starting impact is ≤ 0 m/s (Westervelt et al., ch. 3).

A step that breaks several rules gets the last of that list it breaks (lift-off wins, timeout
loses); a diagnostic that is NaN breaks its rule. The names are `records.FAILURE_NAMES`, one
table, the map's own codes first and these appended, so a stored code keeps its meaning.
"""
from __future__ import annotations

import numpy as np

from ..model.spec import MAX_STEP_TIME_S
from ..records import CONTACT_FAILURES, FAILURE_CODES, FAILURE_NAMES, MODEL_FAILURES  # noqa: F401 - re-exported

# The per-row arrays `apply_failure_set` reads (SI units, as `records.StepDiagnostics`).
RULE_FIELDS = ("codes", "duration", "max_friction_ratio", "min_normal_force", "impulse_ratio",
               "liftoff_velocity", "scuff_depth")


def failure_names() -> list:
    """Every failure code's name (`records.FAILURE_NAMES`): the step map's 0–7, then
    `CONTACT_FAILURES`, `MODEL_FAILURES`."""
    return list(FAILURE_NAMES)


def failure_codes() -> dict:
    """{name: code} of `failure_names()`."""
    return dict(FAILURE_CODES)


def has_rules(failures, liftoff: bool) -> bool:
    """Whether `apply_failure_set(.., failures, liftoff, ..)` can change a code."""
    return bool(liftoff) or (failures is not None and not failures.is_default_but_liftoff)


def apply_failure_set(out: dict, failures, liftoff: bool, mu_s) -> np.ndarray:
    """The codes of a batch (`RULE_FIELDS` arrays; any mapping, e.g. ``vars(BatchResult)``) with
    the optional failures applied to the steps the map completed: timeout (duration > timeout_s),
    scuff (swing foot deeper than the tolerance before arming), impact_slip (impulse ratio > µs),
    slip (max |Ft/Fn| > µs), lift-off. A step that fails several ways gets the last of that list
    it breaks (lift-off wins)."""
    names = failure_names()
    codes = np.asarray(out["codes"]).copy()
    ok = codes == 0
    rules = []
    if failures is not None:
        rules += [(out["duration"] > failures.timeout_s, "timeout")] if failures.timeout_s < MAX_STEP_TIME_S else []
        rules += [(~(out["scuff_depth"] <= failures.scuff_tolerance_m), "scuff")] if failures.scuff else []
        rules += [(~(out["impulse_ratio"] <= mu_s), "impact_slip")] if failures.impact_friction else []
        rules += [(~(out["max_friction_ratio"] <= mu_s), "slip")] if failures.friction else []
    if liftoff:
        rules += [(~(out["min_normal_force"] > 0), "stance_liftoff"), (~(out["liftoff_velocity"] > 0), "no_liftoff")]
    for bad, name in rules:
        codes[ok & bad] = names.index(name)
    if failures is not None and failures.timeout_s < MAX_STEP_TIME_S:  # a knee, hip or torso failure after timeout_s came too late
        codes[~ok & (np.asarray(out["duration"]) > failures.timeout_s)] = names.index("timeout")
    return codes
