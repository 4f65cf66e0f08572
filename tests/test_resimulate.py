"""One step of a walk walked again on the Drake walker (Fig. 3 of a fast walk), in the walk's frame."""
import numpy as np
import pytest

from fivelink_drake.control.params import CONTROLLERS
from fivelink_drake.fast.walker import FastWalker
from fivelink_drake.model.terrain import RandomSlopes, SineTerrain
from fivelink_drake.plots.figures import step_trajectory
from fivelink_drake.nominal import reference_guess
from fivelink_drake.sim.resimulate import middle_step, resimulate_step
from fivelink_drake.sim.walker import Walker, WalkerOptions

DEG = 180 / np.pi
X0 = reference_guess(CONTROLLERS[2])


@pytest.fixture(scope="module")
def recorder():
    return Walker(options=WalkerOptions(record_trajectory=True))


@pytest.fixture(scope="module", params=["sine", "slopes"])
def walks(request, recorder):
    """(terrain, Drake walk with trajectory, fast walk) of the same 4 random-controller steps."""
    terrain = SineTerrain() if request.param == "sine" else RandomSlopes(1.0, 3.0, seed=2)
    drake = recorder.walk(X0, 4, "random", terrain, seed=3)
    fast = FastWalker().walk(X0, 4, "random", terrain, seed=3)
    assert drake.failure is None and fast.failure is None
    return terrain, drake, fast


def _assert_same_step(again, walk, k, q_tol_deg):
    rec, ref = again.records[0], walk.records[k]
    assert len(again.records) == 1 and again.failure is None
    assert (rec.index, rec.controller, rec.slope_deg) == (ref.index, ref.controller, pytest.approx(ref.slope_deg, abs=2e-3))
    assert np.abs((rec.x_pre - ref.x_pre)[:5]).max() * DEG < q_tol_deg
    np.testing.assert_allclose(rec.foot, ref.foot, atol=1e-4)
    assert rec.t_end == pytest.approx(ref.t_end, abs=1e-3)
    assert {s[2] for s in again.samples} == {k}


@pytest.mark.parametrize("k", [0, 2])
def test_a_drake_step_walked_again_is_the_same_step(walks, recorder, k):
    terrain, drake, _ = walks
    again = resimulate_step(drake, X0, terrain, k, walker=recorder)
    _assert_same_step(again, drake, k, 1e-3)
    legs = {s[4] for s in drake.samples if s[2] == k}
    assert {s[4] for s in again.samples} == legs  # the stance leg of step k, not of a first step
    a, b = step_trajectory(again, k), step_trajectory(drake, k)
    assert a["t"][0] == pytest.approx(b["t"][0], abs=5e-3) and a["t"][-1] == pytest.approx(b["t"][-1], abs=1e-5)
    # the ground under the tip is the walk's (world) ground
    np.testing.assert_allclose(a["ground_z"][-1], b["ground_z"][-1], atol=1e-6)
    np.testing.assert_allclose(a["tip_z"][-1], b["tip_z"][-1], atol=1e-6)


def test_a_fast_step_walked_again_agrees_with_the_drake_walk(walks, recorder):
    terrain, drake, fast = walks
    k = middle_step(fast)
    assert k == 2
    again = resimulate_step(fast, X0, terrain, walker=recorder)
    _assert_same_step(again, drake, k, 1e-2)
    np.testing.assert_allclose(step_trajectory(again, k)["clearance"][-1], 0.0, atol=1e-5)  # touchdown on the ground


def test_bad_requests_are_refused(walks, recorder):
    terrain, drake, _ = walks
    with pytest.raises(ValueError, match="step 9 is not in the walk"):
        resimulate_step(drake, X0, terrain, 9, walker=recorder)
    with pytest.raises(ValueError, match="record_trajectory"):
        resimulate_step(drake, X0, terrain, 1, walker=Walker())
    empty = FastWalker().walk(X0, 1, 2, terrain)
    empty.records[0].failure = "hip"
    with pytest.raises(ValueError, match="no completed step"):
        resimulate_step(empty, X0, terrain)
