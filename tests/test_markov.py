"""Markov chain of a mesh: slope binning, λ2, exact expected steps — two ways that must agree."""
import numpy as np
import pytest

from fivelink_drake.analysis.chain.markov import (expected_steps, metastable_steps, quasi_stationary,
                                            slope_probabilities, transition_matrix)


def test_slope_bins_follow_eq14_rounding():
    p = slope_probabilities(np.arange(-10, 11), 0.0, 1.0)
    assert p.sum() == pytest.approx(1.0)
    assert p[10] == pytest.approx(0.3829, abs=1e-4)  # P(|s| < 0.5) for N(0, 1)
    p = slope_probabilities([-2, 0, 2], 5.0, 1.0)  # tails go to the end column
    assert p[2] == pytest.approx(1.0 - 3.167e-5, abs=1e-7)  # P(s > 1) for N(5, 1)
    with pytest.raises(ValueError):
        slope_probabilities([0], 0, -1)


def _toy_mesh():
    """3 points, 1 controller, 2 slopes; failure index 3."""
    M = np.array([[1, 3], [2, 0], [0, 1]], np.int32)
    return {"M": M, "columns": np.array([[1, -1.0], [1, 1.0]])}


def test_toy_chain_exact_and_eigen_agree():
    mesh = _toy_mesh()
    T = transition_matrix(mesh, 1, 0.0, 1.0)
    p = slope_probabilities([-1, 1], 0.0, 1.0)
    assert T.shape == (4, 4) and np.allclose(T.sum(axis=1), 1)
    assert T[0, 3] == pytest.approx(p[1])
    m = expected_steps(T)
    Q = T[:3, :3].toarray()
    np.testing.assert_allclose(m, np.linalg.solve(np.eye(3) - Q, np.ones(3)))
    lam, n = metastable_steps(T)
    assert lam == pytest.approx(np.max(np.abs(np.linalg.eigvals(Q))))
    # from the quasi-stationary distribution, failure is geometric: mean exactly 1/(1-λ2)
    assert quasi_stationary(T) @ m == pytest.approx(n, rel=1e-9)


def test_large_random_chain_sparse_paths_agree():
    rng = np.random.default_rng(0)
    n, cols = 500, 5
    M = rng.integers(0, n, (n, cols)).astype(np.int32)
    M[rng.random((n, cols)) < 0.01] = n
    mesh = {"M": M, "columns": np.column_stack([np.ones(cols), np.arange(cols) - 2.0])}
    T = transition_matrix(mesh, 1, 0.3, 1.2)
    lam, nsteps = metastable_steps(T)
    dense = np.max(np.abs(np.linalg.eigvals(T[:n, :n].toarray())))
    assert lam == pytest.approx(dense, rel=1e-9)
    assert quasi_stationary(T) @ expected_steps(T) == pytest.approx(nsteps, rel=1e-6)


def test_never_failing_state_is_infinite():
    mesh = {"M": np.array([[0], [1]], np.int32), "columns": np.array([[1, 0.0]])}
    mesh["M"][1, 0] = 2
    m = expected_steps(transition_matrix(mesh, 1, 0, 1))
    assert m[0] == np.inf and m[1] == pytest.approx(1.0)


def test_unclosed_mesh_and_unknown_controller_refused():
    mesh = _toy_mesh()
    with pytest.raises(ValueError, match="controller 2"):
        transition_matrix(mesh, 2, 0, 1)
    mesh["M"] = mesh["M"].copy()
    mesh["M"][0, 0] = -1
    with pytest.raises(ValueError, match="not closed"):
        transition_matrix(mesh, 1, 0, 1)


def test_perron_gives_the_same_digits_every_call():
    """λ2 and the QSD of a chain above the dense-solver size come out bit-identical on every call
    (ARPACK's default start vector is random; a guided mesh's selection depends on these digits)."""
    from fivelink_drake.analysis.chain.markov import chain_from_weights, perron
    rng = np.random.default_rng(0)
    n = 400
    T = chain_from_weights(rng.integers(0, n + 1, size=(n, 5)), np.full((n, 5), 0.2))
    (lam_a, q_a), (lam_b, q_b) = perron(T), perron(T)
    assert lam_a == lam_b and np.array_equal(q_a, q_b)
    assert 0 < lam_a < 1 and q_a.sum() == pytest.approx(1.0) and q_a.min() >= 0


def test_iterative_solve_agrees_with_the_direct_one(monkeypatch):
    """Above DIRECT_MAX states the solves run BiCGSTAB on x ↦ x − γQx (I − γQ never formed):
    the same answers as SuperLU on the formed matrix, undiscounted and discounted — and the
    iterative answer is the one returned (the direct fallback is disabled while solving)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from fivelink_drake.analysis.chain.markov import DIRECT_MAX, chain_from_weights, solve, transient
    rng = np.random.default_rng(1)
    n = DIRECT_MAX + 500
    M = rng.integers(0, n, size=(n, 6))
    M[rng.random((n, 6)) < 0.02] = n
    Q = transient(chain_from_weights(M, np.full((n, 6), 1 / 6)))
    b = rng.random(n)
    direct = {gamma: spla.spsolve((sp.identity(n, format="csc") - gamma * Q).tocsc(), b) for gamma in (1.0, 0.999)}

    def no_direct(*args, **kwargs):
        raise AssertionError("the iterative solve fell back to SuperLU")
    monkeypatch.setattr(spla, "spsolve", no_direct)
    for gamma in (1.0, 0.999):
        assert np.allclose(solve(Q, b, gamma), direct[gamma], rtol=1e-8, atol=0)


def test_restrict_is_the_submatrix():
    """`restrict` (row selection and relabelled columns) equals T[idx][:, idx], for a closed set
    (the reachable one) and for a set with edges leaving it (dropped)."""
    from fivelink_drake.analysis.chain.markov import chain_from_weights, reachable_from, restrict
    rng = np.random.default_rng(2)
    n = 300
    M = rng.integers(0, n + 1, size=(n, 4))
    M[:50] = rng.integers(0, 50, size=(50, 4))  # points 0..49 reach only each other
    T = chain_from_weights(M, np.full((n, 4), 0.25))
    for keep in (reachable_from(T, 3), np.sort(rng.choice(n, 120, replace=False))):
        idx = np.r_[keep, n]
        R = restrict(T, keep)
        assert R.shape == (len(idx), len(idx))
        assert np.array_equal(R.toarray(), T[idx][:, idx].toarray())
    assert len(reachable_from(T, 3)) <= 50


def _same_csr(A, B) -> bool:
    return (A.shape == B.shape and np.array_equal(A.indptr, B.indptr) and np.array_equal(A.indices, B.indices)
            and np.array_equal(A.data, B.data))


@pytest.mark.parametrize("weights", ["broadcast", "per-row"])
def test_direct_reachable_chain_is_the_restricted_one_entry_for_entry(weights):
    """`analyze`'s fast path — `reachable_points` over M's successor lists, the chain built on
    those points, `transient` without the slice — gives bit for bit what the reference path
    (the full chain, `reachable_from`, `restrict`, T[:-1, :-1]) gives, duplicates and zero
    weights included; on a set that is not closed, the same matrix to rounding."""
    from fivelink_drake.analysis.chain.markov import (chain_from_weights, reachable_from, reachable_points, restrict,
                                                transient)
    rng = np.random.default_rng(5)
    n, k = 400, 6
    M = rng.integers(0, n + 1, size=(n, k)).astype(np.int32)
    M[:60] = rng.integers(0, 60, size=(60, k))  # 0..59 reach only each other (and never fail)
    M[100:110, :3] = 105  # duplicates within rows
    w = np.array([0.3, 0.0, 0.2, 0.1, 0.4, 0.0])  # zero weights: no edge
    W = np.broadcast_to(w, M.shape) if weights == "broadcast" else rng.random((n, k)) * (rng.random((n, k)) > 0.3)
    T = chain_from_weights(M, W)
    for start in (3, 100, 250):
        keep = reachable_from(T, start)
        assert np.array_equal(reachable_points(M, W, start), keep)
        R = chain_from_weights(M, W, keep)
        assert _same_csr(R, restrict(T, keep))
        assert _same_csr(transient(R), R[:-1, :-1].tocsr())
    assert len(reachable_from(T, 3)) <= 60
    open_set = np.sort(rng.choice(n, 150, replace=False))
    assert abs(chain_from_weights(M, W, open_set) - restrict(T, open_set)).max() < 1e-15


def test_expected_steps_certificate_never_hides_an_immortal_set():
    """Given λ2 < 1, `expected_steps` keeps its first solve only if m > 0 and Q m < m certify
    that every point fails (Collatz–Wielandt); a chain with an immortal point — whatever λ2 a
    caller passes — still gets m = inf there, and a chain without one the same digits as the
    search-first path."""
    from fivelink_drake.analysis.chain.markov import _certifies, chain_from_weights, transient
    M = np.array([[4, 1], [1, 1], [0, 4], [4, 4]], np.int32)
    T = chain_from_weights(M, np.full(M.shape, 0.5))
    Q = transient(T)
    m = expected_steps(T, Q=Q, lam=0.5)  # a wrong λ2 on purpose: the certificate must refuse
    assert np.isinf(m[:3]).all() and m[3] == pytest.approx(1.0)
    assert not _certifies(Q, np.array([3.0, 3.0, 3.0, 1.0]))
    rng = np.random.default_rng(1)
    n = 3500  # above DIRECT_MAX: the iterative solve
    M = rng.integers(0, n, size=(n, 8)).astype(np.int32)
    M[:, 0] = n  # each step fails with probability 1/8
    T = chain_from_weights(M, np.full(M.shape, 1 / 8))
    lam, _ = metastable_steps(T)
    assert np.array_equal(expected_steps(T, lam=lam), expected_steps(T))
    assert np.allclose(expected_steps(T, lam=lam), 8.0)


def test_model_hash_does_not_import_numba():
    """`fivelink analyze` checks a mesh's model hash; that must not load the compiled map's
    machinery (numba: ~0.25 s of a 1 s command) once numba's cache folder carries the current
    sources' stamp (written by the first import of `fivelink_drake.fast`, done here first)."""
    import subprocess
    import sys
    subprocess.run([sys.executable, "-c", "import fivelink_drake.fast"], check=True)
    code = ("import sys; from fivelink_drake.analysis.mesh.build import model_hash; "
            "from fivelink_drake.analysis.mesh.config import MeshConfig; "
            "model_hash(MeshConfig(controllers=[1, 2])); print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_a_reachable_immortal_set_makes_the_mean_infinite():
    """Point 0 fails on slope -1 and goes to 1 on +1; 1 goes to itself on both (an immortal
    point, as a point snapped onto itself is): from 0 the walker never fails with probability
    p(+1) > 0, so m[0] = inf (not the mean of the lives that fail); 2 -> 0 or fails: inf too,
    3 only fails: 1."""
    from fivelink_drake.analysis.chain.markov import immortal_reachable
    M = np.array([[4, 1], [1, 1], [0, 4], [4, 4]], np.int32)
    mesh = {"M": M, "columns": np.array([[1, -1.0], [1, 1.0]])}
    T = transition_matrix(mesh, 1, 0.0, 1.0)
    m = expected_steps(T)
    assert np.isinf(m[:3]).all() and m[3] == pytest.approx(1.0)
    assert immortal_reachable(T, 0) == 1 and immortal_reachable(T, 3) == 0
    assert np.isfinite(expected_steps(T, discount=0.9)).all()


def test_a_scoped_mesh_refuses_what_it_cannot_answer():
    """A one-controller (scoped) mesh answers that controller only: random switching there
    would silently be that controller every step, and the switching policies need both."""
    from fivelink_drake.analysis.chain.markov import column_weights
    from fivelink_drake.analysis.questions.policies import make_policy
    columns = np.array([[2, -1.0], [2, 0.0], [2, 1.0]])
    assert column_weights(columns, 2, 0.0, 1.0).sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="two controllers"):
        column_weights(columns, "random", 0.0, 1.0)
    with pytest.raises(ValueError, match="scoped mesh"):
        column_weights(columns, 1, 0.0, 1.0)
    for spec in ("simple", "optimal"):
        with pytest.raises(ValueError, match="controllers 1 and 2"):
            make_policy(spec, {"columns": columns, "M": np.zeros((1, 3), np.int32)}, 0.0, 1.0)


def test_analyze_reports_a_near_immortal_chain_without_solving_it():
    """λ2 = 1 to working precision (point 0 stays on slope 0 and fails only on a slope 20 σ
    away): eq. 15 and the exact solves are infinite, with a warning, and no singular system is
    handed to a solver (on a 66,809-point chain that took SuperLU > 10 min and 3 GB)."""
    from fivelink_drake.analysis.questions.question import analyze
    from fivelink_drake.analysis.questions.mesh import Mesh
    arrays = {"M": np.array([[0, 1]], np.int32), "columns": np.array([[1, 0.0], [1, 40.0]]), "P": np.zeros((1, 10)),
            "dist": np.zeros((1, 2), np.float32), "metric": np.eye(10)}
    a = analyze(Mesh(arrays, {"config": {"threshold": 1.0}, "nominal_points": {"1": 0}}), 1, 0.0, 1.0)
    assert a["steps_eq15"] == np.inf and a["steps_exact_nominal"] == np.inf and a["steps_exact_qsd"] == np.inf
    assert any("10^12" in w for w in a["warnings"])


def test_a_chain_living_on_frontier_transitions_is_said_not_to_be_trusted():
    """Point 0 stays on slope 0 (probability p = 1/2 for N(0.5, 1) on slopes 0 and 1) and fails
    on slope 1: at quasi-stationarity a step is a frontier transition with probability p when
    its successor lies outside every cell (d² 5 > 1), never when inside (d² 0.5)."""
    from fivelink_drake.analysis.questions.mesh import Mesh
    from fivelink_drake.analysis.questions.question import DISTRUST_SHARE, analyze
    for d2, share in ((5.0, 0.5), (0.5, 0.0)):
        arrays = {"M": np.array([[0, 1]], np.int32), "columns": np.array([[1, 0.0], [1, 1.0]]), "P": np.zeros((1, 10)),
                  "dist": np.array([[d2, np.nan]], np.float32), "metric": np.eye(10)}
        mesh = Mesh(arrays, {"config": {"threshold": 1.0}, "nominal_points": {"1": 0}})
        q = mesh.question(1, 0.5, 1.0)
        assert q.steps_eq15 == pytest.approx(2.0) and q.frontier_share == pytest.approx(share, abs=1e-12)
        distrust = [w for w in analyze(mesh, 1, 0.5, 1.0)["warnings"] if "not to be trusted" in w]
        assert len(distrust) == (share > DISTRUST_SHARE) and (not distrust or distrust[0].startswith("50% of the steps"))


def test_a_diverging_iterative_solve_stops_at_once_and_is_solved_directly(monkeypatch):
    """BiCGSTAB whose iterates overflow stops at the first non-finite one (before, it ran its
    50 n iterations of NaN: an hour on a 60,000-point chain) and the direct solve answers."""
    import scipy.sparse as sp
    from fivelink_drake.analysis.chain import markov
    n = markov.DIRECT_MAX + 1
    d = np.full(n, 0.5)
    d[7] = 1e306  # (I - Q) x = 1 has x_7 = 1 / (1 - 1e306); the Krylov iterates overflow
    iterations, stop = [], markov._stop_if_diverged

    def counted(xk):
        iterations.append(np.isfinite(xk).all())
        stop(xk)
    monkeypatch.setattr(markov, "_stop_if_diverged", counted)
    x = markov.solve(sp.diags(d).tocsr(), np.ones(n))
    assert iterations and not iterations[-1] and all(iterations[:-1])  # stopped at the first non-finite iterate
    assert np.allclose(x[:7], 2.0) and x[7] == pytest.approx(1 / (1 - 1e306))
