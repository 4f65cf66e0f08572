"""Scuffing is measured over the ground the swing foot is above before touchdown is armed: on
per-step ramps, the previous step's ramp (the line through both feet at the impact), not the new
step's, which would put the trailing foot L sin(Δs) below it whenever the slope decreases
(`fast.guards.trailing_ground`, `sim.hybrid.Mode.trailing_clearance`)."""
import math

import numpy as np
import pytest

from fivelink_drake.analysis.mesh.executors import settled_nominal
from fivelink_drake.engines import make_walker

DEG = np.pi / 180


@pytest.fixture(scope="module")
def walkers():
    return make_walker("fast"), make_walker("drake")


@pytest.mark.parametrize("controller", [1, 2])
def test_a_slope_change_is_not_a_scuff(walkers, controller):
    """From the level gait onto a ramp 5° lower: the trailing foot starts on the level ground it
    stood on, L sin 5° (3-6 cm) below the new ramp; both engines measure (nearly) the level step's
    depth instead, and agree with each other."""
    fast, drake = walkers
    x = settled_nominal(controller)
    level = fast.step(x, controller, 0.0).diagnostics.scuff_depth
    length = fast.step(x, controller, 0.0).diagnostics.length
    down = [w.step(x, controller, -5.0).diagnostics.scuff_depth for w in walkers]
    assert length * math.sin(5 * DEG) > 0.03  # the depth the new ramp alone would give at the start
    assert abs(down[0] - down[1]) < 1e-3, down
    assert down[0] < level + 0.01, (down, level)


def test_the_depth_before_arming_does_not_depend_on_the_new_slope(walkers):
    """Before arming the swing dynamics do not see the ground and the trailing ground is the one the
    feet left, so on ramps the depth is the level step's whatever the new slope: controller 1's own
    2 cm dip stays a scuff onto a ramp 5° higher or lower, on both engines alike."""
    fast, drake = walkers
    x = settled_nominal(1)
    level = fast.step(x, 1, 0.0).diagnostics.scuff_depth
    assert level > 0.01  # controller 1 dips its swing foot behind the stance foot
    for slope in (-5.0, 5.0):
        depths = [w.step(x, 1, slope).diagnostics.scuff_depth for w in walkers]
        assert depths == pytest.approx([level, level], abs=1e-3), (slope, depths, level)
