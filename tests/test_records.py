"""The step record is defined once (`records.StepDiagnostics`) and every batch and table derives
from it; failure names come from one table; the step map applies its model's failure set."""
import dataclasses

import numpy as np

from fivelink_drake.records import (DIAG_FIELDS, DIAG_INDEX, DIAG_NAMES, FAILURE_CODES, FAILURE_NAMES, NDIAG, BatchResult,
                                    StepDiagnostics, StepRecord)


def _diag_vector(i):
    return np.arange(NDIAG, dtype=float) + 100 * i


def test_a_batch_has_the_diagnostics_fields_and_every_failure_name():
    names = [f.name for f in dataclasses.fields(BatchResult)]
    assert names == ["x_next", "x_end", "codes", *DIAG_FIELDS, "rhs_evals", "controllers", "slopes_deg"]
    assert DIAG_FIELDS == tuple(f.name for f in dataclasses.fields(StepDiagnostics))
    n = len(FAILURE_NAMES)
    diag = np.stack([_diag_vector(i) for i in range(n)])
    r = BatchResult.from_vectors(np.zeros((n, 10)), np.zeros((n, 10)), np.arange(n), diag, np.zeros(n),
                                 np.ones(n, int), np.zeros(n))
    assert r.failure_names == list(FAILURE_NAMES) and r.failure_names[-1] == "scuff"  # codes past the map's 0-7
    d, e = r.diagnostics(2), StepDiagnostics.from_vector(diag[2])
    assert all(np.array_equal(getattr(d, f), getattr(e, f)) for f in DIAG_FIELDS)
    flat = np.concatenate([np.atleast_1d(getattr(d, f)) for f in DIAG_FIELDS])
    assert np.array_equal(flat, diag[2]) and len(DIAG_NAMES) == NDIAG


def test_records_of_either_engine_fill_a_batch_by_failure_name():
    from fivelink_drake.engines import batch_from_records
    X = np.zeros((4, 10))

    def record(failure):
        d = StepDiagnostics.from_vector(_diag_vector(1))
        return StepRecord(0, 1, 0.0, None if failure else np.ones(10), failure, np.full(10, 2.0), 0.5, (0.0, 0.0), d)
    r = batch_from_records([record(None), record("slip"), record("integrator_error: step size"), None], X,
                           np.ones(4, int), np.zeros(4))
    assert r.codes.tolist() == [0, FAILURE_CODES["slip"], FAILURE_CODES["non_finite"], FAILURE_CODES["invalid_state"]]
    assert np.array_equal(r.x_next[0], np.ones(10)) and np.isnan(r.x_next[1:]).all()
    assert np.array_equal(r.diagnostics(1).peak_torque, _diag_vector(1)[2:6]) and np.isnan(r.duration[3])


def test_the_step_map_applies_its_models_failure_set():
    """`FastStepMap.apply_failures` on a hand-made batch: with the model's friction rule a row
    needing |Ft/Fn| = 0.9 > µs = 0.7 slips (x_next NaN), one at 0.5 does not; lift-off checks
    only when asked for (or by the failure set)."""
    from fivelink_drake.fast.stepmap import FastStepMap
    from fivelink_drake.model.spec import load_model
    spec = load_model("friction_fails")
    fast = FastStepMap(model=spec)

    def batch():
        diag = np.stack([_diag_vector(0)] * 3)
        diag[:, DIAG_INDEX["max_friction_ratio"]] = [0.5, 0.9, 0.5]
        diag[:, DIAG_INDEX["duration"]] = 0.6
        diag[2, DIAG_INDEX["min_normal_force"]] = -1.0  # the stance foot pulled
        return BatchResult.from_vectors(np.ones((3, 10)), np.ones((3, 10)), np.zeros(3, int), diag, np.zeros(3),
                                        np.ones(3, int), np.zeros(3))
    r = fast.apply_failures(batch())
    assert r.failure_names == ["ok", "slip", "ok"]
    assert np.isnan(r.x_next[1]).all() and np.isfinite(r.x_next[0]).all()
    assert fast.apply_failures(batch(), check_liftoff=True).failure_names[2] == "stance_liftoff"
