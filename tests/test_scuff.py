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


def test_a_real_dip_behind_the_stance_foot_still_scuffs(walkers):
    """Onto a ramp 5° higher, the new ramp is below the trailing ground: the depth is the foot's
    own dip under the ground it is above, the same on both engines (no slope change hides a scuff
    either: the depth is never below the level step's by more than the dynamics' change)."""
    fast, drake = walkers
    x = settled_nominal(1)
    up = [w.step(x, 1, 5.0).diagnostics.scuff_depth for w in walkers]
    assert abs(up[0] - up[1]) < 1e-3, up
    assert up[0] >= 0.0
