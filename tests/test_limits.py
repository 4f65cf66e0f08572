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
    assert limits.failures == FailureSet(friction=True, impact_friction=True, scuff=True, scuff_tolerance_m=1e-6,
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


# --- B: per-controller gains in controller-set files --------------------------------------------------
C3 = """
[controllers.c3]
q2_ref = 255.0
q3_ref = 0.0
q4_ref1 = -45.0
q4_ref2 = 0.0
q5_ref = -50.0
"""
GAINED = C3 + "k_q2 = 25.0\nk_q3 = 25.0\nk_q4 = 25.0\nk_q5 = 12.5\ntau_q5 = 0.15\nalpha_q3 = 0.6\n"


def test_per_output_gain_keys_override_table_ii():
    from fivelink_drake.control.params import TABLE_II
    from fivelink_drake.control.sets import parse_controller_set
    s = parse_controller_set(GAINED, "g.toml")
    p = s["c3"]
    assert p.k == (25.0, 25.0, 25.0, 12.5)
    assert p.tau == TABLE_II["tau"][:3] + (0.15,) and p.alpha == (0.75, 0.6, 0.75, 0.75)
    assert parse_controller_set(s.to_toml("h"), "g.toml") == s
    arrays = parse_controller_set(C3 + "k = [25.0, 25.0, 25.0, 12.5]\ntau_q5 = 0.15\nalpha_q3 = 0.6\n", "g.toml")
    assert arrays["c3"] == p and arrays.digest() == s.digest()
    plain = parse_controller_set(C3, "g.toml")
    assert plain.digest() != s.digest()  # the digest covers the gains
    digests = {parse_controller_set(C3 + f"{key} = {value}\n", "g.toml").digest()
               for key, value in (("k_q2", 25.5), ("tau_q3", 0.21), ("alpha_q4", 0.8), ("tau_q4", 0.08))}
    assert len(digests) == 4 and plain.digest() not in digests


@pytest.mark.parametrize("extra, key, what", [
    ("tau_q2 = 0.0\n", "controllers.c3.tau_q2", "> 0"),
    ("k_q4 = -1.0\n", "controllers.c3.k_q4", "> 0"),
    ("alpha_q5 = 1.0\n", "controllers.c3.alpha_q5", "[0.5, 1)"),
    ("alpha_q2 = 0.4\n", "controllers.c3.alpha_q2", "[0.5, 1)"),
    ("k_q3 = nan\n", "controllers.c3.k_q3", "finite"),
    ("k_q3 = true\n", "controllers.c3.k_q3", "finite"),
    ("k_q6 = 3.0\n", "controllers.c3.k_q6", "unknown key"),
    ("k = [50, 50, 50, 25]\nk_q2 = 3.0\n", "controllers.c3.k_q2", "given twice"),
])
def test_bad_gain_keys_give_one_line(tmp_path, extra, key, what):
    from fivelink_drake.control.sets import ControllerSetError, load_controller_set
    path = tmp_path / "bad.toml"
    path.write_text(C3 + extra)
    with pytest.raises(ControllerSetError) as err:
        load_controller_set(str(path))
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"controller file {path}: ") and key in msg and what in msg, msg


@pytest.mark.parametrize("controller", [1, 2])
def test_engines_agree_on_a_non_default_gain_controller(nominal, controller):
    """Controller 2 with every Table II k halved (the issue's probe), controller 1 with its k
    quartered and other tau/alpha: both engines step it alike (tests/test_fast.py's tolerances),
    and unlike the Table II controller."""
    from fivelink_drake.control.sets import parse_controller_set
    from fivelink_drake.sim.walker import WalkerOptions
    text = """
[controllers.c1]
q2_ref = 267.5
q3_ref = 0.0
q4_ref1 = -45.0
q4_ref2 = 0.0
q5_ref = -60.0
k = [12.5, 12.5, 12.5, 6.25]
tau_q3 = 0.15
alpha_q4 = 0.7

[controllers.c2]
q2_ref = 240.0
q3_ref = 0.0
q4_ref1 = -45.0
q4_ref2 = 0.0
q5_ref = -40.0
k_q2 = 25.0
k_q3 = 25.0
k_q4 = 25.0
k_q5 = 12.5
"""
    cset = parse_controller_set(text, "gains.toml")
    x = nominal[controller]
    a = make_walker("fast", controllers=cset).step(x, controller, -2.0)
    b = make_walker("drake", controllers=cset, options=WalkerOptions(accuracy=1e-6)).step(x, controller, -2.0)
    d = make_walker("fast").step(x, controller, -2.0)
    assert a.failure == b.failure
    _agree(a, b)
    assert np.allclose(a.diagnostics.peak_torque, b.diagnostics.peak_torque, rtol=0.02)
    assert np.abs(a.x_end - d.x_end).max() > 1e-2  # the gains changed the step
    assert a.diagnostics.peak_torque.max() < 0.8 * d.diagnostics.peak_torque.max()


# --- C: the cost of transport -------------------------------------------------------------------------
@pytest.mark.parametrize("controller, slope", [(1, 0.0), (1, -4.0), (2, 0.0), (2, 4.0)])
def test_cost_of_transport_agrees_between_engines(nominal, controller, slope):
    """∫Σ|u_i q̇_i| dt / (m g d): the compiled map's trapezoid rule on its samples (multirate,
    h = 6 ms) against the Drake walker's on its own (accuracy 1e-6): within 2 % (measured 0.9 %
    for controller 1, 0.2 % for controller 2); the compiled map's RK4 at h = 1e-4 s within 0.5 %."""
    from fivelink_drake.sim.walker import WalkerOptions
    x = nominal[controller]
    a = make_walker("fast").step(x, controller, slope).diagnostics
    b = make_walker("drake", options=WalkerOptions(accuracy=1e-6)).step(x, controller, slope).diagnostics
    c = make_walker("fast", method="rk4", h=1e-4).step(x, controller, slope).diagnostics
    assert 0.3 < b.cost_of_transport < 1.5
    assert a.cost_of_transport == pytest.approx(b.cost_of_transport, rel=0.02)
    assert c.cost_of_transport == pytest.approx(b.cost_of_transport, rel=0.005)


def test_cost_of_transport_is_the_integral_of_the_power(nominal):
    """The Drake walker's CoT against a fine quadrature of its own recorded trajectory."""
    from fivelink_drake.sim.walker import Walker, WalkerOptions
    w = Walker(options=WalkerOptions(accuracy=1e-6, record_trajectory=True, max_step_size=1e-3))
    log = w.walk(nominal[2], 1, 2)
    t = np.array([s[0] for s in log.samples])
    p = np.array([np.abs(s[5] * s[1][5:9]).sum() for s in log.samples])
    d = log.records[0].diagnostics
    work = float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t)))
    m_g = w.dynamics.total_mass * w.dynamics.g
    assert w.dynamics.total_mass == pytest.approx(12 + 2 * 6.8 + 2 * 3.2)
    assert d.cost_of_transport == pytest.approx(work / (m_g * d.length), rel=0.01)


def test_cost_of_transport_in_the_outputs(nominal):
    from fivelink_drake.analysis.truth.montecarlo import SlopeSampler, simulate_lives
    from fivelink_drake.fast.rows import RESULT_COLUMNS
    log = make_walker("fast").walk(nominal[1], 5, 1)
    s = log.summary()
    cots = np.array([r.diagnostics.cost_of_transport for r in log.steps])
    d = np.array([r.diagnostics.length for r in log.steps])
    assert s["mean_cost_of_transport"] == pytest.approx(np.sum(cots * d) / np.sum(d)) and np.all(np.isfinite(cots))
    assert "cost_of_transport" in RESULT_COLUMNS
    t = simulate_lives(nominal[1], 8, SlopeSampler(0.0, 1.0), "1", max_steps=20, walkers=4, seed=1)
    assert t.distance > 0 and 0.5 < t.summary()["mean_cost_of_transport"] < 1.5

