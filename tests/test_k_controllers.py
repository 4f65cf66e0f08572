"""Controller sets through the engines, meshes, policies and the command line (issue 22): a mesh
over three controllers of family4, its optimal and simple policies, `--controllers` on the
command line, one-line errors for bad files, and the default path unchanged."""
import json
import subprocess
import sys

import numpy as np
import pytest

from fivelink_drake.cli import main
from fivelink_drake.control.sets import load_controller_set
from fivelink_drake.model.spec import load_model

CI_TINY = """[mesh]
controllers = [{ids}]
slope_min_deg = -8.0
slope_max_deg = 8.0
slope_step_deg = 8.0
threshold = 2.89
radius_scale = {scale}
radii_e3 = [3.5, 12.6, 2.6, 4.7, 1.4, 36.0, 2.4, 15.4, 66.6, 2.4]
seed_states = 5
seed = 0
max_iterations = {iterations}
check_liftoff = true

[run]
batch_rows = 512
"""
# A controller in no shipped file (the example of one that walks: a 0.671 m step in 0.673 s).
MINE = """name = "mine"
[controllers.wide]
q2_ref = 255.0
q3_ref = 0.0
q4_ref1 = -45.0
q4_ref2 = 0.0
q5_ref = -50.0
"""


def cli(capsys, *args):
    """(exit status, stdout, stderr) of `fivelink ARGS` run in this process."""
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def tiny3(tmp_path_factory):
    """A CI-sized mesh over c1, c2, c3 of family4 (ids 1..3 of the set; radius 4x Table IV, 5 seed
    states, slopes -8, 0, 8 deg), built by `fivelink mesh --controllers family4` (~7 s)."""
    tmp = tmp_path_factory.mktemp("k3")
    (tmp / "k3.toml").write_text(CI_TINY.format(ids="1, 2, 3", scale=4.0, iterations=0))
    out = tmp / "mesh_k3.npz"
    assert main(["mesh", "--config", str(tmp / "k3.toml"), "--controllers", "family4", "--out", str(out),
                 "--executor", "serial", "--quiet"]) == 0
    return out


@pytest.fixture(scope="module")
def mesh3(tiny3):
    from fivelink_drake.analysis.questions.mesh import Mesh
    return Mesh.load(tiny3)


def test_a_three_controller_mesh_closes_and_records_its_set(mesh3):
    from fivelink_drake.analysis.mesh.build import model_hash
    from fivelink_drake.analysis.mesh.config import MeshConfig
    family4 = load_controller_set("family4")
    assert mesh3.closed and mesh3.controllers == [1, 2, 3] and mesh3.points > 100
    assert mesh3.controller_set.digest() == family4.digest() and mesh3.controller_set.names == family4.names
    assert mesh3.meta["controller_set"]["name"] == "family4"
    config = MeshConfig(**mesh3.config)
    assert mesh3.meta["model_hash"] == model_hash(config, controllers=family4)
    with pytest.raises(ValueError, match=r"name ids \[3\] that the controller set does not have"):
        model_hash(config)  # the model's own set has no controller 3
    pair = MeshConfig(**{**mesh3.config, "controllers": (1, 2)})  # family4's c1, c2 are the paper's numbers
    assert model_hash(pair, controllers=family4) != model_hash(pair) == model_hash(pair, controllers=load_controller_set("paper"))
    assert mesh3.controller_name(3) == "c3"
    assert set(mesh3.nominal_points()) == {1, 2, 3}


@pytest.mark.parametrize("mu, sigma", [(0.0, 2.0), (4.0, 2.0), (2.0, 3.0)])
def test_the_optimal_policy_over_three_controllers_beats_each_fixed_one(mesh3, mu, sigma):
    """Eq. 15 of the optimal policy (policy iteration over the mesh's three controllers) is at
    least each fixed controller's; the simple policy is a best fixed controller per estimate bin."""
    from fivelink_drake.analysis.questions.policies import BestFixed, Optimal
    best = mesh3.policy("optimal", mu, sigma)
    assert isinstance(best, Optimal) and set(np.unique(best.table)) <= {1, 2, 3}
    opt = mesh3.question(best, mu, sigma).steps_eq15
    fixed = {c: mesh3.question(str(c), mu, sigma).steps_eq15 for c in (1, 2, 3)}
    assert all(opt >= v * (1 - 1e-6) for v in fixed.values()), (opt, fixed)
    simple = mesh3.policy("simple", mu, sigma)
    assert isinstance(simple, BestFixed) and simple.table.shape == (3,)
    for b, c in enumerate(simple.table):  # each bin's controller has the longest life on N(s_b, sigma)
        assert simple.lives[c][b] == max(v[b] for v in simple.lives.values())
    W = simple.column_weights(mesh3, mu, sigma)
    np.testing.assert_allclose(W.sum(axis=1), 1.0, atol=1e-12)


def test_commands_on_the_mesh_name_its_controllers_and_refuse_another_set(mesh3, tiny3, capsys):
    code, out, err = cli(capsys, "analyze", tiny3, "--controller", "c3", "--mu", "0", "--sigma", "2", "--json")
    r = json.loads(out)
    assert code == 0 and r["controller"] == "3" and r["controller_name"] == "c3"
    assert r["steps_eq15"] == pytest.approx(mesh3.question("3", 0.0, 2.0).steps_eq15, rel=1e-12)
    code, out, err = cli(capsys, "analyze", tiny3, "--controller", "optimal", "--mu", "4", "--sigma", "2")
    assert code == 0 and "optimal policy over c1, c2, c3:" in out
    for args in (("analyze", tiny3, "--controllers", "family8"), ("analyze", tiny3, "--controllers", "paper"),
                 ("analyze", tiny3, "--controller", "c4"), ("safety", tiny3, "--controllers", "family8")):
        code, out, err = cli(capsys, *args)
        assert code == 2 and err.count("\n") == 1 and err.startswith("fivelink: error: "), (args, err)


def test_montecarlo_of_a_controller_from_a_file_is_the_python_api(tmp_path):
    """`fivelink montecarlo --controllers FILE --controller NAME` for a controller written in a
    temporary file (in no shipped set) gives the numbers of `run_question(..., controllers=set)`."""
    from fivelink_drake.analysis.truth.montecarlo import run_question
    from fivelink_drake.gaits import load_walking_set
    path = tmp_path / "mine.toml"
    path.write_text(MINE)
    cset, gaits = load_walking_set(path, load_model())
    shipped = [p.digest_array() for name in ("paper", "family4", "family8") for p in load_controller_set(name).params]
    assert not any(np.array_equal(cset["wide"].digest_array(), d) for d in shipped)
    assert gaits["wide"].step_length == pytest.approx(0.671, abs=0.001)
    r = subprocess.run([sys.executable, "-m", "fivelink_drake.cli", "montecarlo", "--controllers", str(path),
                        "--controller", "wide", "--mu", "4", "--sigma", "3", "--lives", "6", "--max-steps", "100",
                        "--seed", "3", "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    want = run_question("1", 4.0, 3.0, 6, max_steps=100, seed=3, controllers=cset)
    for key in ("mean", "median", "lives", "failures", "censored", "steps", "causes", "residual_mean"):
        assert got[key] == want[key], key
    assert got["controller_name"] == "wide" and got["controller_set"]["digest"] == cset.digest()


BAD = [("q5_ref = -50.0\n", "", "controllers.wide.q5_ref: missing"),
       ("q5_ref = -50.0\n", "q5_ref = -50.0\nalpha = [0.75, 0.75, 1.2, 0.75]\n", "controllers.wide.alpha"),
       ("q2_ref = 255.0\nq3_ref = 0.0\nq4_ref1 = -45.0\nq4_ref2 = 0.0\nq5_ref = -50.0\n",
        "q2_ref = 250.0\nq3_ref = 0.0\nq4_ref1 = -45.0\nq4_ref2 = 0.0\nq5_ref = -55.0\n",
        "wide: no level-ground gait: falls at step 3 (swing_knee)")]


@pytest.mark.parametrize("old, new, needle", BAD, ids=["missing field", "alpha out of range", "cannot walk"])
def test_a_bad_controller_file_is_one_line_exit_2(tmp_path, capsys, old, new, needle):
    path = tmp_path / "bad.toml"
    path.write_text(MINE.replace(old, new))
    for args in (("montecarlo", "--lives", "1"), ("walk", "--steps", "1"), ("mesh", "--config", "ci", "--out",
                                                                          tmp_path / "m.npz")):
        code, out, err = cli(capsys, *args, "--controllers", path)
        assert code == 2 and err.count("\n") == 1 and out == "", (args, err)
        assert err.startswith(f"fivelink: error: controller file {path}: ") and needle in err, err


def test_the_default_set_is_the_default_path(ci_mesh, tmp_path, capsys):
    """`--controllers paper` (the model's own two controllers) is no option at all: the CI mesh's
    hash, a short mesh built both ways (its every array), and `analyze --json` answers agree."""
    from fivelink_drake.analysis.mesh.artifact import load_mesh
    from fivelink_drake.analysis.mesh.build import model_hash
    from fivelink_drake.analysis.mesh.config import MeshConfig
    from fivelink_drake.analysis.executors import step_map
    paper = load_controller_set("paper")
    config = MeshConfig.named("ci")
    _, meta = load_mesh(ci_mesh)
    assert meta["model_hash"] == model_hash(config) == model_hash(config, controllers=paper)
    assert step_map(None, paper) is step_map() is not step_map(None, load_controller_set("family4"))
    (tmp_path / "short.toml").write_text(CI_TINY.format(ids="1, 2", scale=3.0, iterations=3))
    metas = []
    for extra in ((), ("--controllers", "paper")):
        out = tmp_path / f"short{len(extra)}.npz"
        code, _, err = cli(capsys, "mesh", "--config", tmp_path / "short.toml", "--out", out, "--executor", "serial",
                           "--quiet", *extra)
        assert code == 0, err
        metas.append(load_mesh(out)[1])
    assert metas[0]["checksum"] == metas[1]["checksum"] and metas[0]["model_hash"] == metas[1]["model_hash"]
    assert "controller_set" not in metas[1]
    for question in (("1", "0", "2"), ("random", "0", "3"), ("optimal", "4", "2")):
        answers = []
        for extra in ((), ("--controllers", "paper")):
            c, mu, sg = question
            code, out, err = cli(capsys, "analyze", ci_mesh, "--controller", c, "--mu", mu, "--sigma", sg, "--json",
                                 *extra)
            assert code == 0, err
            answers.append({k: v for k, v in json.loads(out).items() if k != "solve_s"})
        assert answers[0] == answers[1], question


@pytest.mark.parametrize("args", [("walk", "--engine", "fast", "--steps", "1", "--controllers", "paper", "--controller", "3"),
                                  ("walk", "--engine", "fast", "--steps", "1", "--controller", "c3"),
                                  ("walk", "--engine", "fast", "--steps", "1", "--controllers", "family4",
                                   "--controller", "c5")])
def test_walk_refuses_a_controller_outside_the_set(capsys, args):
    code, out, err = cli(capsys, *args)
    assert code == 2 and out == "" and err.count("\n") == 1 and err.startswith("fivelink: error: --controller"), err


def test_mesh_info_refuses_another_set_before_printing(tiny3, capsys):
    code, out, err = cli(capsys, "mesh-info", tiny3, "--controllers", "paper")
    assert code == 2 and out == "" and err.count("\n") == 1 and "pass --controllers family4;" in err, err
    code, out, err = cli(capsys, "mesh-info", tiny3, "--controllers", "family4")
    assert code == 0 and "controller set: family4 (" in out and "c3 (id 3)" in out


def test_an_optimal_policy_among_a_subset_chooses_only_those_and_beats_each(mesh3):
    """`among=(1, 3)`: the policy's table holds only 1 and 3, its eq. 15 life is at least each of
    theirs, and at most the policy over all three (a larger choice cannot do worse)."""
    from fivelink_drake.analysis.questions.policies import make_policy
    mu, sigma = 4.0, 2.0
    sub = mesh3.policy("optimal", mu, sigma, among=(3, 1))
    assert set(np.unique(sub.table)) <= {1, 3} and sub.start in (1, 3) and "among 1, 3" in str(sub)
    assert mesh3.policy("optimal", mu, sigma, among=[1, 3]) is sub  # built once per question
    life = {c: mesh3.question(str(c), mu, sigma).steps_eq15 for c in (1, 3)}
    sub_life = mesh3.question(sub, mu, sigma).steps_eq15
    full_life = mesh3.question(mesh3.policy("optimal", mu, sigma), mu, sigma).steps_eq15
    assert all(sub_life >= v * (1 - 1e-6) for v in life.values()), (sub_life, life)
    assert full_life >= sub_life * (1 - 1e-6), (full_life, sub_life)
    simple = mesh3.policy("simple", mu, sigma, among=(2, 3))
    assert set(simple.table.tolist()) <= {2, 3} and set(simple.lives) == {2, 3}
    for among, needle in (((1,), "two or more"), ((1, 7), r"\[7\] not on the mesh")):
        with pytest.raises(ValueError, match=needle):
            mesh3.policy("optimal", mu, sigma, among=among)
    with pytest.raises(ValueError, match="for the simple and optimal policies"):
        make_policy("1", mesh3, mu, sigma, among=(1, 2))


@pytest.mark.parametrize("args, needle", [
    (("--controller", "optimal", "--among", "c1"), "two or more distinct"),
    (("--controller", "optimal", "--among", "c1,c1"), "two or more distinct"),
    (("--controller", "optimal", "--among", "c1,c4"), "c4 is not a controller"),
    (("--controller", "2", "--among", "1,2"), "only for --controller simple or optimal"),
])
def test_among_on_the_command_line_is_refused_in_one_line(tiny3, capsys, args, needle):
    code, out, err = cli(capsys, "analyze", tiny3, "--mu", "0", "--sigma", "2", *args)
    assert code == 2 and out == "" and err.count("\n") == 1 and err.startswith("fivelink: error: --among"), err
    assert needle in err, err
    code, out, err = cli(capsys, "montecarlo", "--controller", "optimal", "--among", "1,2", "--lives", "1")
    assert code == 2 and "on a mesh" in err and err.count("\n") == 1, err


def test_among_on_the_command_line_is_the_python_api(mesh3, tiny3, capsys):
    code, out, err = cli(capsys, "analyze", tiny3, "--controller", "optimal", "--among", "c1,3", "--mu", "4",
                         "--sigma", "2", "--json")
    assert code == 0, err
    got = json.loads(out)
    want = mesh3.question(mesh3.policy("optimal", 4.0, 2.0, among=(1, 3)), 4.0, 2.0).steps_exact_nominal
    assert got["steps_exact_nominal"] == pytest.approx(want, rel=1e-12)


def test_the_life_within_a_horizon_is_the_chain_monte_carlo(mesh3):
    """`Question.steps_within(H)` (Σ_k e₀Qᵏ1) against lives drawn on the same chain and stopped at H,
    and against the exact mean life as H grows."""
    q = mesh3.question("3", 4.0, 2.0)
    horizon = 40
    within, fail = q.steps_within(horizon)
    table = q.chain_lives(4000, seed=1, max_steps=horizon)
    L = np.minimum(table.lengths, horizon)
    assert within == pytest.approx(L.mean(), abs=4 * L.std() / np.sqrt(len(L)))
    assert fail == pytest.approx(np.mean(table.lengths < horizon), abs=0.03)
    assert q.steps_within(1) == (1.0, pytest.approx(1 - q.Q[q.i0].sum()))
    assert q.steps_within(20000)[0] == pytest.approx(q.steps_exact_nominal, rel=1e-6)
    with pytest.raises(ValueError, match="positive number of steps"):
        q.steps_within(0)


def test_how_many_controllers_on_a_tiny_mesh(mesh3, tmp_path):
    """The study's rows: K = 1 the best fixed controller, K = 2, 3 the nested optimal policies
    (larger K never worse on the chain), each with a simulation of the same question."""
    from fivelink_drake.analysis.truth.how_many import markdown, study
    from fivelink_drake.plots.how_many import how_many
    rows = study(mesh3, terrains=((4.0, 2.0),), sizes=(1, 2, 3, 8), lives=6, horizon=30, seed=2)
    assert [r["K"] for r in rows] == [1, 2, 3]
    fixed = {c: mesh3.question(str(c), 4.0, 2.0).steps_exact_nominal for c in (1, 2, 3)}
    assert rows[0]["chain_exact"] == max(fixed.values()) and rows[0]["policy"].startswith("fixed c")
    assert rows[1]["among"] == ["c1", "c2"] and rows[2]["among"] == ["c1", "c2", "c3"]
    assert rows[2]["chain_exact"] >= rows[1]["chain_exact"] * (1 - 1e-6)
    for r in rows:
        assert 1 <= r["sim_within"] <= 30 and r["lives"] == 6 and 0 <= r["sim_fail"] <= 1
        lo, hi = r["sim_fail_ci95"]
        assert lo <= r["sim_fail"] <= hi and 0 <= r["chain_fail"] <= 1
        assert 0 <= r["chain_frontier_share"] <= 1
    best = max(fixed, key=fixed.get)
    assert rows[0]["chain_frontier_share"] == mesh3.question(str(best), 4.0, 2.0).frontier_share
    text = markdown(rows)
    assert text.count("\n| N(4, 2) |") == 3 and "H = 30 steps; 6 simulated lives" in text
    how_many(rows, tmp_path / "k.png")
    assert (tmp_path / "k.png").stat().st_size > 10_000
    import json
    from fivelink_drake.analysis.mesh.artifact import json_ready
    from fivelink_drake.report.sections import how_many_section
    doc = {"mesh": "k3", "points": mesh3.points, "controllers": ["c1", "c2", "c3"], "rows": rows}
    (tmp_path / "how_many.json").write_text(json.dumps(json_ready(doc)))
    page = how_many_section(tmp_path, tmp_path / "how_many.json")
    assert page.count("<tr>") == 1 + len(rows) and "how_many.png" in page and "nan" not in page
    assert (tmp_path / "how_many.png").is_file()


def test_the_alternating_terrain_reduces_to_the_iid_one_where_it_must(mesh3):
    """On the periodic chain (`questions.alternating`): µ = 0 is the i.i.d. N(0, σ) terrain, and a
    stretch of at least the horizon is the uphill half alone; the simulated terrain likewise
    (the same lives, draw for draw, when the stretch exceeds every life)."""
    from fivelink_drake.analysis.questions.alternating import alternating_within, mixture_prior
    from fivelink_drake.analysis.truth.montecarlo import SlopeSampler, mesh_lives
    q = mesh3.question("3", 0.0, 2.0)
    assert alternating_within(mesh3, 3, 0.0, 2.0, 5, 60) == pytest.approx(q.steps_within(60), rel=1e-12)
    up = mesh3.question("3", 4.0, 2.0)
    assert alternating_within(mesh3, 3, 4.0, 2.0, 60, 60) == pytest.approx(up.steps_within(60), rel=1e-12)
    short = alternating_within(mesh3, 3, 4.0, 2.0, 3, 60)
    assert short[0] != pytest.approx(up.steps_within(60)[0], rel=1e-6)  # the downhill stretches count
    a = mesh_lives(mesh3, 3, 4.0, 2.0, 30, 60, seed=4, stretch=1000)
    b = mesh_lives(mesh3, 3, 4.0, 2.0, 30, 60, seed=4)
    np.testing.assert_array_equal(a.lengths, b.lengths)
    s = SlopeSampler(3.0, 0.0, stretch=2)
    rng = np.random.default_rng(0)
    assert [s.draw(rng, 1, k)[0] for k in range(6)] == [3.0, 3.0, -3.0, -3.0, 3.0, 3.0]
    with pytest.raises(ValueError, match="stretch"):
        SlopeSampler(3.0, 1.0, stretch=-1)
    p = mixture_prior(mesh3, 4.0, 2.0)
    assert p.sum() == pytest.approx(1.0) and np.allclose(p, p[::-1])  # the two halves mirror each other


def test_how_many_on_an_alternating_terrain(mesh3):
    """The study's alternating rows: within the horizon only (no exact life), the policy for K >= 2
    optimal for the mixture of the two halves (not for the periodic terrain itself: it cannot see
    the phase, so nothing orders it against the best fixed controller there)."""
    from fivelink_drake.analysis.truth.how_many import markdown, study
    rows = study(mesh3, terrains=((4.0, 2.0, 10),), sizes=(1, 3), lives=6, horizon=40, seed=2)
    assert [r["K"] for r in rows] == [1, 3] and all(r["stretch"] == 10 for r in rows)
    assert all(np.isnan(r["chain_exact"]) and np.isnan(r["chain_frontier_share"]) for r in rows)
    assert "mixture" in rows[1]["policy"]
    assert all(1 <= r["chain_within"] <= 40 and 1 <= r["sim_within"] <= 40 for r in rows)
    assert "alternating every 10 steps" in markdown(rows) and "nan" not in markdown(rows)


def test_the_footstep_task_in_its_limits(mesh3):
    """Gaps beyond every step change nothing in the chain; a gap under every step fails the first
    step, in the chain and in simulation; `fail` is one more column whose successor is failure."""
    from fivelink_drake.analysis.chain.markov import chain_from_weights
    from fivelink_drake.analysis.questions.footstep import Footstep, GapTask, point_lengths
    from fivelink_drake.analysis.truth.montecarlo import mesh_lives
    far = GapTask(0.1, 2.5, 2.8, 0.01)
    assert point_lengths(mesh3).max() < 2.5
    for c in (1, 3):
        fixed = mesh3.question(str(c), 0.0, 2.0)
        gapped = mesh3.question(Footstep(mesh3, far, 0.0, 2.0, [c]), 0.0, 2.0)
        assert gapped.steps_exact_nominal == pytest.approx(fixed.steps_exact_nominal, rel=1e-9)
        assert not np.any(gapped.fail)
    under = Footstep(mesh3, GapTask(2.9, 0.0, 0.0), 0.0, 2.0, None)
    q = mesh3.question(under, 0.0, 2.0)
    assert q.steps_exact_nominal == pytest.approx(1.0)
    table = mesh_lives(mesh3, under, 0.0, 2.0, 12, 50, seed=1)
    assert np.all(table.lengths == 1) and table.causes == {"gap": 12}
    M, W = mesh3.M, q.W
    extra = np.c_[M, np.full(len(M), len(M), M.dtype)], np.c_[W, q.fail]
    assert (chain_from_weights(M, W, fail=q.fail) != chain_from_weights(*extra)).nnz == 0


def test_the_footstep_policy_takes_the_best_look_ahead_score(mesh3):
    """The choice maximizes (1 - P(gap | c, estimate)) (1 + E V(successor)) over the controllers;
    where every controller walks on alike it is the one least likely to land in the gap."""
    from fivelink_drake.analysis.questions.footstep import Footstep, GapTask
    task = GapTask(0.08, 0.4, 0.8, 0.0)
    pol = Footstep(mesh3, task, 0.0, 2.0)
    g = np.linspace(0.3, 0.9, 61)
    i = np.repeat(np.arange(0, mesh3.points, 37), len(g))
    gg = np.tile(g, len(i) // len(g))
    chosen = pol.choose(i, gg)
    score = pol.scores(i, gg)
    mine = score[[pol.ids.index(c) for c in chosen], np.arange(len(i))]
    assert np.all(mine >= score.max(axis=0) * (1 - 1e-12))
    alike = np.ptp(pol.walk_on[i], axis=1) == 0
    risk = np.stack([task.gap_probability(pol.pred[i, k], gg) for k in range(len(pol.ids))])
    risk = np.where(np.isnan(risk), 1.0, risk)
    least = risk[[pol.ids.index(c) for c in chosen], np.arange(len(i))] <= risk.min(axis=0) + 1e-12
    assert np.all(least[alike])
    with pytest.raises(ValueError, match="needs the step's gap"):
        pol(np.random.default_rng(0), mesh3.P[0], 0.0)
    for bad in ((0.0, 0.3, 0.9), (0.1, 0.9, 0.3), (0.1, 0.3, 30.0)):
        with pytest.raises(ValueError, match="gaps"):
            GapTask(*bad)


@pytest.mark.parametrize("args, needle", [
    (("analyze", "MESH", "--controller", "footstep"), "give the gaps"),
    (("analyze", "MESH", "--controller", "optimal", "--gaps", "0.1,0.3,0.9"), "choose --controller footstep"),
    (("analyze", "MESH", "--controller", "c1", "--gaps", "0.1,0.3"), "W,LO,HI"),
    (("analyze", "MESH", "--controller", "c1", "--gaps", "0.1,0.9,0.3"), "lo <= hi"),
    (("analyze", "MESH", "--controller", "c1", "--sigma-g", "0.1"), "only with --gaps"),
    (("montecarlo", "--controller", "footstep", "--gaps", "0.1,0.3,0.9", "--lives", "3"), "asked on a mesh"),
])
def test_gaps_on_the_command_line_are_refused_in_one_line(tiny3, capsys, args, needle):
    code, out, err = cli(capsys, *[str(tiny3) if a == "MESH" else a for a in args])
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


def test_gaps_on_the_command_line_are_the_python_api(mesh3, tiny3, capsys):
    import json
    from fivelink_drake.analysis.questions.footstep import Footstep, GapTask
    code, out, _ = cli(capsys, "analyze", str(tiny3), "--controller", "footstep", "--gaps", "0.1,0.3,0.9",
                       "--sigma-g", "0.02", "--mu", "0", "--sigma", "2", "--json")
    assert code == 0
    pol = Footstep(mesh3, GapTask(0.1, 0.3, 0.9, 0.02), 0.0, 2.0)
    assert json.loads(out)["steps_exact_nominal"] == pytest.approx(mesh3.question(pol, 0.0, 2.0).steps_exact_nominal,
                                                                   rel=1e-12)
    code, out, _ = cli(capsys, "montecarlo", "--discrete", str(tiny3), "--controller", "c2", "--gaps", "0.1,0.3,0.9",
                       "--lives", "20", "--json", "--quiet")
    r = json.loads(out)
    assert code == 0 and r["gaps"]["width"] == 0.1 and r["failures"] == 20


def test_an_explicit_slope_prior_is_the_question_s_own(mesh3):
    """optimal_policy(prior=p) with p eq. 14's probabilities of N(µ, σ) answers as the default;
    a prior that is not a distribution over the mesh's slopes is refused."""
    from fivelink_drake.analysis.chain.markov import slope_probabilities
    from fivelink_drake.analysis.questions.policies import optimal_policy
    p = slope_probabilities(mesh3.slopes, 4.0, 2.0)
    a, b = optimal_policy(mesh3, 4.0, 2.0), optimal_policy(mesh3, 4.0, 2.0, prior=p)
    qa, qb = mesh3.question(a, 4.0, 2.0), mesh3.question(b, 4.0, 2.0)
    assert qb.steps_exact_nominal == pytest.approx(qa.steps_exact_nominal, rel=1e-9)
    with pytest.raises(ValueError, match="slope prior"):
        optimal_policy(mesh3, 4.0, 2.0, prior=p[:-1])


def test_a_seeding_walk_that_falls_is_followed_by_another(monkeypatch):
    """A seeding walk that falls keeps its states and is followed by another (seed + SEED_STRIDE);
    with no walk left the refusal is one line. The fall is constructed: the eq. 11 terrain of the
    seeding walks made 100 times rougher (30 cm, 60 cm sines), on which every walk falls."""
    import dataclasses
    from fivelink_drake.analysis.mesh import build
    from fivelink_drake.analysis.mesh.config import MeshConfig
    from fivelink_drake.gaits import load_walking_set
    from fivelink_drake.model import terrain
    cset, _ = load_walking_set("family8", load_model())
    cfg = dataclasses.replace(MeshConfig.named("family"), controllers=tuple(range(1, 9)))
    seeds = build.observe_seed_states(cfg, controllers=cset)
    assert seeds.shape == (100 + 8, 10) and np.all(np.isfinite(seeds))
    rough = tuple((100 * a, w) for a, w in terrain.SINE_TERMS)
    sine = terrain.SineTerrain
    monkeypatch.setattr(terrain, "SineTerrain", lambda: sine(rough))
    monkeypatch.setattr(build, "SEED_WALKS", 3)
    with pytest.raises(ValueError, match="mesh seeding: 3 walks .* fell") as err:
        build.observe_seed_states(cfg, controllers=cset)
    assert "\n" not in str(err.value) and str(err.value).count(" at step ") == 3, str(err.value)
