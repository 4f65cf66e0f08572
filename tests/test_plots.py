"""The walk figures (Fig. 4: one panel per coordinate) and the mesh's Figs. 5-6 colours."""
import numpy as np
import pytest

from fivelink_drake.plots import figures

DEG = np.pi / 180
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def captured(monkeypatch):
    """The figures passed to `figures._save` (still written to disk)."""
    figs = []
    save = figures._save

    def keep(fig, path):
        figs.append(fig)
        return save(fig, path)
    monkeypatch.setattr(figures, "_save", keep)
    return figs


def _states(n=40, seed=0):
    """Pre-impact-like states whose coordinates have very different spreads (rad, rad/s)."""
    rng = np.random.default_rng(seed)
    centre = np.r_[np.array([212.0, 267.0, 0.0, -1.0, -60.0]) * DEG, np.array([-130.0, 0, 0.2, 0, 0.5]) * DEG]
    spread = np.r_[np.array([5.0, 20.0, 0.05, 0.5, 2.0]) * DEG, np.array([30.0, 100.0, 0.1, 3.0, 10.0]) * DEG]
    return centre + spread * rng.uniform(-1, 1, (n, 10))


def test_fig4_has_one_panel_per_coordinate_with_its_own_scale(captured, tmp_path):
    X = _states()
    c = np.where(np.arange(len(X)) % 3 == 0, 2, 1)
    path = figures.fig4(X, c, tmp_path / "fig4.png")
    assert path.read_bytes()[:8] == PNG
    axes = captured[0].axes
    assert len(axes) == 8
    Xd = X / DEG
    for k, ax in enumerate(axes):
        row, col = divmod(k, 4)
        xi, j = 5 * row, 5 * row + col + 1
        assert ax.get_xlabel() == ("q1 (deg)" if row == 0 else "q̇1 (deg/s)")
        assert ax.get_ylabel().startswith(figures.ANGLE_LABELS[col + 1] if row == 0 else figures.RATE_LABELS[col + 1])
        lo, hi = ax.get_ylim()
        assert lo <= Xd[:, j].min() and Xd[:, j].max() <= hi
        assert hi - lo < 1.5 * np.ptp(Xd[:, j])  # its own scale: the tiny q3 is not squashed
        xlo, xhi = ax.get_xlim()
        assert xlo <= Xd[:, xi].min() and Xd[:, xi].max() <= xhi
        groups = ax.collections
        assert sorted(len(g.get_offsets()) for g in groups) == sorted([int(np.sum(c == 1)), int(np.sum(c == 2))])
    legend = [t.get_text() for t in axes[0].get_legend().get_texts()]
    assert legend == [f"controller 1 (n={np.sum(c == 1)})", f"controller 2 (n={np.sum(c == 2)})"]


def test_fig4_takes_one_id_for_all_states_and_refuses_no_states(captured, tmp_path):
    figures.fig4(_states(5), 2, tmp_path / "one.png")
    assert [len(g.get_offsets()) for g in captured[0].axes[3].collections] == [5]
    with pytest.raises(ValueError, match="at least one"):
        figures.fig4(np.zeros((0, 10)), 1, tmp_path / "none.png")


def _pair_mesh():
    """Five points: two seeds, a child of seed 0 under controller 2, its child under 1, and that
    one's child under 2 (columns: (1, -8), (1, 0), (2, -8), (2, 0))."""
    return {"columns": np.array([[1, -8], [1, 0], [2, -8], [2, 0]], float),
            "origin_parent": np.array([-1, -1, 0, 2, 3]), "origin_column": np.array([-1, -1, 2, 1, 3]),
            "P": _states(5)}


def test_controller_pairs_are_previous_then_current():
    from fivelink_drake.plots.safety import controller_pairs
    assert controller_pairs(_pair_mesh()).tolist() == [[-1, -1], [-1, -1], [-1, 2], [2, 1], [1, 2]]


def test_controller_pairs_on_the_ci_mesh(ci_mesh):
    from fivelink_drake.analysis.mesh.artifact import load_mesh
    from fivelink_drake.plots.safety import controller_pairs
    mesh, _ = load_mesh(ci_mesh)
    pairs = controller_pairs(mesh)
    seed = mesh["origin_column"] < 0
    assert np.all(pairs[seed] == -1) and np.all(pairs[~seed, 1] == mesh["columns"][mesh["origin_column"][~seed], 0])
    child = ~seed & (mesh["origin_parent"] >= 0)
    np.testing.assert_array_equal(pairs[child, 0], pairs[mesh["origin_parent"][child], 1])
    assert {(1, 1), (1, 2), (2, 1), (2, 2)} <= set(map(tuple, pairs.tolist()))


def test_pair_plots_draw_every_point_once_per_panel(monkeypatch, tmp_path, ci_mesh):
    from fivelink_drake.analysis.mesh.artifact import load_mesh
    from fivelink_drake.plots import safety
    figs = []
    save = safety._save
    monkeypatch.setattr(safety, "_save", lambda fig, path: (figs.append(fig), save(fig, path))[1])
    mesh, _ = load_mesh(ci_mesh)
    paths = safety.write_pair_plots(mesh, tmp_path)
    assert [p.name for p in paths] == ["fig5.png", "fig6.png"] and all(p.read_bytes()[:8] == PNG for p in paths)
    n = len(mesh["P"])
    for fig, coords in zip(figs, (safety.PANELS["fig7"], safety.PANELS["fig8"])):
        assert len(fig.axes) == len(coords)
        for ax, j in zip(fig.axes, coords):
            assert ax.get_ylabel() == safety.LABELS[j] and ax.get_xlabel() == safety.LABELS[0]
            assert sum(len(c.get_offsets()) for c in ax.collections) == n
        labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert any(t.startswith("seed or child of a seed") for t in labels) and "1 → 2 (" in " ".join(labels)
        counts = [int(t.rsplit("(", 1)[1].rstrip(")")) for t in labels]
        assert counts == sorted(counts, reverse=True)  # the small groups are drawn on top
        assert sum(int(t.rsplit("(", 1)[1].rstrip(")")) for t in labels) == n
