"""The physical limits as a model (models/limits.toml, `--model limits`) on both engines, and
per-controller gains in controller-set files (`control.sets`) on both engines."""
import math

import numpy as np
import pytest

from fivelink_drake.analysis.mesh.executors import settled_nominal
from fivelink_drake.engines import make_walker
from fivelink_drake.model.spec import FailureSet, load_model, patched

DEG = np.pi / 180
NO_FAILURES = {"failures.friction": False, "failures.impact_friction": False, "failures.scuff": False,
               "failures.liftoff": False}


@pytest.fixture(scope="module")
def limits():
    return load_model("limits")


@pytest.fixture(scope="module")
def nominal():
    return {c: settled_nominal(c) for c in (1, 2)}


def _agree(a, b, dq_deg=2e-3, dqd_deg=2e-2):
    d = (a.x_end - b.x_end) / DEG
    assert np.abs(d[:5]).max() < dq_deg and np.abs(d[5:]).max() < dqd_deg, d


# --- A: the limits model ---------------------------------------------------------------------------
def test_limits_model_is_the_literal_table_i_with_the_limits(limits):
    literal = load_model("literal")
    assert limits.table_i == literal.table_i and limits.com_from == literal.com_from
    assert limits.gains() == literal.gains() and limits.table_iii == literal.table_iii
    assert limits.torque_limit == 100.0 and limits.mu_s == 0.7
    assert limits.failures == FailureSet(friction=True, impact_friction=True, scuff=True, scuff_tolerance_m=0.0,
                                         liftoff=True)
    assert limits.digest() != literal.digest()


def test_both_engines_carry_the_limit(limits):
    from fivelink_drake.fast.control_law import CP_TLIM
    fast, drake = make_walker("fast", model=limits), make_walker("drake", model=limits)
    assert np.all(fast.fast.CP[:, CP_TLIM] == 100.0)
    assert all(p.torque_limit == 100.0 for p in drake.controller.controllers.values())
    x = np.array([3.7, 4.7, 0.0, 0.0, -1.05, -2.3, 0.0, 0.0, 0.0, 0.0])
    ctx = drake.controller.CreateDefaultContext()
    drake.controller.state_port.FixValue(ctx, x)
    drake.controller.mode_port.FixValue(ctx, [1, 0])
    u = drake.controller.GetOutputPort("torque").Eval(ctx)
    assert np.abs(u).max() == 100.0  # the unclipped law asks for more here


@pytest.mark.parametrize("controller", [1, 2])
def test_engines_agree_on_a_saturating_step(limits, nominal, controller):
    """At 100 N m the paper's nominal steps saturate: controller 1 completes its step, controller 2
    falls on its swing knee; both engines alike, every actuator peaking at the limit."""
    from fivelink_drake.sim.walker import WalkerOptions
    free = patched(limits, NO_FAILURES, "limits_no_failures")
    a = make_walker("fast", model=free).step(nominal[controller], controller, 0.0)
    b = make_walker("drake", model=free, options=WalkerOptions(accuracy=1e-6)).step(nominal[controller], controller, 0.0)
    assert a.failure == b.failure == (None if controller == 1 else "swing_knee")
    for r in (a, b):
        assert r.diagnostics.peak_torque.max() == 100.0 and np.all(r.diagnostics.peak_torque <= 100.0)
    assert np.allclose(a.diagnostics.peak_torque, b.diagnostics.peak_torque, rtol=0.02)
    # the compiled map's saturated re-run (RK4 at 5e-4 s on a closed loop whose clipped torque has
    # kinks) is the looser one: on controller 1's step 0.16 deg/s off DOP853 at 1e-12, the Drake
    # walker at 1e-6 within 2e-4 deg/s of it (measured); so 5e-3 deg and 0.25 deg/s here
    _agree(a, b, dq_deg=5e-3, dqd_deg=0.25)


@pytest.mark.parametrize("changes, controller, name", [
    ({"failures.friction": True, "control.torque_limit": math.inf}, 1, "slip"),      # |Ft/Fn| 2.79
    ({"failures.friction": True, "control.torque_limit": math.inf}, 2, "slip"),      # 2.36
    ({"failures.scuff": True, "control.torque_limit": math.inf}, 1, "scuff"),        # 2.1 cm deep
    ({"failures.liftoff": True}, 1, "stance_liftoff"),                              # 100 N m: Fn < 0
    ({"failures.impact_friction": True, "table_i.mu_s": 0.5}, 1, "impact_slip"),    # impulse 0.61 > 0.5
])
def test_each_failure_of_the_model_is_honoured_by_both_engines(limits, nominal, changes, controller, name):
    model = patched(limits, {**NO_FAILURES, **changes}, "one_failure")
    for engine in ("fast", "drake"):
        r = make_walker(engine, model=model).step(nominal[controller], controller, 0.0)
        assert r.failure == name, (engine, r.failure)
    control = patched(limits, {**NO_FAILURES, "control.torque_limit": math.inf}, "none")
    assert make_walker("fast", model=control).step(nominal[controller], controller, 0.0).failure is None


def test_the_paper_controllers_fail_their_nominal_step_under_the_limits(limits, nominal):
    for engine in ("fast", "drake"):
        w = make_walker(engine, model=limits)
        for c in (1, 2):
            assert w.step(nominal[c], c, 0.0).failure is not None
