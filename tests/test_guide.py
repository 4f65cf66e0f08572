"""Occupation-guided growth (`analysis.guide`): the frontier indicator on a hand-made chain, and
a guided mesh whose final chain meets its own tolerance."""
import dataclasses

import numpy as np
import pytest

from fivelink_drake.analysis.mesh.artifact import load_mesh
from fivelink_drake.analysis.mesh.config import MeshConfig
from fivelink_drake.analysis.executors import make_executor
from fivelink_drake.analysis.mesh.guide import guided_selection, probes
from fivelink_drake.analysis.mesh.build import build_mesh, observe_seed_states

COLUMNS = np.array([[1, -1.0], [1, 1.0]])


# A mesh of seconds: both controllers on slopes 6 and 10 deg, a sensitivity metric from few
# samples, breadth-first to 40 points and frontier-closed; the tests add guidance to it.
TINY = MeshConfig(controllers=(1, 2), slope_min_deg=6.0, slope_max_deg=10.0, slope_step_deg=4.0, seed_states=6,
                  seed=1, metric="sensitivity", metric_samples=20, metric_walkers=8, metric_steps=3, radius_scale=4.0,
                  threshold=1.0, max_points=40, nominal_seeds=True, frontier_closure=True, batch_rows=64)


def test_frontier_indicator_of_a_hand_made_chain():
    """Point 0 (the start) goes to 1 on slope -1 and to 2 on slope +1; 1 stays at 1 on -1 and
    fails on +1; 2 fails on both. Only 1 -> 1 on slope -1 is a frontier transition. With the
    slope -1 w.p. p, visits from 0 are v0 = 1, v1 = γ p / (1 - γ p), so that transition is used
    v1 · p times per (discounted) life from the nominal point 0."""
    M = np.array([[1, 2], [1, 3], [3, 3]])
    frontier = np.array([[False, False], [True, False], [False, False]])
    p = 0.5  # N(0, σ) puts half its mass on each of the two columns
    gamma = 1 - 1 / 5000
    v1 = gamma * p / (1 - gamma * p)
    d2 = np.where(frontier, 2.0, 0.5)  # threshold 1: only 1 -> 1 on slope -1 lies outside its cell
    sel, _, totals, totals_qsd, _ = guided_selection(M, COLUMNS, {1: 0}, [(1, 0.0, 1.0)], d2, 1.0, 0.1, 0.9)[:5]
    assert totals[0] == pytest.approx(v1 * p, rel=1e-8)
    # From the QSD (all on point 1: λ2 = p, eq. 15's life 1 / (1 - p)) the transition is used
    # p / (1 - p) times per life.
    assert totals_qsd[0] == pytest.approx(p / (1 - p), rel=1e-8)
    assert (sel > 0).tolist() == frontier.tolist() and sel[1, 0] == pytest.approx(max(totals[0], totals_qsd[0]))
    sel, _, _, _, _ = guided_selection(M, COLUMNS, {1: 0}, [(1, 0.0, 1.0)], d2, 1.0, totals_qsd[0] * 1.01, 0.9)[:5]
    assert not sel.any()  # below the tolerance nothing is expanded
    immortal = np.array([[1, 1], [1, 1], [3, 3]])  # once at 1, never fails: not guided
    sel, _, totals, _, _ = guided_selection(immortal, COLUMNS, {1: 0}, [(1, 0.0, 1.0)], d2, 1.0, 0.1, 0.9)[:5]
    assert totals[0] > 1000 and not sel.any()
    assert len(probes([1, 2], [0, 3], [1])) == 6 and ("random", 3.0, 1.0) in probes([1, 2], [0, 3], [1])
    assert probes([2], [0, 3], [1]) == [(2, 0.0, 1.0), (2, 3.0, 1.0)]  # one controller: "random" is the same chain


def test_guided_growth_meets_its_tolerance(tmp_path):
    """Grown breadth-first to a tiny budget (uphill slopes 6 and 10 deg), then guided: the final
    chain's worst guided probe uses the frontier at most `guide_tolerance` times per life (or the
    guided point budget is spent), the guided rounds added points, and the artifact reports the
    indicator per round."""
    base = TINY
    config = dataclasses.replace(base, guide_tolerance=0.5, guide_coverage=0.9, guide_mu_deg=(8.0,),
                                 guide_sigma_deg=(1.5,), guide_max_points=400)
    seeds = observe_seed_states(config)
    result = build_mesh(config, tmp_path / "g.npz", make_executor("serial"), progress=False,
                        seed_fn=lambda c: seeds)
    arrays, meta = load_mesh(tmp_path / "g.npz")
    n = len(arrays["P"])
    guided = np.isfinite(arrays["iter_guide_worst"])
    assert guided.sum() >= 2 and arrays["iter_added"][guided][0] > 0 and "guided" in result.summary()
    _, _, totals, totals_qsd, guided_probes = guided_selection(arrays["M"], arrays["columns"], {1: 0, 2: 1},
                                                   probes([1, 2], [8.0], [1.5]), arrays["dist"],
                                                   config.threshold, 0.5, 0.9)[:5]
    assert guided_probes.any()
    worst = np.maximum(totals, totals_qsd)[guided_probes].max()
    assert worst <= config.guide_tolerance or n >= config.guide_max_points
    assert worst == pytest.approx(arrays["iter_guide_worst"][-1], rel=1e-6)
    from fivelink_drake.analysis.questions.question import analyze
    from fivelink_drake.analysis.questions.mesh import Mesh
    for k, (c, mu, sigma) in enumerate(probes([1, 2], [8.0], [1.5])):  # analyze reports the same indicator
        r = analyze(Mesh(arrays, meta), c, mu, sigma)
        assert r["frontier_per_life"] == pytest.approx(totals[k], rel=1e-6, abs=1e-9)
        assert r["frontier_qsd_per_life"] == pytest.approx(totals_qsd[k], rel=1e-6, abs=1e-9)
    assert MeshConfig(**meta["config"]).digest() == config.digest() != base.digest()
    assert "batch_rows" not in base.mesh_dict()  # how it is computed is not what it is


def test_refinement_adds_points_inside_cells(tmp_path):
    """With guide_refine_points, guided rounds also admit successors that lie inside a cell
    (d² at most the threshold) but farther than guide_refine_threshold from every point: the
    admitted points all lie farther than sqrt(guide_refine_threshold) from any other point, some
    nearer than the threshold, the same config builds the same mesh again, and the refinement
    settings enter the digest only when on. (This mesh is too small to catch a random ARPACK
    start; `test_markov.test_perron_gives_the_same_digits_every_call` does.)"""
    config = dataclasses.replace(TINY, guide_tolerance=0.5, guide_mu_deg=(8.0,), guide_sigma_deg=(1.5,),
                                 guide_max_points=300)
    refined = dataclasses.replace(config, guide_refine_points=40, guide_refine_threshold=0.25)
    assert refined.digest() != config.digest()
    seeds = observe_seed_states(refined)
    build_mesh(refined, tmp_path / "r.npz", make_executor("serial"), progress=False, seed_fn=lambda c: seeds)
    arrays, meta = load_mesh(tmp_path / "r.npz")
    build_mesh(refined, tmp_path / "again.npz", make_executor("serial"), progress=False, seed_fn=lambda c: seeds)
    assert load_mesh(tmp_path / "again.npz")[1]["checksum"] == meta["checksum"]  # the same mesh again
    from scipy.spatial import cKDTree
    z = arrays["P"] @ arrays["metric"].T
    d = cKDTree(z).query(z, k=2)[0][arrays["parent_iteration"] > 0, 1]  # seeds are not thresholded
    assert d.min() ** 2 > refined.guide_refine_threshold
    assert (d ** 2 <= refined.threshold).sum() > 0
    with pytest.raises(ValueError, match="guide_refine_threshold"):
        dataclasses.replace(refined, guide_refine_threshold=2.0)


def test_walk_states_follow_the_real_map():
    """`guide.walk_states` on a toy map (x₀ += slope, failure beyond |x₀| > 2.5): a walker takes
    the column its weights give (probability 1 here), stops at its failure, and the states come
    in (step, walker) order with their columns."""
    from fivelink_drake.analysis.mesh.guide import walk_states
    columns = np.array([[1, -1.0], [1, 1.0]])

    def step(X, c, s):
        nxt = X.copy()
        nxt[:, 0] += s
        return {"codes": (np.abs(nxt[:, 0]) > 2.5).astype(np.int8), "x_next": nxt}
    weights = np.array([[0.0, 1.0], [1.0, 0.0]])  # walker 0 always uphill (+1), walker 1 always -1
    S, k = walk_states(step, np.zeros((2, 10)), weights, columns, 5, np.random.default_rng(0))
    assert S[:, 0].tolist() == [1, -1, 2, -2] and k.tolist() == [1, 0, 1, 0]  # both fail at their 3rd step
    S, k = walk_states(step, np.zeros((400, 10)), np.full((400, 2), 0.5), columns, 1, np.random.default_rng(1))
    assert 150 < (k == 1).sum() < 250 and np.array_equal(S[:, 0], columns[k, 1])


def test_walk_guided_points_lie_outside_the_mesh(tmp_path):
    """With guide_walk_lives, guided rounds also admit states of real walks (origin parent -2)
    that lie outside every cell: each is farther than the threshold from every point admitted
    before it; the same config builds the same mesh again; the settings enter the digest only
    when on; bad values are named."""
    config = dataclasses.replace(TINY, guide_tolerance=0.05, guide_mu_deg=(8.0,), guide_sigma_deg=(1.5, 3.0),
                                 guide_max_points=4000)
    walked = dataclasses.replace(config, guide_walk_lives=8, guide_walk_steps=5)
    assert walked.digest() != config.digest()
    seeds = observe_seed_states(walked)
    build_mesh(walked, tmp_path / "w.npz", make_executor("serial"), progress=False, seed_fn=lambda c: seeds)
    arrays, meta = load_mesh(tmp_path / "w.npz")
    build_mesh(walked, tmp_path / "again.npz", make_executor("serial"), progress=False, seed_fn=lambda c: seeds)
    assert load_mesh(tmp_path / "again.npz")[1]["checksum"] == meta["checksum"]
    z = arrays["P"] @ arrays["metric"].T
    walk = np.flatnonzero(arrays["origin_parent"] == -2)
    assert len(walk) > 0
    for i in walk:
        assert np.min(np.sum((z[:i] - z[i]) ** 2, axis=1)) > walked.threshold
    with pytest.raises(ValueError, match="guide_walk_steps"):
        dataclasses.replace(walked, guide_walk_steps=0)


def test_far_successors_leave_the_mesh(tmp_path):
    """With frontier_far, a successor farther than it from every point goes to the failure
    state (not snapped), while cause and dist still record the step and its distance."""
    config = dataclasses.replace(TINY, frontier_far=2.0)
    seeds = observe_seed_states(config)
    build_mesh(config, tmp_path / "f.npz", make_executor("serial"), progress=False, seed_fn=lambda c: seeds)
    arrays, _ = load_mesh(tmp_path / "f.npz")
    n, d = len(arrays["P"]), arrays["dist"]
    far = np.nan_to_num(d) > 2.0
    assert far.any() and np.all(arrays["M"][far] == n) and np.all(arrays["cause"][far] == 0)
    assert np.all(arrays["M"][(arrays["cause"] == 0) & ~far] < n)
    with pytest.raises(ValueError, match="frontier_far"):
        dataclasses.replace(config, frontier_far=0.5)


def test_self_snapped_successors_leave_the_mesh(tmp_path):
    """With frontier_self_fails, a successor that lies outside its own point's cell but would
    be snapped back onto that point goes to the failure state (the step itself is ok), and
    every other transition is the plain build's. The tiny build has a few such self-snaps (4 of
    432 transitions here) but how many rests on its last bits: the rule itself is checked on a
    hand-made mesh (`test_stepped_self_snaps_and_far_successors_leave_a_hand_made_mesh`)."""
    config = TINY
    seeds = observe_seed_states(config)
    strict = dataclasses.replace(config, frontier_self_fails=True)
    assert strict.digest() != config.digest()
    for cfg, name in ((config, "plain.npz"), (strict, "strict.npz")):
        build_mesh(cfg, tmp_path / name, make_executor("serial"), progress=False, seed_fn=lambda c: seeds)
    (a, _), (b, _) = load_mesh(tmp_path / "plain.npz"), load_mesh(tmp_path / "strict.npz")
    own = np.arange(len(a["P"]))[:, None]
    selfsnap = (a["M"] == own) & (np.nan_to_num(a["dist"]) > config.threshold)
    assert np.all(b["M"][selfsnap] == len(b["P"])) and np.all(b["cause"][selfsnap] == 0)
    assert np.array_equal(a["M"][~selfsnap], b["M"][~selfsnap])


def test_guided_config_errors():
    with pytest.raises(ValueError, match="nominal_seeds"):
        MeshConfig(guide_tolerance=0.1, guide_mu_deg=(0.0,), guide_sigma_deg=(1.0,))
    with pytest.raises(ValueError, match="guide_sigma_deg"):
        MeshConfig(guide_tolerance=0.1, nominal_seeds=True, frontier_closure=True, guide_mu_deg=(0.0,))
    with pytest.raises(ValueError, match="guide_coverage"):
        MeshConfig(guide_tolerance=0.1, nominal_seeds=True, frontier_closure=True, guide_mu_deg=(2.0,),
                   guide_sigma_deg=(1.0,), guide_coverage=1.5)


def test_every_shipped_config_loads():
    """configs/*.toml all load and pass the config checks; the scoped controller-2 config has
    one controller, 21 probes (no duplicate "random") and the self-snap rule in its digest."""
    from fivelink_drake.analysis.mesh.config import names
    loaded = {name: MeshConfig.named(name) for name in names()}
    assert {"default", "c2", "paper", "ci"} <= set(loaded)
    c2 = loaded["c2"]
    assert c2.controllers == (2,) and c2.frontier_self_fails and c2.mesh_dict()["frontier_self_fails"]
    assert len(probes(c2.controllers, c2.guide_mu_deg, c2.guide_sigma_deg)) == 21
    assert not loaded["default"].mesh_dict()["frontier_self_fails"]


def test_a_config_extends_another(tmp_path):
    """``extends = NAME``: the named config's settings, this file's on top (family8 is family with
    a smaller guided budget and the self-snap rule); a loop or a missing base is named in one line."""
    family, family8 = MeshConfig.named("family"), MeshConfig.named("family8")
    assert dataclasses.replace(family, guide_max_points=60000, frontier_self_fails=True) == family8
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(f'extends = "{b}"\n[mesh]\nseed = 3\n')
    b.write_text('extends = "ci"\n[mesh]\nseed = 2\nseed_states = 4\n')
    got = MeshConfig.load(a)
    assert (got.seed, got.seed_states) == (3, 4) and got.threshold == MeshConfig.named("ci").threshold
    b.write_text(f'extends = "{a}"\n')
    with pytest.raises(ValueError, match="extends must name another config"):
        MeshConfig.load(a)
    b.write_text('extends = "nope"\n')
    with pytest.raises(ValueError, match="'nope' is neither a config name"):
        MeshConfig.load(a)


def test_requested_columns_unite_the_selecting_probes_masks():
    from fivelink_drake.analysis.mesh.guide import requested_columns
    takes = (np.array([0, 5]), np.array([5, 7]))
    masks = np.array([[True, False, False], [False, False, True]])
    got = requested_columns(takes, masks, [5, 7, 0, -1, 3])
    assert got.tolist() == [[True, False, True], [False, False, True], [True, False, False],
                            [False, False, False], [False, False, False]]


def test_guided_points_step_only_the_columns_their_probes_use(tmp_path, capsys):
    """With guide_column_weight w, a guided point is stepped only on the columns its selecting
    probes weigh at least w (N(7°, 1°) on slopes 6 and 10: 0.84 / 0.16 per controller, so
    w = 0.3 asks for slope 6 only); every other (point, column) borrows the transition of the
    nearest point (metric) that stepped that column, with d² at least the squared distance to
    it. The chain is closed, `cause` is -1 exactly where borrowed, the same config builds the
    same mesh with another batch size, analyze's frontier indicator is the builder's, and bad
    weights are named."""
    config = dataclasses.replace(TINY, guide_tolerance=0.05, guide_mu_deg=(7.0,), guide_sigma_deg=(1.0,),
                                 guide_max_points=4000, guide_refine_points=200, guide_column_weight=0.3)
    assert config.digest() != dataclasses.replace(config, guide_column_weight=0.0).digest()
    seeds = observe_seed_states(config)
    build_mesh(config, tmp_path / "l.npz", make_executor("serial"), progress=False, seed_fn=lambda c: seeds)
    arrays, meta = load_mesh(tmp_path / "l.npz")
    src, M, dist = arrays["borrowed_from"], arrays["M"], arrays["dist"]
    borrowed = src >= 0
    assert 0 < borrowed.sum() < borrowed.size and (M >= 0).all()
    assert np.array_equal(arrays["cause"] < 0, borrowed) and (~borrowed).any(axis=1).all()
    assert not borrowed[arrays["parent_iteration"] <= 2].any()  # breadth-first points: every column
    z = arrays["P"] @ arrays["metric"].T
    for i, k in zip(*np.nonzero(borrowed)):
        have = np.flatnonzero(~borrowed[:, k])
        d = np.linalg.norm(z[have] - z[i], axis=1)
        j = src[i, k]
        assert not borrowed[j, k] and M[i, k] == M[j, k]
        assert np.linalg.norm(z[j] - z[i]) == pytest.approx(d.min(), rel=1e-9)
        assert dist[i, k] >= np.linalg.norm(z[j] - z[i]) ** 2 * (1 - 1e-5)
    other = dataclasses.replace(config, batch_rows=7)
    build_mesh(other, tmp_path / "b7.npz", make_executor("serial"), progress=False, seed_fn=lambda c: seeds)
    assert load_mesh(tmp_path / "b7.npz")[1]["checksum"] == meta["checksum"]
    _, _, totals, totals_qsd, guided_probes = guided_selection(M, arrays["columns"], {1: 0, 2: 1},
                                                              probes([1, 2], [7.0], [1.0]), dist,
                                                              config.threshold, 0.05, 0.9)[:5]
    from fivelink_drake.analysis.questions.question import analyze
    from fivelink_drake.analysis.questions.mesh import Mesh
    for k, (c, mu, sigma) in enumerate(probes([1, 2], [7.0], [1.0])):
        assert analyze(Mesh(arrays, meta), c, mu, sigma)["frontier_per_life"] == pytest.approx(totals[k], rel=1e-6, abs=1e-9)
    with pytest.raises(ValueError, match="guide_column_weight"):
        dataclasses.replace(config, guide_column_weight=1.5)
    from fivelink_drake.cli import main
    main(["mesh-info", "--mesh", str(tmp_path / "l.npz")])
    assert f"borrowed transitions (column selection, never stepped): {borrowed.sum()} of {borrowed.size}" in \
        capsys.readouterr().out


def _hand_made(self_fails, far=0.0, threshold=0.5):
    """A `GuidedGrowth` (the snapping and borrowing of `build.MeshBuilder`) whose metric
    coordinates are the states themselves, with the given frontier rules."""
    from types import SimpleNamespace
    from fivelink_drake.analysis.mesh.guided import GuidedGrowth

    class Mesh(GuidedGrowth):
        config = SimpleNamespace(frontier_self_fails=self_fails, frontier_far=far, threshold=threshold)

        def _z(self, X):
            return np.asarray(X, float)
    return Mesh()


def _lending(P, M, d2, stepped, self_fails, threshold=0.5):
    """`GuidedGrowth._borrow` on a hand-made mesh: (M, d2, source) after the unstepped rows
    borrow their nearest lender's transition."""
    M, d2, source = M.copy(), d2.copy(), np.full(M.shape, -1)
    _hand_made(self_fails, threshold=threshold)._borrow(np.asarray(P, float), M, d2, source, stepped)
    return M, d2, source


def test_stepped_self_snaps_and_far_successors_leave_a_hand_made_mesh():
    """`_snap` on points 0, 2, 10 of a line (threshold 0.5, two columns): point 0's successors
    0.9 (its own point from d² 0.81: a self-snap from outside its cell) and 0.3 (its own point
    from inside), point 1's 0.2 (point 0) and a failed step, point 2's -25 (point 0 from d² 625)
    and 10.2 (itself from inside). frontier_self_fails sends the first to failure (3),
    frontier_far = 2 the fifth; the failed step fails either way; d² is kept for each."""
    P = np.array([[0.0], [2.0], [10.0]])
    X = np.array([[[0.9], [0.3]], [[0.2], [np.nan]], [[-25.0], [10.2]]])
    ok = np.isfinite(X[..., 0])
    plain, d2 = _hand_made(False)._snap(P, X, ok)
    assert plain.tolist() == [[0, 0], [0, 3], [0, 2]]
    np.testing.assert_allclose(d2, [[0.81, 0.09], [0.04, np.nan], [625.0, 0.04]])
    assert _hand_made(True)._snap(P, X, ok)[0].tolist() == [[3, 0], [0, 3], [0, 2]]
    assert _hand_made(False, far=2.0)._snap(P, X, ok)[0].tolist() == [[0, 0], [0, 3], [3, 2]]
    assert _hand_made(True, far=2.0)._snap(P, X, ok)[0].tolist() == [[3, 0], [0, 3], [3, 2]]


def test_borrowed_self_snaps_from_outside_their_cell_fail_with_the_self_snap_rule():
    """With frontier_self_fails, a borrowed transition that lands on its own point (its lender's
    successor is that point) from farther than the threshold goes to failure, as a stepped
    self-snap does; every other borrowed transition is its lender's. A hand-made mesh on a line
    (points 0, 1, 5, 0.1; threshold 0.5): point 0 stepped both columns, to point 1 on column 0
    and to point 3 on column 1, with d² 0.01. On column 0 point 1 borrows 0's successor, itself,
    from d² = (1 + 0.1)² (fails); point 2 borrows successor 1 (kept). On column 1 point 3
    borrows itself from d² = (0.1 + 0.1)², inside its cell (kept)."""
    P = [[0.0], [1.0], [5.0], [0.1]]
    n = len(P)
    M = np.array([[1, 3], [0, 0], [0, 0], [0, 0]])
    d2 = np.array([[0.01, 0.01]] + [[np.nan, np.nan]] * 3)
    stepped = np.array([[True, True]] + [[False, False]] * 3)
    lent = np.array([[1, 3], [1, 3], [1, 3], [1, 3]])
    M_rule, d2_rule, source = _lending(P, M, d2, stepped, self_fails=True)
    assert source.tolist() == [[-1, -1], [0, 0], [0, 0], [0, 0]]
    assert d2_rule[1, 0] == pytest.approx(1.21) and d2_rule[3, 1] == pytest.approx(0.04)
    fails = np.zeros(M.shape, bool)
    fails[1, 0] = True  # the one borrowed self-snap from outside its cell
    assert np.all(M_rule[fails] == n) and np.array_equal(M_rule[~fails], lent[~fails])
    M_plain, _, _ = _lending(P, M, d2, stepped, self_fails=False)
    assert np.array_equal(M_plain, lent)  # without the rule every borrowed transition is its lender's


def test_a_guided_build_with_borrowing_keeps_the_self_snap_rule(tmp_path):
    """With frontier_self_fails and guide_column_weight, every borrowed transition of a real build
    is its lender's or (a self-snap from outside its cell) failure, and no transition, stepped or
    borrowed, is a self-snap from outside its cell. Whether the build produces a borrowed
    self-snap at all depends on its last bits (it does not on an AMD EPYC): the rule itself is
    checked on a hand-made mesh above."""
    config = dataclasses.replace(TINY, guide_tolerance=0.05, guide_mu_deg=(7.0,), guide_sigma_deg=(1.0,),
                                 guide_max_points=4000, guide_refine_points=200, guide_column_weight=0.3,
                                 frontier_self_fails=True)
    seeds = observe_seed_states(config)
    build_mesh(config, tmp_path / "s.npz", make_executor("serial"), progress=False, seed_fn=lambda c: seeds)
    arrays, _ = load_mesh(tmp_path / "s.npz")
    src, M, dist = arrays["borrowed_from"], arrays["M"], np.nan_to_num(arrays["dist"])
    n, own = len(M), np.arange(len(M))[:, None]
    i, k = np.nonzero(src >= 0)
    assert len(i)  # the build borrowed (guide_column_weight)
    lent = M[src[i, k], k]
    fails = (lent == i) & (dist[i, k] > config.threshold)
    assert np.all(M[i[fails], k[fails]] == n) and np.array_equal(M[i[~fails], k[~fails]], lent[~fails])
    assert not np.any((M == own) & (dist > config.threshold))  # no self-snap from outside its cell, of either kind


def test_a_column_lazy_build_interrupted_mid_round_resumes_to_the_same_mesh(tmp_path):
    """The rows a round asks for (borrowed transitions to step, new points' columns) are kept in
    the checkpoint: a build stopped inside a guided round and resumed gives the artifact of an
    uninterrupted build."""
    from fivelink_drake.analysis.executors import SerialExecutor

    class Stops(SerialExecutor):
        def __init__(self, after):
            self.left = after

        def run(self, tasks, fn=None):
            for item in super().run(tasks, fn):
                if self.left == 0:
                    raise KeyboardInterrupt
                self.left -= 1
                yield item
    config = dataclasses.replace(TINY, guide_tolerance=0.05, guide_mu_deg=(7.0,), guide_sigma_deg=(1.0,),
                                 guide_max_points=4000, guide_column_weight=0.3, batch_rows=8)
    seeds = observe_seed_states(config)
    build_mesh(config, tmp_path / "clean.npz", make_executor("serial"), progress=False, seed_fn=lambda c: seeds)
    clean = load_mesh(tmp_path / "clean.npz")[1]["checksum"]
    out = tmp_path / "stopped.npz"
    with pytest.raises(KeyboardInterrupt):  # 55 batches of 8 rows: inside the first guided rounds
        build_mesh(config, out, Stops(55), progress=False, seed_fn=lambda c: seeds)
    assert not out.exists()
    state = np.load(str(out) + ".ckpt/state.npz")
    guide_worst = state["stats"][:, list(state["stat_keys"]).index("guide_worst")]
    assert np.isfinite(guide_worst[-1])  # the stop came while stepping rows a guided round asked for
    assert not np.array_equal(state["pending"], np.arange(state["pending"][0], state["pending"][-1] + 1))
    build_mesh(config, out, make_executor("serial"), resume=True, progress=False, seed_fn=lambda c: seeds)
    assert load_mesh(out)[1]["checksum"] == clean


def _selection(totals, totals_qsd, takes_qsd, priority):
    from fivelink_drake.analysis.mesh.guide import Selection
    n = len(totals)
    return Selection(np.asarray(priority, float), np.zeros(len(priority)), np.asarray(totals, float),
                     np.asarray(totals_qsd, float), np.ones(n, bool), (), tuple(takes_qsd), tuple(takes_qsd))


def test_trapped_probes_are_those_whose_qsd_indicator_dwarfs_the_nominal_one():
    """A probe is trapped when its QSD indicator exceeds TRAP_FACTOR times its nominal one (at
    least the tolerance); `trap_rows` are the QSD selections of the trapped probes only, by
    priority."""
    from fivelink_drake.analysis.mesh.guide import TRAP_FACTOR, trap_rows, trapped
    sel = _selection([0.01, 1.0, 0.02], [5.0, 2.0, 0.1], [np.array([3, 1]), np.array([0]), np.array([2])],
                     [0.0, 0.5, 0.0, 0.9, 0.0])
    assert TRAP_FACTOR == 10 and trapped(sel, 0.05).tolist() == [True, False, False]
    assert trap_rows(sel, 0.05).tolist() == [3, 1]
    assert trap_rows(sel, 1.0).tolist() == []  # 5 < 10 x max(0.01, 1.0)


def test_repair_rounds_come_after_the_point_budget_and_are_bounded(tmp_path):
    """Below guide_max_points a round may admit every selection up to the budget; from there,
    only REPAIR_ROUNDS rounds of trapped probes' QSD selections up to guide_repair_points more,
    and nothing without a repair budget; nothing at all (refinement included) once no probe
    exceeds the tolerance."""
    from fivelink_drake.analysis.mesh.build import MeshBuilder
    from fivelink_drake.analysis.mesh.guided import REPAIR_ROUNDS
    config = dataclasses.replace(TINY, guide_tolerance=0.05, guide_mu_deg=(7.0,), guide_sigma_deg=(1.0,),
                                 guide_max_points=100, guide_repair_points=10)
    builder = MeshBuilder(config, tmp_path / "m.npz", progress=False)
    sel = _selection([0.01, 1.0], [5.0, 2.0], [np.array([3]), np.array([1])], [0.0, 0.5, 0.0, 0.9])
    limit, order, fine = builder._round_plan(np.zeros((50, 10)), [{"points": 40}], sel)
    assert limit == 100 and order.tolist() == [3, 1] and fine.tolist() == []
    stats = [{"points": 40}, {"points": 100}]
    limit, order, fine = builder._round_plan(np.zeros((100, 10)), stats, sel)
    assert limit == 110 and order.tolist() == [3]
    stats += [{"points": 101}] * REPAIR_ROUNDS
    assert builder._round_plan(np.zeros((103, 10)), stats, sel)[1].tolist() == []
    plain = MeshBuilder(dataclasses.replace(config, guide_repair_points=0), tmp_path / "p.npz", progress=False)
    limit, order, _ = plain._round_plan(np.zeros((100, 10)), stats[:2], sel)
    assert limit == 100 and order.tolist() == []
    calm = _selection([0.01, 0.04], [0.03, 0.05], [np.array([3]), np.array([1])], [0.0, 0.5, 0.0, 0.9])
    limit, order, fine = builder._round_plan(np.zeros((50, 10)), [{"points": 40}], calm)
    assert limit == 50 and order.tolist() == [] and fine.tolist() == []  # converged: the growth ends
    assert config.digest() != plain.config.digest()
    with pytest.raises(ValueError, match="guide_repair_points"):
        dataclasses.replace(config, guide_max_points=0)


def test_cover_and_qsd_uses_equal_their_dense_definitions():
    """The selection's two shortcuts are exact: `_top_cover` (sorting only the positive uses)
    takes what the stable descending order of all uses cut at coverage takes — with zeros,
    tiny negative solver noise, ties and a coverage of 1 whose cut passes the positives — and
    `qsd_uses` at flat indices is min(eq. 15, cap) · qsd[i] · W[i, k], zero off the kept points."""
    from fivelink_drake.analysis.mesh.guide import _top_cover, qsd_uses

    def dense(u, target):
        order = np.argsort(-u, kind="stable")
        return order[:int(np.searchsorted(np.cumsum(u[order]), target)) + 1]

    rng = np.random.default_rng(3)
    u = rng.random(5000) * (rng.random(5000) < 0.3)
    u[rng.integers(0, 5000, 50)] = -1e-19  # a solve's noise
    u[:20] = u[20]  # ties
    for coverage in (0.1, 0.9, 1.0, 1.5):
        target = coverage * float(u.sum())
        assert np.array_equal(_top_cover(u, target), dense(u, target))
    n, k = 30, 4
    W = rng.random((n, k))
    keep = np.array([2, 5, 7, 11])
    qsd = np.array([0.1, 0.2, 0.3, 0.4])
    flat = rng.choice(n * k, 50, replace=False)
    full = np.zeros((n, k))
    full[keep] = min(1 / (1 - 0.99), 60.0) * qsd[:, None] * W[keep]
    assert np.array_equal(qsd_uses(0.99, qsd, keep, W, flat, life_cap=60.0), full.ravel()[flat])
