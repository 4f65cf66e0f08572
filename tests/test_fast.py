"""The compiled step map (`fivelink_drake.fast`) against the Drake model and walker."""
from __future__ import annotations

import numpy as np
import pytest

from fivelink_drake.control.params import CONTROLLERS
from fivelink_drake.fast import kernels as kn
from fivelink_drake.fast.rows import read_rows, write_results
from fivelink_drake.fast.stepmap import FAILURE_NAMES, FastStepMap
from fivelink_drake.nominal import nominal_state
from fivelink_drake.model.dynamics import SwingDynamics
from fivelink_drake.model.impact import ImpactModel
from fivelink_drake.model.urdf import parameters_from_plant

POINT_NAMES = ("stance_foot", "stance_knee", "hip", "torso_top", "swing_knee", "swing_foot")
DEG = np.pi / 180


@pytest.fixture(scope="module")
def swing():
    return SwingDynamics()


@pytest.fixture(scope="module")
def K():
    return kn.model_constants(parameters_from_plant().as_array())


@pytest.fixture(scope="module")
def fast():
    return FastStepMap()


@pytest.fixture(scope="module")
def nominal(fast):
    return {c: nominal_state(c, fast.step, fast.controllers) for c in (1, 2)}


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-2 * np.pi, 2 * np.pi, (n, 5)), rng.normal(0.0, 4.0, (n, 5))


def test_dynamics_and_kinematics_match_multibody_plant(swing, K):
    Q, QD = random_states(1000, 0)
    worst = dict(D=0.0, H=0.0, p=0.0, J=0.0, v=0.0, a=0.0)
    for q, qd in zip(Q, QD):
        worst["D"] = max(worst["D"], np.abs(kn.mass_matrix(K, q) - swing.mass_matrix(q)).max())
        worst["H"] = max(worst["H"], np.abs(kn.bias(K, q, qd) - swing.bias(q, qd)).max()
                         / max(1.0, np.abs(swing.bias(q, qd)).max()))
        pts, P, J = swing.points(q), kn.points(K, q), kn.point_jacobians(K, q)
        V = kn.point_velocities(K, q, qd)
        for i, name in enumerate(POINT_NAMES):
            Jd = swing.point_jacobian(q, name)
            worst["p"] = max(worst["p"], np.abs(P[i] - pts[name]).max())
            worst["J"] = max(worst["J"], np.abs(J[i] - Jd).max())
            worst["v"] = max(worst["v"], np.abs(V[i] - Jd @ qd).max())
    for key, value in worst.items():
        assert value < 1e-10, (key, value)


def test_point_bias_acceleration_by_finite_difference(K):
    Q, QD = random_states(50, 1)
    for q, qd in zip(Q, QD):
        eps = 1e-6
        # d/dt (J q̇) at fixed q̇ along q̇: (J(q + eps q̇) - J(q - eps q̇)) q̇ / 2 eps
        Jp, Jm = kn.point_jacobians(K, q + eps * qd), kn.point_jacobians(K, q - eps * qd)
        fd = np.einsum("pij,j->pi", (Jp - Jm) / (2 * eps), qd)
        assert np.allclose(kn.point_bias_accelerations(K, q, qd), fd, atol=1e-5)


def test_closed_loop_matches_drake_controller(swing):
    from fivelink_drake.control.smc import SlidingModeController
    smc = SlidingModeController(CONTROLLERS, dynamics=swing)
    K = kn.model_constants(parameters_from_plant().as_array())
    rng = np.random.default_rng(2)
    for _ in range(200):
        x = np.r_[rng.uniform(-4, 4, 5), rng.normal(0, 3, 5)]
        cid, phase = int(rng.integers(1, 3)), int(rng.integers(0, 2))
        u = smc.torque(x, cid, phase)
        qdd = swing.accelerations(x[:5], x[5:], u)
        F = swing.ground_reaction(x[:5], x[5:], qdd)
        cp = CONTROLLERS[cid].as_array()
        xd = kn.closed_loop_rhs(x, K, cp, phase)
        uk, Fk = kn.closed_loop_aux(x, K, cp, phase)
        scale = max(1.0, np.abs(qdd).max())
        assert np.abs(xd[:5] - x[5:]).max() == 0
        assert np.abs(xd[5:] - qdd).max() < 1e-10 * scale
        assert np.abs(uk - u).max() < 1e-10 * max(1.0, np.abs(u).max())
        assert np.abs(Fk - F).max() < 1e-9 * max(1.0, np.abs(F).max())


def test_impact_matches_drake(swing, K):
    impact = ImpactModel(swing)
    Q, QD = random_states(200, 3)
    for q, qd in zip(Q, QD):
        x = np.r_[q, qd]
        ref = impact(x)
        xp, F, vt = kn.impact_alloc(K, x)
        scale = max(1.0, np.abs(ref.x_plus).max())
        assert np.abs(xp - ref.x_plus).max() < 1e-10 * scale
        assert np.abs(F - ref.impulse).max() < 1e-10 * max(1.0, np.abs(ref.impulse).max())
        assert np.abs(vt - ref.trailing_foot_velocity).max() < 1e-10 * max(1.0, np.abs(vt).max())


def test_nominal_gait_is_the_drake_one(nominal):
    # the Drake walker converges to q1 ≈ 212.73°, q̇1 ≈ -130.8°/s for controller 1
    x1 = nominal[1] / DEG
    assert abs(x1[0] - 212.73) < 0.05 and abs(x1[5] + 130.8) < 0.3
    x2 = nominal[2] / DEG
    assert 195 < x2[0] < 205 and -125 < x2[5] < -115


def test_parity_with_drake_walker(fast, nominal):
    """A handful of rows from real walks against `Walker.step` at accuracy 1e-6."""
    from fivelink_drake.sim.walker import Walker, WalkerOptions
    walker = Walker(options=WalkerOptions(accuracy=1e-6))
    rows = []
    x1, x2 = nominal[1], nominal[2]
    x1b = fast.step(x1, 2, -3.0).x_pre  # after a controller switch on a slope
    x2b = fast.step(x2, 1, 2.0).x_pre
    rows = [(x1, 1, 0.0), (x1, 1, -6.0), (x2, 2, 3.0), (x2, 2, -9.0), (x1b, 1, 1.5), (x2b, 2, -2.0),
            (x1, 1, 9.0)]
    X = np.array([r[0] for r in rows])
    C = np.array([r[1] for r in rows])
    S = np.array([r[2] for r in rows])
    res = fast.step_batch(X, C, S)
    for i, (x, c, s) in enumerate(rows):
        rec = walker.step(x, c, s)
        assert FAILURE_NAMES[res.codes[i]] == (rec.failure or "ok"), (i, rec.failure, res.codes[i])
        d = (res.x_end[i] - rec.x_end) / DEG
        assert np.abs(d[:5]).max() < 2e-3, (i, d)
        assert np.abs(d[5:]).max() < 2e-2, (i, d)
        dg, fd = rec.diagnostics, res.diagnostics(i)
        assert abs(fd.duration - dg.duration) < 1e-5
        assert abs(fd.length - dg.length) < 1e-5
        assert abs(fd.impulse_ratio - dg.impulse_ratio) < 1e-9
        assert abs(fd.liftoff_velocity - dg.liftoff_velocity) < 1e-9
        assert np.allclose(fd.peak_torque, dg.peak_torque, rtol=0.02)
        assert abs(fd.scuff_depth - dg.scuff_depth) < 1e-4


def test_step_record_type(fast, nominal):
    from fivelink_drake.records import StepRecord
    rec = fast.step(nominal[1], 1, 0.0)
    assert isinstance(rec, StepRecord) and rec.failure is None
    assert np.allclose(rec.x_pre, nominal[1], atol=1e-6)


def test_bad_inputs_raise(fast, nominal):
    x = nominal[1]
    with pytest.raises(ValueError, match="shape"):
        fast.step_batch(np.zeros((3, 9)), [1, 1, 1], [0, 0, 0])
    with pytest.raises(ValueError, match="shape"):
        fast.step_batch(np.zeros(10), [1], [0])
    with pytest.raises(ValueError, match="controllers must have shape"):
        fast.step_batch(x[None], [1, 2], [0])
    with pytest.raises(ValueError, match="unknown controller"):
        fast.step_batch(np.array([x, x]), [1, 3], [0, 0])
    with pytest.raises(ValueError, match="unknown controller"):
        fast.step_batch(x[None], [1.5], [0])
    with pytest.raises(ValueError, match="outside the supported range"):
        fast.step_batch(x[None], [1], [45.0])
    with pytest.raises(ValueError, match="outside the supported range"):
        fast.step_batch(x[None], [1], [np.nan])
    with pytest.raises(ValueError, match="slopes_deg must have shape"):
        fast.step_batch(x[None], [1], [0.0, 1.0])
    with pytest.raises(ValueError):
        fast.step(np.r_[x[:9], np.nan], 1, 0.0)  # single-state API refuses non-finite states


def test_non_finite_rows_get_invalid_state(fast, nominal):
    x = nominal[1]
    X = np.array([x, x, x, x])
    X[1, 3] = np.nan
    X[2, 7] = np.inf
    res = fast.step_batch(X, [1, 1, 2, 2], [0.0, 0.0, 0.0, 0.0])
    assert [FAILURE_NAMES[c] for c in res.codes] == ["ok", "invalid_state", "invalid_state", "ok"]
    assert np.all(np.isnan(res.x_next[1:3]))
    assert np.all(np.isfinite(res.x_next[[0, 3]]))


def test_wild_state_fails_cleanly(fast, nominal):
    x = nominal[1].copy()
    x[5:] = [50.0, -80.0, 60.0, 90.0, -40.0]  # absurd rates: must end with a code, not hang/NaN
    res = fast.step_batch(np.array([x, nominal[2] + [0, 0, 0, 0, 1.5, 0, 0, 0, 0, 0]]), [1, 2], [0.0, 0.0])
    assert np.all(res.codes != 0)
    assert np.all(np.isnan(res.x_next))


def test_rows_roundtrip(tmp_path, fast, nominal):
    x = nominal[2] / DEG
    path = tmp_path / "rows.csv"
    path.write_text("controller,slope_deg,q1,q2,q3,q4,q5,qd1,qd2,qd3,qd4,qd5\n"
                    + "2,1.0," + ",".join(str(float(v)) for v in x) + "\n"
                    + "1,0,nan," + ",".join(str(float(v)) for v in x[1:]) + "\n")
    X, C, S = read_rows(path)
    assert X.shape == (2, 10) and C.tolist() == [2, 1] and S.tolist() == [1.0, 0.0]
    res = fast.step_batch(X, C, S)
    for ext in (".csv", ".npy"):
        out = tmp_path / f"out{ext}"
        write_results(out, res)
        assert out.stat().st_size > 0
    np.save(tmp_path / "rows.npy", np.c_[C, S, X / DEG])
    X2, C2, S2 = read_rows(tmp_path / "rows.npy")
    assert np.array_equal(C2, C) and np.allclose(X2[0], X[0])
    bad = tmp_path / "bad.csv"
    bad.write_text("1,0,1,2,3\n")
    with pytest.raises(ValueError, match="expected 12 fields"):
        read_rows(bad)
    bad.write_text("1.5,0" + ",0" * 10 + "\n")
    with pytest.raises(ValueError, match="integer"):
        read_rows(bad)
    with pytest.raises(ValueError, match="does not exist"):
        read_rows(tmp_path / "missing.csv")
    with pytest.raises(ValueError, match="extension"):
        read_rows(path.with_suffix(".txt")) if path.with_suffix(".txt").write_text("x") else None


def test_ramp_rows_do_not_depend_on_foot_world(fast, nominal):
    """Ramp rows: the height-field arguments leave the ramp-only arithmetic untouched (bit for bit)."""
    X = np.array([nominal[1], nominal[2], nominal[1], nominal[2]])
    C, S = [1, 2, 2, 1], [0.0, -4.0, 3.0, 7.5]
    base = fast.step_batch(X, C, S)
    feet = np.array([[0.3, -0.2], [12.0, 1.5], [-4.0, 0.0], [1e3, -7.0]])
    for kw in (dict(foot_world=feet), dict(foot_world=feet, sine_terms=np.zeros((0, 2))),
               dict(foot_world=feet, ground_z=feet[:, 1]), dict(foot_world=feet, sine_terms=[[0.0, 9.0]])):
        r = fast.step_batch(X, C, S, **kw)
        for name in ("x_next", "x_end", "codes", "duration", "peak_torque", "max_friction_ratio", "min_normal_force",
                     "impulse_ratio", "liftoff_velocity", "scuff_depth", "rhs_evals"):
            assert np.array_equal(getattr(r, name), getattr(base, name), equal_nan=True), (kw, name)


def test_sine_ground_rows(fast, nominal):
    from fivelink_drake.model.terrain import SINE_TERMS, SineTerrain
    terrain = SineTerrain()
    X = np.array([nominal[1], nominal[2], nominal[1]])
    xf = np.array([0.0, 0.37, 2.1])
    feet = np.c_[xf, [terrain.h(v) for v in xf]]
    r = fast.step_batch(X, [1, 2, 1], [0.0, 0.0, 2.0], foot_world=feet, sine_terms=SINE_TERMS,
                        ground_z=[0.0, 0.0, 0.0])
    assert np.all(r.codes == 0)
    # touchdown on h(x) = tan(s) (x - x_f) + Σ a sin(w x) (ground_z = 0 is eq. 11 itself for s = 0)
    for i, s in enumerate([0.0, 0.0, 2.0]):
        p = kn.points(fast.K, r.x_next[i, :5])[5]
        x, z = feet[i, 0] + p[0], feet[i, 1] + p[1]
        assert abs(z - (np.tan(np.radians(s)) * (x - feet[i, 0]) + terrain.h(x))) < 1e-9
    # the default ground_z puts the stance foot on the ground: the same as ground_z = 0 here
    r2 = fast.step_batch(X, [1, 2, 1], [0.0, 0.0, 2.0], foot_world=feet, sine_terms=SINE_TERMS)
    assert np.abs(r2.x_next - r.x_next).max() < 1e-9
    # and a sine ground is not the ramp
    flat = fast.step_batch(X, [1, 2, 1], [0.0, 0.0, 2.0])
    assert np.abs(flat.x_next - r.x_next).max() > 1e-5
    # diagnostics use the local slope at the stance foot: the impact's liftoff velocity changes
    assert abs(r.liftoff_velocity[1] - flat.liftoff_velocity[1]) > 1e-6


def test_bad_ground_inputs_raise(fast, nominal):
    x = nominal[1][None]
    with pytest.raises(ValueError, match="sine_terms must have shape"):
        fast.step_batch(x, [1], [0.0], sine_terms=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="sine_terms must be finite"):
        fast.step_batch(x, [1], [0.0], sine_terms=[[np.nan, 1.0]])
    with pytest.raises(ValueError, match="foot_world must have shape"):
        fast.step_batch(x, [1], [0.0], foot_world=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="foot_world must be finite"):
        fast.step_batch(x, [1], [0.0], foot_world=[[np.inf, 0.0]])
    with pytest.raises(ValueError, match="ground_z must have shape"):
        fast.step_batch(x, [1], [0.0], ground_z=[0.0, 1.0])


# --- the multirate integrator ----------------------------------------------------------------------
def _closed_loop_reference(K, cp, x0, T, phase=0):
    """The full 10-state closed loop (`closed_loop_rhs`) by scipy's DOP853, tight, dense on [0, T]."""
    from scipy.integrate import solve_ivp
    return solve_ivp(lambda _t, y: kn.closed_loop_rhs(y, K, cp, phase), (0.0, T), x0, method="DOP853",
                     rtol=1e-11, atol=1e-11, dense_output=True).sol


def test_decoupled_outputs_follow_the_full_closed_loop(fast, nominal):
    """The multirate scheme integrates qc apart (each output's (e, σ) ODE) and q1 from the zero
    dynamics in momentum form; along a swing phase both must follow the full closed loop's
    trajectory (no events: a fixed stretch, phase 0)."""
    from fivelink_drake.fast.integrate import MULTIRATE, NWORK, advance
    K, h = fast.K, float(fast.h[0])
    assert fast.method == "multirate"
    for cid, slope_state in ((1, nominal[1]), (2, fast.step(nominal[2], 1, 3.0).x_pre)):
        cp = fast.CP[fast.ids.index(cid)]
        x0, _, _ = kn.impact_alloc(K, slope_state)
        n = int(round(0.2 / h))
        sol = _closed_loop_reference(K, cp, x0, n * h)
        x, out, ws, aux = x0.copy(), np.empty(10), np.empty((NWORK, 10)), np.empty(6)
        worst_q = worst_qd = 0.0
        for j in range(n):
            advance(MULTIRATE, x, h, K, cp, 0, out, ws, aux)
            x[:] = out
            d = (x - sol((j + 1) * h)) / DEG
            worst_q, worst_qd = max(worst_q, np.abs(d[:5]).max()), max(worst_qd, np.abs(d[5:]).max())
        # qc and q1 along the whole stretch, inside the step map's 2e-3°, 2e-2 °/s targets
        assert worst_q < 2e-4 and worst_qd < 1.5e-2, (cid, worst_q, worst_qd)


def test_multirate_matches_rk4_at_a_tiny_step(fast):
    """End states of real rows (both controllers, slopes -10…10): the default multirate map
    against RK4 at h = 5e-5 s, outcomes equal and pre-impact states within the targets."""
    from fivelink_drake.fast.stepmap import walk_rows
    X, C, _ = walk_rows(48, fast, seed=4)
    S = np.random.default_rng(4).uniform(-10.0, 10.0, len(C))
    r = fast.step_batch(X, C, S)
    ref = FastStepMap(method="rk4", h=5e-5).step_batch(X, C, S)
    assert np.array_equal(r.codes, ref.codes)
    ok = r.codes == 0
    assert ok.sum() > 40
    d = (r.x_next[ok] - ref.x_next[ok]) / DEG
    assert np.abs(d[:, :5]).max() < 2e-3 and np.abs(d[:, 5:]).max() < 2e-2
    assert np.abs(r.duration - ref.duration).max() < 1e-3
    assert np.mean(r.rhs_evals) < np.mean(ref.rhs_evals) / 40  # evaluations of the robot's terms


def test_against_dop853_reference(fast, nominal):
    """One row per controller against `reference_step` (scipy DOP853, rtol = atol = 1e-12), for
    the default method and for RK4 (kept selectable): outcome and the 2e-3°, 2e-2 °/s targets."""
    from fivelink_drake.fast.stepmap import reference_step
    rk4 = FastStepMap(method="rk4")
    for cid, x, s in ((1, nominal[1], -7.0), (2, fast.step(nominal[2], 1, 3.0).x_pre, 8.5)):
        code, xe, dur = reference_step(x, fast.CP[fast.ids.index(cid)], s, fast.K)
        for engine in (fast, rk4):
            r = engine.step_batch(x[None], [cid], [s])
            assert r.codes[0] == code
            d = (r.x_end[0] - xe) / DEG
            assert np.abs(d[:5]).max() < 2e-3 and np.abs(d[5:]).max() < 2e-2, (engine.method, cid, d)


def test_method_choice(nominal):
    with pytest.raises(ValueError, match="unknown method"):
        FastStepMap(method="euler")
    r4 = FastStepMap(method="rk4")
    assert r4.method == "rk4" and np.all(r4.h == 5e-4)
    rec = r4.step(nominal[1], 1, 0.0)  # nominal[1] is the default map's fixed point, near RK4's
    d = (rec.x_pre - nominal[1]) / DEG
    assert rec.failure is None and np.abs(d[:5]).max() < 2e-3 and np.abs(d[5:]).max() < 2e-2, d


def test_carried_terms_are_the_recomputed_ones(fast, nominal):
    """A swing phase carries each state's sines, cosines and momentum terms from the advance that
    made it to the evaluations at it (`closed_loop.store_terms`); along 150 multirate steps
    the carried path equals the one that recomputes them at every call, bit for bit (the state,
    the guards and the closed loop's ẋ and torques)."""
    from fivelink_drake.fast.closed_loop import NTERMS, closed_loop_trig, forget_terms, state_trig
    from fivelink_drake.fast.guards import NG, guards_h, guards_trig
    from fivelink_drake.fast.integrate import MULTIRATE, NWORK, advance, advance_terms
    K, h = fast.K, float(fast.h[0])
    cp = fast.CP[fast.ids.index(2)]
    x0, _, _ = kn.impact_alloc(K, fast.step(nominal[2], 1, 3.0).x_pre)
    xa, xb, out, ws, aux = x0.copy(), x0.copy(), np.empty(10), np.empty((NWORK, 10)), np.empty(6)
    tci, tco = np.empty(NTERMS), np.empty(NTERMS)
    forget_terms(tci)
    ga, gb, xda, xdb, auxb = np.empty(NG), np.empty(NG), np.empty(10), np.empty(10), np.empty(6)
    for _ in range(150):
        advance(MULTIRATE, xa, h, K, cp, 0, out, ws, aux)
        xa[:] = out
        advance_terms(MULTIRATE, xb, h, K, cp, 0, out, ws, aux, tci, tco)
        xb[:] = out
        tci[:] = tco
        assert np.array_equal(xa, xb)
        kn.closed_loop(xa, K, cp, 0, xda, aux, True)
        s, c = state_trig(xb, tci)
        closed_loop_trig(xb, s, c, K, cp, 0, xdb, auxb, True)
        assert np.array_equal(xda, xdb) and np.array_equal(aux, auxb)
        assert guards_h(xa, K, 0.05, 0.0, 0.0, np.zeros((0, 2)), 0, True, ga) == \
            guards_trig(xb, s, c, K, 0.05, 0.0, 0.0, np.zeros((0, 2)), 0, True, gb)
        assert np.array_equal(ga, gb)


@pytest.mark.parametrize("sep, name", [(";", "semicolons"), ("\t", "tabs")])
@pytest.mark.parametrize("header", [True, False])
def test_a_rows_file_with_another_delimiter_says_so(tmp_path, sep, name, header):
    """A CSV saved with ';' (decimal-comma locales) or tabs: the delimiter is named, not 'no rows'
    (without a header the one-field line was taken for a header) nor '12 fields, got 1'."""
    path = tmp_path / "rows.csv"
    row = sep.join(["1", "0", "212.73", "267.5", "0", "0", "-60.1", "-130.8", "0", "0.24", "0.05", "0.5"])
    path.write_text((sep.join(["controller", "slope_deg"] + [f"q{i}" for i in range(1, 6)]
                              + [f"qd{i}" for i in range(1, 6)]) + "\n" if header else "") + row + "\n")
    with pytest.raises(ValueError, match=f"rows.csv:1: fields separated by {name}: the rows file must be comma-separated"):
        read_rows(path)
