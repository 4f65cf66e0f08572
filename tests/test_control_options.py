"""The controller options of `ControllerParams`: q4_switch (when eq. 10 switches the swing-knee
reference) and torque_limit (actuator saturation).

The defaults must reproduce the code from before the options existed bit for bit (results and
provenance digests, recorded below from that code); the alternatives are checked against the
scipy reference (`reference_step`) and, for the Drake path, against the Drake walker and the
controller LeafSystem.
"""
import dataclasses
import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

from conftest import random_states
from fivelink_drake.control.law import phase_of, saturate
from fivelink_drake.control.params import CONTROLLERS, ControllerParams, controllers_digest
from fivelink_drake.fast import kernels as kn
from fivelink_drake.fast.stepmap import FastStepMap, reference_step, walk_rows

DEG = np.pi / 180
# Recorded: walk_rows(200, seed=7) rows 180..199 and the default map's x_next of them
# (tests/data/default_map_rows.npz), and the controller digests. The rows were first recorded as
# sha256 digests; those held on one machine only (the commit that recorded them fails them on
# another with numpy 2.4.6, numba 0.68.1), so the recording is compared within REL_TOL (about 5·10^5 ulp of 1),
# far below any change of the dynamics or the controller, far above the last-bit differences of
# another machine's libraries. Bit-identity of two code paths is checked within one run below.
ROWS = np.load(Path(__file__).parent / "data" / "default_map_rows.npz")
REL_TOL = 1e-10
# Re-recorded when digests became one way from the spec (every as_array entry, options included)
DIGEST_SHIPPED = "1f75231a2da5e58f"  # controllers_digest(CONTROLLERS)
DIGEST_CONTROLLER_1 = "d1590ff52ad91e52"  # controllers_digest({1: CONTROLLERS[1]})
SWING = "swing_foot_passes"
LIMIT = 150.0  # N m: below the peak torque of nearly every walking step (median peak ~350 N m)


def with_options(**options):
    return {c: dataclasses.replace(p, **options) for c, p in CONTROLLERS.items()}


@pytest.fixture(scope="module")
def fast():
    return FastStepMap()


@pytest.fixture(scope="module")
def rows(fast):
    """50 rows from real walks (both controllers, slopes N(0, 3°)): walk_rows(200, seed=7)[150:]."""
    X, C, S = walk_rows(200, fast, seed=7)
    return X[150:], C[150:], S[150:]


def _same(a, b):
    """Bit-identical BatchResults."""
    for name in ("x_next", "x_end", "codes", "duration", "length", "peak_torque", "max_friction_ratio",
                 "min_normal_force", "impulse_ratio", "liftoff_velocity", "scuff_depth", "rhs_evals"):
        if not np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True):
            return False
    return True


# --- defaults: bit-identical to the code before the options -------------------------------------------
def test_default_map_matches_the_recorded_checksum(fast):
    X, C, S = walk_rows(200, fast, seed=7)
    X, C, S = X[180:], C[180:], S[180:]
    np.testing.assert_allclose(X, ROWS["X"], rtol=REL_TOL, atol=REL_TOL)
    r = fast.step_batch(X, C, S)
    np.testing.assert_allclose(r.x_next, ROWS["x_next"], rtol=REL_TOL, atol=REL_TOL, equal_nan=True)


def test_explicit_default_options_are_bit_identical(fast, rows):
    explicit = with_options(q4_switch="q2_lt_q1", torque_limit=math.inf)
    built = {c: ControllerParams.from_degrees(f"controller {c}", *([267.5, 0, -45, 0, -60] if c == 1 else
                                                                   [240, 0, -45, 0, -40]),
                                              q4_switch="q2_lt_q1", torque_limit=float("inf"))
             for c in (1, 2)}
    for controllers in (explicit, built):
        assert all(controllers[c] == CONTROLLERS[c] for c in (1, 2))
        other = FastStepMap(controllers=controllers)
        assert np.array_equal(other.CP, fast.CP)
        assert _same(other.step_batch(*rows), fast.step_batch(*rows))
        assert controllers_digest(controllers) == DIGEST_SHIPPED


def test_digests_are_computed_one_way_from_the_spec():
    assert controllers_digest(CONTROLLERS) == DIGEST_SHIPPED
    assert controllers_digest({1: CONTROLLERS[1]}) == DIGEST_CONTROLLER_1
    # model_hash: the model's digest, the meshed controllers' digest, the integration settings
    import json
    from fivelink_drake.analysis.mesh.config import MeshConfig
    from fivelink_drake.analysis.mesh.build import model_hash
    from fivelink_drake.fast import settings
    from fivelink_drake.model.spec import load_model
    config, literal = MeshConfig.named("ci"), load_model("literal")
    doc = {"model": literal.digest(), "controllers": controllers_digest({c: CONTROLLERS[c] for c in config.controllers}),
           "h": settings.DEFAULT_H, "kernel": settings.KERNEL_VERSION, "controller_set": None}
    h = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]
    assert model_hash(config) == model_hash(config, literal) == h
    # non-default options enter both digests, each option its own way
    digests = {controllers_digest(with_options(**o)) for o in
               (dict(q4_switch=SWING), dict(torque_limit=LIMIT), dict(torque_limit=200.0))}
    assert len(digests) == 3 and DIGEST_SHIPPED not in digests
    assert model_hash(config, load_model("torque_200")) != h


def test_controller_array_layout():
    a = CONTROLLERS[1].as_array()
    assert a.shape == (kn.NCP,) == (19,) and a[17] == 0 and a[18] == math.inf
    assert np.array_equal(CONTROLLERS[1].digest_array(), a)
    b = dataclasses.replace(CONTROLLERS[1], q4_switch=SWING, torque_limit=LIMIT).as_array()
    assert b[17] == 1 and b[18] == LIMIT and np.array_equal(b[:17], a[:17])
    assert kn.q4_switch(b) == kn.SWITCH_FOOT_PASSES and kn.torque_limit(b) == LIMIT
    assert kn.q4_switch(a) == kn.SWITCH_Q2_LT_Q1 and kn.torque_limit(a) == math.inf
    assert kn.q4_switch(a[:17].copy()) == kn.SWITCH_Q2_LT_Q1 and kn.torque_limit(a[:17].copy()) == math.inf


@pytest.mark.parametrize("bad", ["q2_lt_q2", "", 1, None])
def test_bad_q4_switch_is_refused(bad):
    with pytest.raises(ValueError, match=r"controller 'x'.*q4_switch") as err:
        ControllerParams("x", (1, 0, 0, 0), 0.0, q4_switch=bad)
    assert repr(bad) in str(err.value) and "q2_lt_q1" in str(err.value) and SWING in str(err.value)


@pytest.mark.parametrize("bad", [0, -1.0, -math.inf, float("nan"), "150", True, None])
def test_bad_torque_limit_is_refused(bad):
    with pytest.raises(ValueError, match=r"controller 'x'.*torque_limit") as err:
        ControllerParams("x", (1, 0, 0, 0), 0.0, torque_limit=bad)
    assert repr(bad) in str(err.value)


def test_good_torque_limits():
    assert ControllerParams("x", (1, 0, 0, 0), 0.0, torque_limit=150).torque_limit == 150.0
    assert ControllerParams("x", (1, 0, 0, 0), 0.0, torque_limit=np.float32(2.5)).torque_limit == 2.5
    assert ControllerParams("x", (1, 0, 0, 0), 0.0, torque_limit=math.inf).default_options


# --- q4_switch = "swing_foot_passes" -------------------------------------------------------------------
def test_swing_foot_passes_changes_the_map_and_matches_the_reference(fast, rows):
    X, C, S = rows
    fs = FastStepMap(controllers=with_options(q4_switch=SWING))
    r0, rs = fast.step_batch(X, C, S), fs.step_batch(X, C, S)
    ok = (r0.codes == 0) & (rs.codes == 0)
    assert ok.sum() > 40
    assert np.sum(np.abs(rs.x_next[ok] - r0.x_next[ok]).max(1) > 1e-3) > 30  # it changes the steps
    for i in (1, 3, 9, 12):  # both controllers; rows whose tight reference is quick (it can take minutes)
        code, xe, _ = reference_step(X[i], fs.CP[fs.ids.index(C[i])], S[i], fs.K)
        assert rs.codes[i] == code
        d = rs.x_end[i] - xe
        assert np.abs(d[:5]).max() < 1e-4 and np.abs(d[5:]).max() < 2e-2 * DEG, (i, d)


def test_phase_of_follows_the_rule():
    q = np.array([200.0, 210.0, 0.0, -45.0, -60.0]) * DEG  # q2 ≥ q1
    sw = dataclasses.replace(CONTROLLERS[1], q4_switch=SWING)
    assert phase_of(q) == 1 and phase_of(q, CONTROLLERS[1], -0.1) == 1
    assert phase_of(q, sw, -0.1) == 0 and phase_of(q, sw, 0.0) == 1 and phase_of(q[[1, 0, 2, 3, 4]], sw, 0.1) == 1
    with pytest.raises(ValueError, match="swing_foot_dx"):
        phase_of(q, sw)


def test_swing_foot_passes_on_the_drake_walker(rows):
    from fivelink_drake.sim.walker import Walker, WalkerOptions
    X, C, S = rows
    controllers = with_options(q4_switch=SWING)
    walker = Walker(controllers=controllers, options=WalkerOptions(accuracy=1e-6))
    walker.hybrid.controllers = controllers  # the hybrid's q4-switch rules (FiveLinkHybrid(controllers=...))
    i = 1
    rec = walker.step(X[i], int(C[i]), float(S[i]))
    r = FastStepMap(controllers=controllers).step_batch(X[i:i + 1], C[i:i + 1], S[i:i + 1])
    assert rec.failure is None and r.codes[0] == 0
    d = (r.x_end[0] - rec.x_end) / DEG
    assert np.abs(d[:5]).max() < 2e-3 and np.abs(d[5:]).max() < 2e-2, d


# --- torque_limit ------------------------------------------------------------------------------------
def test_a_limit_above_every_peak_changes_nothing(fast, rows):
    r0 = fast.step_batch(*rows)
    assert r0.peak_torque.max() < 1e3
    assert _same(FastStepMap(controllers=with_options(torque_limit=1e4)).step_batch(*rows), r0)


def test_rows_under_the_limit_keep_their_multirate_result(fast, rows):
    limit = 300.0
    r0 = fast.step_batch(*rows)
    rl = FastStepMap(controllers=with_options(torque_limit=limit)).step_batch(*rows)
    under = r0.peak_torque.max(1) <= (1 - kn.SAT_MARGIN) * limit
    over = r0.peak_torque.max(1) > limit
    assert under.sum() >= 5 and over.sum() >= 20
    for name in ("x_next", "codes", "peak_torque", "rhs_evals"):
        assert np.array_equal(getattr(rl, name)[under], getattr(r0, name)[under], equal_nan=True)
    assert np.all(rl.peak_torque <= limit * (1 + 1e-12))
    assert np.all(rl.rhs_evals[over] > 3 * r0.rhs_evals[over])  # re-run saturated (RK4)
    ok = over & (rl.codes == 0) & (r0.codes == 0)
    assert np.all(np.abs(rl.x_next[ok] - r0.x_next[ok]).max(1) > 1e-6)


@pytest.mark.parametrize("method", ["multirate", "rk4"])
def test_saturated_map_matches_the_reference(rows, method):
    X, C, S = rows
    fl = FastStepMap(controllers=with_options(torque_limit=LIMIT), method=method)
    r = fl.step_batch(X, C, S)
    assert np.all(r.peak_torque <= LIMIT * (1 + 1e-12)) and np.any(r.peak_torque == LIMIT)
    assert np.any(r.codes == 0) and np.any(r.codes != 0)  # the limit makes some steps fail
    for i in ((1, 3, 6, 8) if method == "multirate" else (3,)):  # both controllers, successes and failures
        code, xe, _ = reference_step(X[i], fl.CP[fl.ids.index(C[i])], S[i], fl.K)
        assert r.codes[i] == code
        d = r.x_end[i] - xe
        assert np.abs(d[:5]).max() < 1e-4 and np.abs(d[5:]).max() < 2e-2 * DEG, (i, d)


def test_saturated_closed_loop_is_the_plant_under_the_clipped_torque(dynamics, fast):
    cp = dataclasses.replace(CONTROLLERS[2], torque_limit=40.0).as_array()
    clipped = 0
    for j, x in enumerate(random_states(40, seed=3)):
        q, qd = x[:5], x[5:]
        u0, _ = kn.closed_loop_aux(x, fast.K, cp, j % 2)
        u, F = kn.closed_loop_sat_aux(x, fast.K, cp, j % 2)
        xd = kn.closed_loop_sat_rhs(x, fast.K, cp, j % 2)
        assert np.array_equal(u, np.clip(u0, -40.0, 40.0))
        clipped += np.any(u != u0)
        qdd = dynamics.accelerations(q, qd, u)
        np.testing.assert_allclose(xd[5:], qdd, atol=1e-8 * (1 + np.abs(qdd).max()))
        np.testing.assert_allclose(F, dynamics.ground_reaction(q, qd, qdd), atol=1e-7 * (1 + np.abs(F).max()))
        if np.array_equal(u, u0):  # nothing clipped: the unsaturated closed loop bit for bit
            assert np.array_equal(xd, kn.closed_loop_rhs(x, fast.K, cp, j % 2))
    assert clipped > 30


def test_leaf_system_clips_its_torque(dynamics):
    from fivelink_drake.control.smc import SlidingModeController
    free = SlidingModeController(CONTROLLERS, dynamics=dynamics)
    capped = SlidingModeController(with_options(torque_limit=LIMIT), dynamics=dynamics)
    wide = SlidingModeController(with_options(torque_limit=1e9), dynamics=dynamics)
    ctx = {s: s.CreateDefaultContext() for s in (free, capped, wide)}
    hit = 0
    for j, x in enumerate(random_states(20, seed=8)):
        out = {}
        for s, c in ctx.items():
            s.state_port.FixValue(c, x)
            s.mode_port.FixValue(c, [1 + j % 2, (j // 2) % 2])
            out[s] = s.GetOutputPort("torque").Eval(c)
        assert np.array_equal(out[capped], np.clip(out[free], -LIMIT, LIMIT))
        assert np.array_equal(out[wide], out[free])
        hit += np.any(np.abs(out[capped]) == LIMIT)
    assert hit > 5
    assert np.array_equal(saturate(CONTROLLERS[1], np.array([1e6, -1e6])), [1e6, -1e6])


def test_fast_walker_walks_saturated(fast):
    from fivelink_drake.fast.walker import FastWalker
    from fivelink_drake.nominal import nominal_state
    x0 = nominal_state(1, fast.step, fast.controllers)
    log = FastWalker(controllers=with_options(torque_limit=250.0)).walk(x0, 3, 1)
    assert len(log.records) >= 1
    assert all(np.all(r.diagnostics.peak_torque <= 250.0 * (1 + 1e-12)) for r in log.records)
    assert np.max([r.diagnostics.peak_torque.max() for r in log.records]) == 250.0
