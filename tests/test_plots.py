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
        span = figures.MIN_SPAN_DEG if row == 0 else figures.MIN_SPAN_DEG_S
        assert hi - lo < 1.5 * max(np.ptp(Xd[:, j]), span)  # its own scale: the tiny q3 is not squashed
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


@pytest.fixture(scope="module")
def short_walk():
    """A 2-step walk of the Drake walker on level ground, with its trajectory: a settled gait
    whose pre-impact states differ by integrator noise (1e-5 deg in q2)."""
    from fivelink_drake.control.params import CONTROLLERS
    from fivelink_drake.nominal import reference_guess
    from fivelink_drake.sim.walker import Walker, WalkerOptions
    return Walker(options=WalkerOptions(record_trajectory=True)).walk(reference_guess(CONTROLLERS[1]), 2, 1)


def _overlaps(boxes, vertical: bool) -> list:
    """Pairs of neighbouring tick-label boxes that touch or overlap along the axis."""
    key = (lambda b: b.y0) if vertical else (lambda b: b.x0)
    boxes = sorted(boxes, key=key)
    return [(a, b) for a, b in zip(boxes, boxes[1:])
            if (b.y0 < a.y1 + 1 if vertical else b.x0 < a.x1 + 2)]


def _assert_legible(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    canvas = FigureCanvasAgg(fig)  # the figure was closed after saving: draw it again as it was saved
    canvas.draw()
    renderer = canvas.get_renderer()
    for ax in fig.axes:
        for axis, vertical, (lo, hi) in ((ax.xaxis, False, ax.get_xlim()), (ax.yaxis, True, ax.get_ylim())):
            assert axis.get_offset_text().get_text() == "", (ax.get_ylabel(), axis.get_offset_text().get_text())
            shown = [(t, loc) for t, loc in zip(axis.get_ticklabels(), axis.get_ticklocs())
                     if t.get_visible() and t.get_text() and min(lo, hi) <= loc <= max(lo, hi)]
            if not shown:
                continue  # the shared time axis' labels are drawn on the bottom row only
            assert len(shown) >= 2, (ax.get_ylabel(), [t.get_text() for t, _ in shown])
            texts = [t.get_text() for t, _ in shown]
            assert not any("e" in x.lower() for x in texts), texts  # no scientific notation
            bad = _overlaps([t.get_window_extent(renderer) for t, _ in shown], vertical)
            assert not bad, (ax.get_ylabel(), texts)


def test_walk_figures_of_a_short_walk_are_legible(short_walk, captured, tmp_path):
    figures.write_walk_plots(short_walk, tmp_path)
    fig3, fig4 = captured
    for fig in (fig3, fig4):
        _assert_legible(fig)
    for k, ax in enumerate(fig4.axes):  # a near-constant coordinate shows at least the minimum span
        lo, hi = ax.get_ylim()
        assert hi - lo >= (figures.MIN_SPAN_DEG if k < 4 else figures.MIN_SPAN_DEG_S) - 1e-9, ax.get_ylabel()


def test_fig3_keeps_the_torso_angle_out_of_the_relative_panels(short_walk, captured, tmp_path):
    figures.fig3(short_walk, tmp_path / "fig3.png")
    axes = {ax.get_ylabel(): ax for ax in captured[0].axes}
    relative = [line.get_label() for line in axes["Relative angles (deg)"].get_lines()]
    assert relative == ["q1", "q2", "q3", "q4"]
    assert [line.get_label() for line in axes["Relative velocities (deg/s)"].get_lines()] == ["q̇1", "q̇2", "q̇3", "q̇4"]
    torso = axes["Torso angle (deg)"].get_lines()
    assert len(torso) == 1 and torso[0].get_label().startswith("q5")
    assert axes["Torso rate (deg/s)"].get_lines()[0].get_label().startswith("q̇5")


def test_fig4_of_many_states_is_legible_too(captured, tmp_path):
    figures.fig4(_states(400, seed=2), 1, tmp_path / "fig4.png")
    _assert_legible(captured[0])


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
