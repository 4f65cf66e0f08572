"""Walks in the Drake diagram: the paper's gaits on the eq. 11 terrain, failures, bad input."""
import numpy as np
import pytest

from conftest import DEG
from fivelink_drake.control.params import CONTROLLERS
from fivelink_drake.model.terrain import Ramps, SineTerrain
from fivelink_drake.nominal import reference_guess
from fivelink_drake.sim.walker import Walker, WalkerOptions

# Fig. 4's ranges (deg, deg/s); controlled rates "near zero" taken as within 20 deg/s.
Q1_NEAR = {1: 212.0, 2: 200.0}


@pytest.fixture(scope="module")
def fast_walker():
    return Walker(options=WalkerOptions(accuracy=1e-3))


@pytest.mark.parametrize("controller", [1, 2, "random"])
def test_walks_50_steps_on_sine_terrain(fast_walker, controller):
    start = 1 if controller == "random" else controller
    log = fast_walker.walk(reference_guess(CONTROLLERS[start]), 50, controller, SineTerrain(), seed=3)
    assert log.failure is None and len(log.steps) == 50
    x = log.pre_impact_states()[5:] / DEG  # after the start-up transient
    assert np.all((x[:, 0] > 195) & (x[:, 0] < 215))
    assert np.all((x[:, 5] > -150) & (x[:, 5] < -90))
    assert np.all(np.abs(x[:, 2:4]) < 2.0)
    assert np.all(np.abs(x[:, 6:]) < 20.0)
    used = {r.controller for r in log.records}
    if controller == "random":
        assert used == {1, 2}
    else:
        assert used == {controller}
        assert abs(np.median(x[:, 0]) - Q1_NEAR[controller]) < 4.0


def test_scuff_is_recorded_not_an_impact(fast_walker):
    log = fast_walker.walk(reference_guess(CONTROLLERS[1]), 3, 1)
    depths = [r.diagnostics.scuff_depth for r in log.steps]
    assert all(0.01 < d < 0.04 for d in depths)  # about 2 cm, and the steps were full steps
    assert all(r.diagnostics.length > 0.5 for r in log.steps)
    d = log.steps[-1].diagnostics
    assert d.max_friction_ratio > 2 and d.impulse_ratio > 0 and d.liftoff_velocity > 0
    assert d.min_normal_force > 0 and np.max(d.peak_torque) > 100


def test_walk_onto_steep_ramp_fails_with_a_name(fast_walker):
    log = fast_walker.walk(reference_guess(CONTROLLERS[1]), 10, 1, Ramps([0.0, 20.0]))
    assert log.failure in {"stance_knee", "swing_knee", "hip", "torso_top", "timeout"}
    assert log.records[-1].failure == log.failure and log.records[-1].x_pre is None


def test_friction_limit_option_turns_slip_into_failure():
    w = Walker(options=WalkerOptions(accuracy=1e-3, friction_limit=0.7))
    log = w.walk(reference_guess(CONTROLLERS[1]), 3, 1)
    assert log.failure in {"slip", "impact_slip"}


def test_step_map_is_the_walk(fast_walker):
    """walker.step chained by hand equals one multi-step walk on the same ramps (to the
    integrator's error: a step restarts the error-controlled integrator, a walk does not)."""
    x = reference_guess(CONTROLLERS[2])
    log = fast_walker.walk(x, 2, 2, Ramps([1.0, -2.0]))
    r0 = fast_walker.step(x, 2, 1.0)
    r1 = fast_walker.step(r0.x_pre, 2, -2.0)
    np.testing.assert_allclose(r1.x_pre, log.records[1].x_pre, atol=2e-4)
    assert r1.controller == 2 and r1.slope_deg == -2.0


@pytest.mark.parametrize("call, message", [
    (lambda w, x: w.step(x, 3, 0.0), "unknown controller 3"),
    (lambda w, x: w.step(x[:9], 1, 0.0), "10 entries"),
    (lambda w, x: w.step(np.r_[x[:9], np.nan], 1, 0.0), "non-finite"),
    (lambda w, x: w.walk(x, -1), "positive integer"),
    (lambda w, x: w.step(x, 1, 80.0), "outside the supported range"),
    (lambda w, x: w.walk(x, 2, "sometimes"), "unknown controller"),
])
def test_bad_input_is_named(fast_walker, call, message):
    with pytest.raises(ValueError, match=message):
        call(fast_walker, reference_guess(CONTROLLERS[1]))
