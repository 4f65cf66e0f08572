"""Monte Carlo (chain and full simulation), `analyze`, and the chain against simulation."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import scipy.sparse as sp

from fivelink_drake.analysis.chain.markov import expected_steps
from fivelink_drake.analysis.chain.lives import LifeTable, chain_lives
from fivelink_drake.analysis.truth.montecarlo import SlopeSampler, controller_chooser, simulate_lives


def _random_chain(n=40, seed=3, fail=0.05):
    rng = np.random.default_rng(seed)
    T = rng.random((n + 1, n + 1)) * (rng.random((n + 1, n + 1)) < 0.2)
    T[:n, n] = fail * rng.random(n)
    T[n] = 0
    T[n, n] = 1
    T[:n] /= T[:n].sum(axis=1, keepdims=True)
    return sp.csr_matrix(T)


def test_chain_monte_carlo_agrees_with_exact_solve():
    T = _random_chain()
    m = expected_steps(T)
    for start in (0, 7):
        s = chain_lives(T, start, 20000, seed=1).summary()
        assert s["censored"] == 0 and s["ci95"][0] <= m[start] <= s["ci95"][1], (s, m[start])
    p = np.full(40, 1 / 40)
    s = chain_lives(T, p, 20000, seed=2).summary()
    assert s["ci95"][0] <= p @ m <= s["ci95"][1]


def test_censoring_uses_the_exponential_estimator():
    # geometric lives, P(fail) = 0.01 per step: mean 100; censor at 50 steps
    T = sp.csr_matrix(np.array([[0.99, 0.01], [0.0, 1.0]]))
    table = chain_lives(T, 0, 4000, seed=0, max_steps=50)
    s = table.summary()
    assert s["censored"] > 1000 and s["estimator"].startswith("exponential")
    assert s["ci95"][0] <= 100 <= s["ci95"][1]
    naive = float(np.mean(table.lengths[~table.censored]))
    assert naive < 30  # averaging only the finished lives is biased low (the trap)


def test_life_table_residual_and_survival():
    t = LifeTable(np.array([1, 5, 12, 20]), np.zeros(4, bool), {})
    mean, _, n = t.mean_ci(burn_in=10)
    assert n == 2 and mean == pytest.approx(6.0)
    np.testing.assert_allclose(t.survival(np.array([0, 5, 19])), [1.0, 0.5, 0.25])


def test_slope_sampler_rounds_to_columns_and_checks_input():
    s = SlopeSampler(0.3, 2.0, (-2.0, 0.0, 2.0)).draw(np.random.default_rng(0), 1000)
    assert set(np.unique(s)) <= {-2.0, 0.0, 2.0}
    with pytest.raises(ValueError, match="sigma >= 0"):
        SlopeSampler(0.0, -1.0)
    with pytest.raises(ValueError, match="unknown controller"):
        controller_chooser("3", (1, 2))


@pytest.fixture(scope="module")
def nominal2():
    from fivelink_drake.fast.stepmap import FastStepMap
    from fivelink_drake.nominal import nominal_state
    fast = FastStepMap()
    return nominal_state(2, fast.step, fast.controllers)


def test_simulation_is_seeded_and_independent_of_batch_size(nominal2):
    a = simulate_lives(nominal2, 24, SlopeSampler(6.0, 1.5), 2, walkers=24, seed=5)
    b = simulate_lives(nominal2, 24, SlopeSampler(6.0, 1.5), 2, walkers=7, seed=5)
    np.testing.assert_array_equal(a.lengths, b.lengths)
    assert a.failures == 24 and sum(a.causes.values()) == 24
    c = simulate_lives(nominal2, 24, SlopeSampler(6.0, 1.5), 2, walkers=24, seed=6)
    assert not np.array_equal(a.lengths, c.lengths)


def test_max_steps_censors_a_life(nominal2):
    t = simulate_lives(nominal2, 4, SlopeSampler(0.0, 0.0), 2, walkers=4, max_steps=3)
    assert t.censored.all() and (t.lengths == 3).all()


def run(*args):
    return subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *args], capture_output=True, text=True)


def test_ci_mesh_chain_agrees_with_simulation(ci_mesh):
    """The CI mesh's chain against a seeded simulation of the same question (its slope columns,
    its failure set, from the nominal state); tolerance stated: 25% (the CI mesh is coarse)."""
    from fivelink_drake.analysis.questions.question import analyze
    from fivelink_drake.analysis.questions.mesh import Mesh
    from fivelink_drake.analysis.truth.montecarlo import run_question
    mesh = Mesh.load(ci_mesh)
    a = analyze(mesh, "2", 5.0, 1.5)
    sim = run_question("2", 5.0, 1.5, 300, mesh=mesh, seed=0)
    assert sim["failures"] == 300
    assert abs(a["steps_exact_nominal"] - sim["mean"]) / sim["mean"] < 0.25, (a, sim)


def test_analyze_cli_json_and_bad_input(ci_mesh):
    r = run("analyze", str(ci_mesh), "--controller", "2", "--mu", "0", "--sigma", "3", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("lambda2", "steps_eq15", "steps_exact_nominal", "steps_exact_qsd", "points"):
        assert key in out
    assert out["steps_exact_qsd"] == pytest.approx(out["steps_eq15"], rel=1e-3)
    r = run("analyze", str(ci_mesh), "--controller", "random", "--mu", "0", "--sigma", "0", "--json")
    assert r.returncode == 0 and "Warning" not in r.stderr, r.stderr
    zero = json.loads(r.stdout)
    assert zero["lambda2"] <= 1 and (zero["steps_exact_nominal"] is None or zero["steps_exact_nominal"] >= 1)
    for args, needle in ((("--sigma", "-1"), "--sigma: -1 is outside the allowed range"), (("--mu", "20"), "outside the mesh's slopes"),
                         (("--controller", "3"), "not in this mesh")):
        r = run("analyze", str(ci_mesh), *args)
        assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr, r.stderr
    r = run("analyze", str(ci_mesh), "--mu", "11", "--sigma", "1")
    assert r.returncode == 0 and "warning" in r.stderr and "outside" in r.stderr


def test_montecarlo_cli(ci_mesh):
    r = run("montecarlo", "--controller", "2", "--mu", "0", "--sigma", "3", "--mesh", str(ci_mesh),
            "--lives", "500", "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("mean", "ci95", "median", "lives", "causes", "residual_mean", "steps_per_s"):
        assert key in out
    r = run("montecarlo", "--controller", "2", "--mu", "6", "--sigma", "1.5", "--lives", "20", "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["failures"] == 20
    for args, needle in ((("--sigma", "-2"), "--sigma: -2 is outside the allowed range"), (("--controller", "7"), "unknown controller"),
                         (("--start", "qsd"), "needs a mesh"), (("--start", "1,2"), "10 comma-separated"),
                         (("--mesh", str(ci_mesh), "--controller", "9"), "not in this mesh")):
        r = run("montecarlo", "--lives", "5", "--quiet", *args)
        assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)


def test_process_executor_gives_the_same_lives(nominal2):
    from fivelink_drake.analysis.executors import make_executor
    serial = simulate_lives(nominal2, 10, SlopeSampler(6.0, 1.5), 2, walkers=10, seed=4)
    ex = make_executor("process", 2)
    try:
        pooled = simulate_lives(nominal2, 10, SlopeSampler(6.0, 1.5), 2, seed=4, executor=ex, chunk=3)
    finally:
        ex.close()
    np.testing.assert_array_equal(serial.lengths, pooled.lengths)
    assert serial.causes == pooled.causes


def test_questions_in_one_pool_each_get_the_lives_of_their_own_run(nominal2):
    """`simulate_many` (validate's pool): two questions' lives in chunks sized by a prediction
    (several chunks each), run on two worker processes, give each question the `LifeTable` of
    its own serial run, and report each job once as it ends."""
    from fivelink_drake.analysis.executors import make_executor
    from fivelink_drake.analysis.truth.montecarlo import simulate_many
    jobs = [dict(starts=np.broadcast_to(nominal2, (n, 10)), lives=n, slopes=SlopeSampler(mu, 1.5), controller=2,
                 ids=(1, 2), check_liftoff=False, max_steps=40, walkers=512, seed=seed, model=None,
                 controller_set=None, gaps=None) for n, mu, seed in ((12, 6.0, 4), (7, 5.0, 1))]
    seen = []
    ex = make_executor("process", 2)
    try:
        pooled = simulate_many(ex, jobs, predicted=[8.0, 20.0], tasks_per_worker=3, done=lambda k, t: seen.append(k))
    finally:
        ex.close()
    assert sorted(seen) == [0, 1]
    for job, table in zip(jobs, pooled):
        alone = simulate_lives(**job)
        np.testing.assert_array_equal(alone.lengths, table.lengths)
        np.testing.assert_array_equal(alone.censored, table.censored)
        assert (alone.causes, alone.steps) == (table.causes, table.steps)


class _InlineExecutor:
    """Runs the tasks in this process (nothing pickled) and keeps their arguments."""

    name, workers = "inline", 1

    def __init__(self):
        self.args = []

    def run(self, tasks, fn):
        for key, args in tasks:
            self.args.append(args)
            yield key, fn(*args)


class _CountedPolicy:
    """Controller 2 always; counts how often it is pickled."""

    pickled = 0

    def __call__(self, rng, x, slope):
        return 2

    def __reduce__(self):
        type(self).pickled += 1
        return (_CountedPolicy, ())


def test_a_pooled_run_sends_the_job_question_job_builds(nominal2):
    """`simulate_lives` on an executor and `question_job` build their jobs with one constructor:
    the same fields, each a `simulate_lives` argument, and the pooled run's lives are the run's."""
    import inspect

    from fivelink_drake.analysis.truth.montecarlo import question_job
    ex = _InlineExecutor()
    pooled = simulate_lives(nominal2, 5, SlopeSampler(6.0, 1.5), 2, max_steps=30, seed=4, executor=ex, chunk=2)
    assert len(ex.args) == 3
    sent = ex.args[0][0]
    job = question_job(2, 6.0, 1.5, 5, max_steps=30, seed=4)
    assert set(sent) == set(job) <= set(inspect.signature(simulate_lives).parameters)
    np.testing.assert_array_equal(simulate_lives(**job).lengths, pooled.lengths)


def test_a_callable_controller_is_checked_once_however_many_jobs_share_it(nominal2):
    """`simulate_many` pickles each distinct callable controller once to check it (not once per
    job), and refuses an unpicklable one in one line."""
    from fivelink_drake.analysis.truth.montecarlo import life_job, simulate_many
    policy, other = _CountedPolicy(), _CountedPolicy()
    jobs = [life_job(np.broadcast_to(nominal2, (3, 10)), 3, SlopeSampler(6.0, 1.5), c, (1, 2), False, 20, 8, seed,
                     None, None, None) for seed, c in enumerate((policy, policy, policy, other))]
    _CountedPolicy.pickled = 0
    tables = simulate_many(_InlineExecutor(), jobs, chunk=1)
    assert _CountedPolicy.pickled == 2 and len(tables) == 4
    bad = dict(jobs[0], controller=lambda rng, x, slope: 2)
    with pytest.raises(ValueError, match="not picklable"):
        simulate_many(_InlineExecutor(), [bad])


def test_a_chain_life_steps_where_a_search_over_all_keys_sends_it():
    """`chain_lives`' compiled step (bisection in the state's own row) sends every life where
    np.searchsorted over all the sampler's keys does: random chains with rows of tiny entries
    (cumulative sums rounding at 1) and an empty row (the fallback search)."""
    from fivelink_drake.analysis.chain.lives import _row_sampler, compiled_walk
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(2, 50))
        D = rng.random((n + 1, n + 1)) * (rng.random((n + 1, n + 1)) < 0.3)
        D[rng.random(n + 1) < 0.3] *= 1e-17
        D[:, -1] += 0.02
        D[-1], D[int(rng.integers(n))] = 0.0, 0.0
        D[-1, -1] = 1.0
        keys, cols, indptr = _row_sampler(sp.csr_matrix(D))
        assert np.all(np.diff(keys) >= 0)
        state, u = rng.integers(0, n, 500), rng.random(500)
        want = cols[np.searchsorted(keys, state + u, side="right")]
        compiled_walk()(keys, cols, indptr, state, np.zeros(500, np.int64), np.arange(500), u, n, 10**6,
                        np.ones(n + 1, bool))
        np.testing.assert_array_equal(state, want)


def test_chain_life_in_a_closed_class_is_infinite():
    # state 1 never fails: a life that reaches it never ends; the chain MC must say so (not loop)
    T = sp.csr_matrix(np.array([[0.0, 0.5, 0.5], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    s = chain_lives(T, 0, 1000, seed=0).summary()
    assert s["mean"] == math.inf and s["censored"] > 300


def test_validation_rows_and_truth_reuse(ci_mesh, tmp_path):
    """`make validate`'s machinery on the CI mesh: a fixed controller and a policy, the chain's
    answers beside the simulation, the outputs written, and the simulations reused by --truth
    (the second run simulates nothing new: same lives and step counts)."""
    from fivelink_drake.analysis.questions.mesh import Mesh
    from fivelink_drake.analysis.truth.validation import load_truth, run_validation
    mesh = Mesh.load(ci_mesh)
    cases = [("2", 5.0, 1.5), ("simple", 5.0, 1.5)]
    rows = run_validation(mesh, tmp_path / "a", cases, budget_steps=2000, continuous=False, log=lambda *_: None)
    assert {(r["controller"], r["mu"], r["sigma"]) for r in rows} == set(cases)
    for r in rows:
        assert r["sim_nominal_ci95"][0] <= r["sim_nominal"] <= r["sim_nominal_ci95"][1]
        assert math.isfinite(r["err_exact"]) and r["lives"] >= 30
    for name in ("validation.json", "validation.md", "validation.png"):
        assert (tmp_path / "a" / name).stat().st_size > 0
    truth = load_truth(tmp_path / "a" / "validation.json")
    again = run_validation(mesh, tmp_path / "b", cases, budget_steps=2000, continuous=False,
                           log=lambda *_: None, truth=truth)
    assert [(r["sim_nominal"], r["sim_steps"]) for r in again] == [(r["sim_nominal"], r["sim_steps"]) for r in rows]


def test_truth_key_reuse_is_limited_to_mesh_independent_questions():
    """A simulated truth is reused across meshes of the same slope columns and failure set —
    but not for the optimal policy, whose table (and so whose simulation) belongs to its mesh."""
    from fivelink_drake.analysis.questions.mesh import Mesh
    from fivelink_drake.analysis.truth.validation import truth_key
    arrays = {"columns": np.array([[1, -1.0], [1, 0.0], [2, -1.0], [2, 0.0]])}
    a = Mesh(arrays, {"config": {"check_liftoff": False}, "checksum": "aaa"})
    b = Mesh(arrays, {"config": {"check_liftoff": False}, "checksum": "bbb"})
    assert truth_key(a, ("2", 4.0, 2.0), 0, 10) == truth_key(b, ("2", 4.0, 2.0), 0, 10)
    assert truth_key(a, ("simple", 4.0, 2.0), 0, 10) == truth_key(b, ("simple", 4.0, 2.0), 0, 10)
    assert truth_key(a, ("optimal", 4.0, 2.0), 0, 10) != truth_key(b, ("optimal", 4.0, 2.0), 0, 10)
    c = Mesh(arrays, {"config": {"check_liftoff": True}, "checksum": "aaa"})
    assert truth_key(a, ("2", 4.0, 2.0), 0, 10) != truth_key(c, ("2", 4.0, 2.0), 0, 10)


def test_json_ready_turns_every_non_finite_number_into_null():
    import json
    from fivelink_drake.analysis.mesh.artifact import json_ready
    obj = {"a": -math.inf, "b": [math.inf, np.float64("nan"), np.float32(2.5)], "c": np.array([1.0, -np.inf])}
    assert json.loads(json.dumps(json_ready(obj))) == {"a": None, "b": [None, None, 2.5], "c": [1.0, None]}


def test_truth_with_an_unbounded_interval_reads_back(tmp_path):
    """A validation.json whose interval had no bound (written as null) is reused as an
    unbounded interval, and printed as ± ∞ (it used to fail on None - None)."""
    import json
    from fivelink_drake.analysis.truth.validation import _fmt, load_truth
    path = tmp_path / "validation.json"
    path.write_text(json.dumps({"rows": [{"truth_key": "k", "sim_residual": 2.0, "sim_residual_ci95": [None, None],
                                          "sim_nominal": None}]}))
    truth = load_truth(path)["k"]
    assert truth["sim_residual_ci95"] == [-math.inf, math.inf] and math.isnan(truth["sim_nominal"])
    assert _fmt(truth["sim_residual"], truth["sim_residual_ci95"]) == "2 ± ∞"
