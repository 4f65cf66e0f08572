"""Computed torque decouples the outputs (eq. 6) and the parameter tables are validated."""
import numpy as np
import pytest

from conftest import random_states
from fivelink_drake.control.law import S, computed_torque, sliding_mode_v
from fivelink_drake.control.params import CONTROLLERS, ControllerParams
from fivelink_drake.control.smc import SlidingModeController


def test_computed_torque_gives_qc_ddot_equal_v(dynamics):
    rng = np.random.default_rng(5)
    for x in random_states(200, seed=5):
        q, qd = x[:5], x[5:]
        v = rng.normal(0, 50, 4)
        u = computed_torque(dynamics.mass_matrix(q), dynamics.bias(q, qd), dynamics.B, v)
        np.testing.assert_allclose(S @ dynamics.accelerations(q, qd, u), v, atol=1e-8)


def test_leaf_system_output_matches_the_law(dynamics):
    ctrl = SlidingModeController(CONTROLLERS)
    ctx = ctrl.CreateDefaultContext()
    for cid in (1, 2):
        for phase in (0, 1):
            x = random_states(1, seed=10 * cid + phase)[0]
            ctrl.state_port.FixValue(ctx, x)
            ctrl.mode_port.FixValue(ctx, [cid, phase])
            u = ctrl.GetOutputPort("torque").Eval(ctx)
            v = sliding_mode_v(CONTROLLERS[cid], phase, x[:5], x[5:])
            np.testing.assert_allclose(S @ dynamics.accelerations(x[:5], x[5:], u), v, atol=1e-8)


def test_tables_in_radians():
    c1, c2 = CONTROLLERS[1], CONTROLLERS[2]
    np.testing.assert_allclose(np.rad2deg(c1.q_ref), [267.5, 0, -45, -60])
    np.testing.assert_allclose(np.rad2deg(c2.q_ref), [240, 0, -45, -40])
    assert c1.q4_ref2 == 0 and c1.reference(1)[2] == 0
    assert c1.tau == pytest.approx((1 / 15, 1 / 5, 1 / 13, 1 / 5)) and c1.k == (50, 50, 50, 25)


def test_sliding_surface_sign():
    """Below the reference and at rest, v pushes up; σ = 0 gives v = 0."""
    c = CONTROLLERS[1]
    q = np.r_[0.0, np.array(c.q_ref)]
    q[1] -= 0.1
    assert sliding_mode_v(c, 0, q, np.zeros(5))[0] > 0
    qd = np.zeros(5)
    qd[1] = 0.1 / c.tau[0]
    assert sliding_mode_v(c, 0, q, qd)[0] == pytest.approx(0, abs=1e-5)  # |σ|^0.5 of round-off


@pytest.mark.parametrize("bad", [dict(alpha=(0.4, 0.75, 0.75, 0.75)), dict(k=(0, 1, 1, 1)),
                                 dict(tau=(1, 1, 1)), dict(q_ref=(0, 0, 0, float("nan")))])
def test_bad_parameters_are_refused(bad):
    base = dict(name="x", q_ref=(1, 0, 0, 0), q4_ref2=0.0)
    with pytest.raises(ValueError, match="controller 'x'"):
        ControllerParams(**{**base, **bad})

