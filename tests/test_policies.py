"""Policies: weight rows sum to 1, policy iteration against brute force, chain vs simulation."""
import itertools

import numpy as np
import pytest

from fivelink_drake.analysis.chain.markov import chain_from_weights, expected_steps, transition_matrix
from fivelink_drake.analysis.questions.policies import (DISCOUNT, Fixed, Optimal, Random, SimpleSwitching, optimal_policy,
                                              slope_grid)


def _tiny_mesh(n=3, seed=4):
    """n points, controllers 1 and 2 on slopes -1 and +1; every point can fail somewhere."""
    rng = np.random.default_rng(seed)
    M = rng.integers(0, n, size=(n, 4)).astype(np.int32)
    M[np.arange(n), rng.integers(0, 4, size=n)] = n
    return {"M": M, "columns": np.array([[1, -1], [1, 1], [2, -1], [2, 1]], float),
            "P": rng.normal(size=(n, 10)), "metric": np.eye(10)}


def test_weight_rows_sum_to_one():
    mesh = _tiny_mesh()
    table = np.array([[1, 2], [2, 2], [1, 1]])
    for policy in (Fixed(1), Fixed(2), Random(), SimpleSwitching(0.7, (-0.5, 0.5)), SimpleSwitching(0.0),
                   Optimal(mesh, table, 0.8)):
        W = policy.column_weights(mesh, 0.3, 1.2)
        assert W.shape == mesh["M"].shape and np.all(W >= 0)
        np.testing.assert_allclose(W.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(transition_matrix(mesh, Fixed(2), 0.3, 1.2).toarray(),
                               transition_matrix(mesh, 2, 0.3, 1.2).toarray())


def test_simple_switching_probability_follows_the_noise():
    p = SimpleSwitching(1.0, (-1.0, 1.0)).p_near(np.array([0.0, 10.0]))
    assert p[0] == pytest.approx(0.6827, abs=1e-4) and p[1] < 1e-12


def test_policy_iteration_matches_brute_force():
    mesh = _tiny_mesh()
    s, _ = slope_grid(mesh["columns"])
    mu, sigma, sigma_n = 0.2, 1.0, 0.8
    best = optimal_policy(mesh, mu, sigma, sigma_n)
    v_opt = expected_steps(chain_from_weights(mesh["M"], best.column_weights(mesh, mu, sigma)), DISCOUNT)
    brute = []
    for flat in itertools.product((1, 2), repeat=3 * len(s)):
        W = Optimal(mesh, np.reshape(flat, (3, len(s))), sigma_n).column_weights(mesh, mu, sigma)
        brute.append(expected_steps(chain_from_weights(mesh["M"], W), DISCOUNT))
    np.testing.assert_allclose(v_opt, np.max(brute, axis=0), rtol=1e-9)
    assert best.question["sweeps"] >= 1


def test_compiled_improvement_step_is_numpy_s_max_and_first_argmax():
    """Policy iteration's compiled improvement (`howard._improve`) against the array expression
    it replaced: max over the controllers, the current controller's value, a change only beyond
    the relative margin, ties to the first controller; random values with exact ties, K = 2, 3."""
    from fivelink_drake.analysis.chain.howard import MARGIN, _improve, action_values
    rng = np.random.default_rng(5)
    for K in (2, 3):
        ids = np.array([1, 2, 4][:K])
        values = np.round(rng.random((K, 300, 7)) * 4) / 4 * (1 + MARGIN * rng.choice([0, 0.5, 2], (K, 300, 7)))
        table = rng.choice(ids, (300, 7))
        best = values.max(axis=0)
        current = np.take_along_axis(values, np.searchsorted(ids, table)[None], axis=0)[0]
        better = current < best - MARGIN * np.abs(best)
        got, changed = _improve(values, table, ids, MARGIN)
        np.testing.assert_array_equal(got, np.where(better, ids[np.argmax(values, axis=0)], table))
        assert changed == better.any() and better.any() and not better.all()
    M = rng.integers(0, 11, (10, 6))  # action values: Σ_s J[s, b] V(M[i, col(c, s)]), V(failure = 10) = 0
    V, joint = rng.random(10), rng.random((3, 4))
    got = action_values(M, V, joint, {1: [0, 2, 4], 2: [1, 3, 5]})
    Vext = np.r_[V, 0.0]
    np.testing.assert_allclose(got, np.stack([Vext[M[:, [0, 2, 4]]] @ joint, Vext[M[:, [1, 3, 5]]] @ joint]), rtol=1e-15)


def test_loose_early_evaluations_give_the_table_of_full_precision_ones(monkeypatch):
    """Policy iteration solves its evaluations to `howard.LOOSE_RTOL` while decisions change and
    confirms at full precision: the same table, entry for entry, as full precision throughout
    (BiCGSTAB forced by DIRECT_MAX = 0, on a 400-point random mesh), values within 1e-9."""
    from fivelink_drake.analysis.chain import howard, markov
    monkeypatch.setattr(markov, "DIRECT_MAX", 0)
    mesh = _tiny_mesh(400, seed=7)
    runs = {}
    for name, loose in (("loose", howard.LOOSE_RTOL), ("full", markov.SOLVE_RTOL)):
        monkeypatch.setattr(howard, "LOOSE_RTOL", loose)
        sweeps = []
        runs[name] = howard.policy_iteration(mesh["M"], mesh["columns"], 0.2, 1.0, 0.8,
                                             on_sweep=lambda k, V: sweeps.append(k)) + (sweeps,)
    (table, V, sweeps), (table_full, V_full, _) = runs["loose"], runs["full"]
    assert len(sweeps) >= 2 and np.array_equal(table, table_full)
    np.testing.assert_allclose(V, V_full, rtol=1e-9)


def test_optimal_policy_in_simulation_uses_the_nearest_point():
    mesh = _tiny_mesh()
    policy = Optimal(mesh, np.array([[1, 1], [2, 2], [1, 2]]), 0.0)
    rng = np.random.default_rng(0)
    assert policy(rng, mesh["P"][1] + 1e-6, 1.0) == 2 and policy(rng, mesh["P"][2], -1.0) == 1
    assert policy(rng, mesh["P"][2], 1.0) == 2


def test_simple_policy_chain_agrees_with_simulation_on_the_ci_mesh(ci_mesh):
    """Simple switching on the CI mesh (slopes -8, 0, 8 deg): the chain's exact mean from the
    nominal state against a seeded simulation of the same question (mesh slope columns and
    failure set); tolerance stated: 25% (the CI mesh is coarse), as for the fixed controllers."""
    from fivelink_drake.analysis.questions.question import analyze
    from fivelink_drake.analysis.questions.mesh import Mesh
    from fivelink_drake.analysis.truth.montecarlo import run_question
    mesh = Mesh.load(ci_mesh)
    policy = SimpleSwitching(1.0, (-3.0, 3.0))
    a = analyze(mesh, policy, 0.0, 3.0)
    sim = run_question(policy, 0.0, 3.0, 300, mesh=mesh, seed=0)
    assert sim["failures"] == 300
    assert abs(a["steps_exact_nominal"] - sim["mean"]) / sim["mean"] < 0.25, (a["steps_exact_nominal"], sim["mean"])


def test_fig9_curves_and_plot_on_the_ci_mesh(ci_mesh, tmp_path):
    from fivelink_drake.analysis.questions.mesh import Mesh
    from fivelink_drake.analysis.questions.sweeps import curves
    from fivelink_drake.plots.fig9 import fig9
    mesh = Mesh.load(ci_mesh)
    data = curves(mesh, mus=(-4.0, 0.0, 4.0), sigmas=(2.0, 3.0), sigma_n=1.0)
    for sg in (2.0, 3.0):
        opt = np.asarray(data["steps"]["optimal"][sg])
        for name in ("controller 1", "controller 2", "simple switching"):
            assert np.all(opt >= np.asarray(data["steps"][name][sg]) * (1 - 1e-6)), (name, sg)
    data["sigmas"] = [2.0, 3.0]
    assert fig9(data, tmp_path / "fig9.png").stat().st_size > 10_000


def test_policies_on_the_command_line(ci_mesh):
    import json
    import subprocess
    import sys

    def run(*args):
        return subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *args], capture_output=True, text=True)
    r = run("analyze", str(ci_mesh), "--controller", "simple", "--band", "-3", "3", "--mu", "0", "--sigma", "3", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["controller"].startswith("simple")
    for args, needle in ((("analyze", str(ci_mesh), "--controller", "simple", "--band", "3", "-3"), "lo <= hi"),
                         (("montecarlo", "--controller", "optimal", "--lives", "3"), "give a mesh"),
                         (("analyze", str(ci_mesh), "--controller", "optimal", "--mu", "20"), "outside the mesh's slopes")):
        r = run(*args)
        assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)


def test_report_builds_from_the_ci_mesh_and_opens_in_chromium(ci_mesh, tmp_path):
    import shutil
    import subprocess
    import sys
    out = tmp_path / "report"
    r = subprocess.run([sys.executable, "-m", "fivelink_drake.cli", "report", str(ci_mesh), "--out", str(out),
                        "--mu-step", "8", "--budget", "0"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for name in ("index.html", "fig4.png", "fig5.png", "fig6.png", "fig7.png", "fig8.png", "fig9.png"):
        assert (out / name).stat().st_size > 1000, name
    page = (out / "index.html").read_text()
    for needle in ("Table V", "Safe sets", "Fig. 9", "740.8", "-5 … 3", "Fig. 4: Poincaré section", "pre-impact states"):
        assert needle in page, needle
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("no chromium on this machine")
    dom = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom", (out / "index.html").as_uri()],
                         capture_output=True, text=True, timeout=120).stdout
    assert "Table V" in dom and dom.count("<img") == 7  # Figs. 4-9 and the how-many study's figure
    assert "How many controllers are needed" in dom


def test_fig9_in_forked_processes_equals_one_process(ci_mesh):
    """The report's Fig. 9 σs computed in two forked children (`report.forked.Jobs`) give the
    numbers one process gives, simulation points included; run in a fresh interpreter, where
    no parallel kernel has run yet and the pool can fork."""
    import json
    import subprocess
    import sys
    script = f"""
import functools, json
from fivelink_drake.analysis.questions.mesh import Mesh
from fivelink_drake.report import sections as sec
from fivelink_drake.report.forked import Jobs
mesh = Mesh.load({str(ci_mesh)!r})
fn = functools.partial(sec.fig9_sigma, mesh, (-4.0, 4.0), optimal=True, budget=300, seed=3)
forked = Jobs(fn, workers=2, jobs=2)
assert forked.parallel, "the pool did not fork"
two = dict(forked.run((2.0, 3.0)))
forked.close()
one_jobs = Jobs(fn, workers=1)
assert not one_jobs.parallel
one = dict(one_jobs.run((2.0, 3.0)))
for sg in (2.0, 3.0):
    assert one[sg]["steps"] == two[sg]["steps"], (sg, one[sg]["steps"], two[sg]["steps"])
    assert one[sg]["points"] == two[sg]["points"], sg
print(json.dumps({{str(sg): len(one[sg]["points"]) for sg in one}}))
"""
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    counts = json.loads(r.stdout.strip().splitlines()[-1])
    assert counts == {"2.0": 4, "3.0": 4}, counts  # (4, 2) and (4, 3) of FIG9_QUESTIONS, 4 policies each


def test_the_compiled_table_chain_equals_the_policy_s_own_chain(ci_mesh):
    """Policy iteration's Q (`chain.table_chain`, one compiled pass) is the transient block of
    `chain_from_weights` on the table policy's own column weights, entry for entry to rounding."""
    from fivelink_drake.analysis.chain.markov import chain_from_weights, slope_probabilities, transient
    from fivelink_drake.analysis.chain.table_chain import table_transient
    from fivelink_drake.analysis.questions.mesh import Mesh
    from fivelink_drake.analysis.questions.policies import Optimal, estimate_bins, slope_grid
    mesh = Mesh.load(ci_mesh)
    s, idx = slope_grid(mesh.columns)
    ids = sorted(idx)
    table = np.random.default_rng(0).choice(ids, size=(mesh.points, len(s)))
    table[: mesh.points // 2] = ids[0]  # rows of one run beside rows of many
    _, P_bin = estimate_bins(s, 1.0)
    for mu, sigma in ((0.0, 3.0), (4.0, 1.0)):
        p = slope_probabilities(s, mu, sigma)
        fast = table_transient(mesh.M, table, np.array([idx[c] for c in ids]), ids, p, P_bin)
        ref = transient(chain_from_weights(mesh.M, Optimal(mesh, table, 1.0).column_weights(mesh, mu, sigma)))
        assert fast.shape == ref.shape
        diff = abs(fast - ref)
        assert diff.max() <= 1e-14, diff.max()
        fast.sum_duplicates()
        assert fast.nnz == ref.nnz  # no entry added or lost (each row's distinct successors)
    with pytest.raises(ValueError, match="outside"):
        table_transient(mesh.M, table + 10, np.array([idx[c] for c in ids]), ids, p, P_bin)
