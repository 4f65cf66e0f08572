"""The public API refuses bad input with a ValueError naming it (the CLI prints those as one line)."""
import numpy as np
import pytest

from fivelink_drake.analysis.mesh.config import MeshConfig
from fivelink_drake.control.params import CONTROLLERS
from fivelink_drake.model.terrain import RandomSlopes, Ramps, check_slope
from fivelink_drake.records import check_state
from fivelink_drake.nominal import reference_guess
from fivelink_drake.policy import make_policy
from fivelink_drake.sim.walker import WalkerOptions

DEG = np.pi / 180
X0 = reference_guess(CONTROLLERS[1])


def _with(i, value):
    x = X0.copy()
    x[i] = value
    return x


BAD_CALLS = [
    (lambda: WalkerOptions(accuracy=0), ["accuracy 0", "1e-08"]),
    (lambda: WalkerOptions(accuracy=-1), ["accuracy -1"]),
    (lambda: WalkerOptions(accuracy=float("nan")), ["accuracy nan"]),
    (lambda: WalkerOptions(integrator="rk99"), ["rk99", "runge_kutta3"]),
    (lambda: WalkerOptions(max_step_time=0), ["max_step_time"]),
    (lambda: WalkerOptions(friction_limit=-0.7), ["friction_limit"]),
    (lambda: check_state(_with(0, 1e6 * DEG)), ["q1 = 1e+06 deg", "[0, 360]"]),
    (lambda: check_state(_with(4, 4.0)), ["q5", "[-180, 180]"]),
    (lambda: check_state(_with(6, 100.0)), ["qd2", "deg/s"]),
    (lambda: check_state(_with(2, np.nan)), ["non-finite"]),
    (lambda: check_state(X0[:9]), ["10 entries"]),
    (lambda: check_slope(89), ["89", "45"]),
    (lambda: Ramps([0, 50]), ["50", "45"]),
    (lambda: RandomSlopes(mu=89), ["mu 89", "30"]),
    (lambda: RandomSlopes(sigma=-1), ["sigma -1"]),
    (lambda: RandomSlopes(seed=-1), ["seed", "-1"]),
    (lambda: RandomSlopes(clip_deg=60), ["clip_deg 60"]),
    (lambda: make_policy("random", CONTROLLERS, seed=-1), ["seed", "-1"]),
    (lambda: make_policy(3, CONTROLLERS), ["unknown controller 3"]),
    (lambda: MeshConfig(threshold="2.89"), ["threshold", "number", "'2.89'"]),
    (lambda: MeshConfig(seed_states=2.5), ["seed_states", "integer"]),
    (lambda: MeshConfig(check_liftoff="yes"), ["check_liftoff", "true or false"]),
    (lambda: MeshConfig(radii_e3="big"), ["radii_e3", "list of numbers"]),
    (lambda: MeshConfig.named("bogus"), ["bogus", "ci", "paper"]),
]


@pytest.mark.parametrize("call, needles", BAD_CALLS, ids=range(len(BAD_CALLS)))
def test_bad_call_names_the_problem(call, needles):
    with pytest.raises(ValueError) as err:
        call()
    for needle in needles:
        assert needle in str(err.value), (needle, str(err.value))


def test_walker_step_refuses_a_state_outside_the_physical_range(walker):
    with pytest.raises(ValueError, match="q1 = 1e"):
        walker.step(_with(0, 1e6 * DEG), 1, 0.0)


def test_good_inputs_pass():
    assert check_state(X0).shape == (10,)
    assert WalkerOptions(accuracy=1e-5).accuracy == 1e-5
    assert RandomSlopes(mu=-30, sigma=0, seed=np.int64(3)).slope(0) == -30
    assert MeshConfig(threshold=3).threshold == 3
