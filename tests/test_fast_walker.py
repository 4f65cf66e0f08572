"""`FastWalker` (the compiled step map walking a terrain) against the Drake `Walker`."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fivelink_drake.nominal import nominal_state
from fivelink_drake.fast.walker import FastWalker
from fivelink_drake.model.terrain import HeightFunction, Level, Ramps, RandomSlopes, SineTerrain
from fivelink_drake.records import StepRecord, WalkLog

DEG = 180 / np.pi


@pytest.fixture(scope="module")
def fw():
    return FastWalker()


@pytest.fixture(scope="module")
def nominal(fw):
    return {c: nominal_state(c, fw.fast.step, fw.controllers) for c in (1, 2)}


@pytest.fixture(scope="module")
def drake():
    from fivelink_drake.sim.walker import Walker, WalkerOptions
    return Walker(options=WalkerOptions(accuracy=1e-6))


def assert_walks_agree(a: WalkLog, b: WalkLog, slope_tol):
    assert a.failure is None and b.failure is None
    assert len(a.records) == len(b.records)
    for ra, rb in zip(a.records, b.records):
        assert (ra.index, ra.controller) == (rb.index, rb.controller)
        d = (ra.x_pre - rb.x_pre) * DEG
        assert np.abs(d[:5]).max() < 1e-3, (ra.index, d)
        assert np.abs(d[5:]).max() < 2e-2, (ra.index, d)
        assert np.abs(np.subtract(ra.foot, rb.foot)).max() < 1e-4
        assert abs(ra.t_end - rb.t_end) < 1e-3
        assert abs(ra.slope_deg - rb.slope_deg) <= slope_tol
        da, db = ra.diagnostics, rb.diagnostics
        assert abs(da.duration - db.duration) < 1e-3
        assert abs(da.length - db.length) < 1e-4
        assert abs(da.impulse_ratio - db.impulse_ratio) < 1e-3
        assert abs(da.liftoff_velocity - db.liftoff_velocity) < 1e-3
        assert np.allclose(da.peak_torque, db.peak_torque, rtol=0.02)


# Drake at accuracy 1e-6 is slow for controller 1 (~6 s a step here), so the walks are short.
@pytest.mark.parametrize("controller,steps", [(1, 2), (2, 3), ("random", 3)])
def test_sine_walk_matches_drake(fw, drake, nominal, controller, steps):
    x0 = nominal[2 if controller == 2 else 1]
    a = fw.walk(x0, steps, controller, SineTerrain(), seed=7)
    b = drake.walk(x0, steps, controller, SineTerrain(), seed=7)
    assert_walks_agree(a, b, slope_tol=2e-3)
    if controller == "random":
        assert len({r.controller for r in a.records}) == 2  # seed 7: [2, 1, 1] (chooser_rng)
    # the sine terrain is not flat: the local slopes differ from step to step
    assert np.ptp([r.slope_deg for r in a.records]) > 0.05


@pytest.mark.parametrize("controller", [2, "random"])
def test_random_slopes_walk_matches_drake(fw, drake, nominal, controller):
    terrain = RandomSlopes(0.0, 2.0, seed=3)
    x0 = nominal[2 if controller == 2 else 1]
    a = fw.walk(x0, 3, controller, terrain, seed=7)
    b = drake.walk(x0, 3, controller, terrain, seed=7)
    assert_walks_agree(a, b, slope_tol=0.0)
    assert [r.slope_deg for r in a.records] == [terrain.slope(k) for k in range(3)]


@pytest.mark.parametrize("controller", [1, 2, "random"])
def test_thousand_steps_on_sine_terrain(fw, nominal, controller):
    """Issue acceptance: 1000 steps of eq. 11's terrain without a fall."""
    x0 = nominal[2 if controller == 2 else 1]
    log = fw.walk(x0, 1000, controller, SineTerrain(), seed=0)
    last = log.records[-1]
    assert log.failure is None, f"fell at step {last.index}: {last.failure}"
    assert len(log.steps) == 1000
    assert [r.index for r in log.records] == list(range(1000))
    t = np.array([r.t_end for r in log.records])
    assert np.all(np.diff(t) > 0)
    feet = np.array([r.foot for r in log.records])
    assert np.all(np.diff(feet[:, 0]) > 0)  # walking forwards
    # every stance foot is on the terrain
    terrain = SineTerrain()
    assert max(abs(z - terrain.h(x)) for x, z in feet) < 1e-8


def test_records_and_world_positions(fw, nominal):
    terrain = SineTerrain()
    log = fw.walk(nominal[1], 5, 1, terrain)
    assert isinstance(log, WalkLog) and all(isinstance(r, StepRecord) for r in log.records)
    assert log.records[0].foot == (0.0, 0.0)
    for r, nxt in zip(log.records, log.records[1:]):
        # next stance foot = this step's swing foot at touchdown, at world height h(x)
        assert abs(nxt.foot[0] - r.foot[0] - r.diagnostics.length) < 1e-12
        assert abs(nxt.foot[1] - terrain.h(nxt.foot[0])) < 1e-9
        assert abs(nxt.t_end - r.t_end - nxt.diagnostics.duration) < 1e-12
        assert math.isclose(nxt.slope_deg, math.degrees(math.atan(terrain.dh(nxt.foot[0]))))
    seen = []
    fw.walk(nominal[1], 3, 1, terrain, progress=seen.append)
    assert [e.step for e in seen] == [0, 1, 2]


def test_ramps_and_level_agree_with_the_step_map(fw, nominal):
    slopes = [1.0, -2.0, 0.5, 3.0]
    log = fw.walk(nominal[2], 4, 2, Ramps(slopes))
    states, codes = fw.fast.walk(nominal[2], [2] * 4, slopes)
    assert codes == [0] * 4
    assert np.array_equal(log.pre_impact_states(), states[1:])  # the same arithmetic, bit for bit
    flat = fw.walk(nominal[1], 3, 1, Level())
    states, _ = fw.fast.walk(nominal[1], [1] * 3, [0.0] * 3)
    assert np.abs(flat.pre_impact_states() - states[1:]).max() < 1e-9


def test_step_is_the_step_map(fw, nominal):
    rec = fw.step(nominal[1], 1, -2.0)
    ref = fw.fast.step(nominal[1], 1, -2.0)
    assert rec.failure is None and np.array_equal(rec.x_pre, ref.x_pre) and rec.foot == (0.0, 0.0)


def test_check_liftoff_and_options(nominal):
    from fivelink_drake.sim.walker import WalkerOptions
    fw = FastWalker(options=WalkerOptions(check_liftoff=True))
    assert fw.check_liftoff
    log = fw.walk(nominal[1], 3, 1, SineTerrain())
    assert log.failure is None  # the nominal gait lifts its trailing foot
    with pytest.raises(ValueError, match="not supported by the fast engine"):
        FastWalker(options=WalkerOptions(friction_limit=0.7))
    with pytest.raises(ValueError, match="not supported by the fast engine"):
        FastWalker(friction_limit=0.7)
    with pytest.raises(ValueError, match="not supported by the fast engine"):
        FastWalker(options=WalkerOptions(record_trajectory=True))
    with pytest.raises(ValueError, match="not supported by the fast engine"):
        FastWalker(options=WalkerOptions(max_step_time=5.0))


def test_bad_inputs_raise(fw, nominal):
    x = nominal[1]
    with pytest.raises(ValueError, match="unknown controller"):
        fw.walk(x, 3, 3, SineTerrain())
    with pytest.raises(ValueError, match="unknown controller"):
        fw.walk(x, 3, True)
    with pytest.raises(ValueError, match="unknown controller"):
        fw.walk(x, 3, lambda x, ground, step: 5)
    with pytest.raises(ValueError, match="unknown controller"):
        fw.step(x, 7, 0.0)
    with pytest.raises(ValueError, match="engine='drake'"):
        fw.walk(x, 3, 1, HeightFunction(lambda s: 0.01 * s * s))
    with pytest.raises(ValueError, match="steps must be a positive integer"):
        fw.walk(x, 0, 1)
    with pytest.raises(ValueError, match="outside the supported range"):
        fw.step(x, 1, 50.0)
    with pytest.raises(ValueError):
        fw.walk(np.r_[x[:9], np.nan], 3, 1)


# --- walks with the analysis policies (policy.Chooser) ------------------------------------------
def _policy_stepping(policy, x0, slopes, seed):
    """The reference: `montecarlo.simulate_lives`' stepping of one life on given slopes — each
    step the policy chooses from (its generator, the state, the slope), then one row of the
    compiled map (`executors.step_rows`); [(controller, code, x_next)] up to the first failure."""
    from fivelink_drake.analysis.executors import step_rows
    from fivelink_drake.policy import chooser_rng
    x, out = np.asarray(x0, float), []
    for k, s in enumerate(slopes):
        c = policy(chooser_rng(seed, k), x, s)
        res = step_rows(x[None], np.array([c]), np.array([s]))
        out.append((c, int(res["codes"][0]), res["x_next"][0]))
        if res["codes"][0]:
            break
        x = res["x_next"][0]
    return out


def _mesh_slopes(mesh, sigma, n, seed):
    from fivelink_drake.analysis.truth.montecarlo import SlopeSampler
    return SlopeSampler(0.0, sigma, tuple(np.unique(mesh["columns"][:, 1]))).draw(np.random.default_rng(seed), n)


def _assert_follows(log, ref):
    assert len(log.records) == len(ref)
    for rec, (c, code, x_next) in zip(log.records, ref):
        assert rec.controller == c and type(rec.controller) is int
        assert (rec.failure is None) == (code == 0), (rec.index, rec.failure, code)
        if code == 0:
            np.testing.assert_allclose(rec.x_pre, x_next, rtol=0, atol=1e-9)


def test_walk_with_simple_switching_follows_the_policy_step_by_step(fw, nominal, ci_mesh):
    from fivelink_drake.analysis.mesh.artifact import load_mesh
    from fivelink_drake.analysis.questions.policies import SimpleSwitching
    mesh, _ = load_mesh(ci_mesh)
    slopes = _mesh_slopes(mesh, 4.0, 40, seed=5)  # the CI mesh's columns -8, 0, 8 deg
    policy = SimpleSwitching(1.0, (-1.0, 1.0))
    log = fw.walk(nominal[1], len(slopes), policy, Ramps(list(slopes)), seed=2)
    ref = _policy_stepping(policy, nominal[1], slopes, seed=2)
    _assert_follows(log, ref)
    cs = [r.controller for r in log.records]
    assert len(cs) >= 10 and {1, 2} <= set(cs) and sum(a != b for a, b in zip(cs, cs[1:])) >= 2  # it switches
    assert [r.slope_deg for r in log.records] == list(slopes[:len(cs)])
    again = fw.walk(nominal[1], len(slopes), policy, Ramps(list(slopes)), seed=3)
    assert [r.controller for r in again.records] != cs  # the seed is the estimate's noise


def test_walk_with_the_optimal_policy_of_the_ci_mesh(fw, ci_mesh):
    from fivelink_drake.analysis.questions.mesh import Mesh
    from fivelink_drake.analysis.questions.policies import optimal_policy
    mesh = Mesh.load(ci_mesh)
    policy = optimal_policy(mesh, 0.0, 4.0, 1.0, starts=mesh.nominal_points())
    x0 = mesh["P"][mesh.nominal_points()[policy.start]]
    slopes = _mesh_slopes(mesh, 4.0, 30, seed=1)
    log = fw.walk(x0, len(slopes), policy, Ramps(list(slopes)), seed=4)
    _assert_follows(log, _policy_stepping(policy, x0, slopes, seed=4))
    assert len(log.records) >= 5


def test_drake_walker_walks_with_a_policy_object_like_the_fast_one(fw, drake, nominal):
    from fivelink_drake.analysis.questions.policies import SimpleSwitching
    policy, terrain = SimpleSwitching(1.0, (-1.0, 1.0)), RandomSlopes(0.0, 2.0, seed=3)
    a = fw.walk(nominal[1], 3, policy, terrain, seed=3)
    b = drake.walk(nominal[1], 3, policy, terrain, seed=3)
    assert_walks_agree(a, b, slope_tol=0.0)
    assert [r.controller for r in a.records] == [2, 1, 2]


def test_a_chooser_answering_an_unknown_controller_is_refused(fw, nominal):
    from fivelink_drake.policy import Chooser

    class Bad(Chooser):
        def __call__(self, rng, x, slope_deg):
            return 3
    with pytest.raises(ValueError, match="policy returned unknown controller 3"):
        fw.walk(nominal[1], 2, Bad(), Level())
