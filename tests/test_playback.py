"""Meshcat playback (self-contained static HTML) and the Fig. 3 / Fig. 4 plots of a short walk."""
import base64
import re

import numpy as np
import pytest

from fivelink_drake.model.terrain import SineTerrain
from fivelink_drake.plots.figures import write_walk_plots
from fivelink_drake.sim.playback import GROUND, ROBOT, ROOT, draw_walk_ground, ground_samples, write_html
from fivelink_drake.sim.walker import Walker, WalkerOptions

DEG = np.pi / 180
X0 = np.r_[np.array([212.5, 267.5, 0, 0, -60]) * DEG, np.array([-130, 0, 0, 0, 0]) * DEG]  # controller 1


@pytest.fixture(scope="module")
def walk():
    from pydrake.geometry import Meshcat
    meshcat = Meshcat()
    terrain = SineTerrain()
    walker = Walker(options=WalkerOptions(record_trajectory=True), meshcat=meshcat)
    log = walker.walk(X0, 2, 1, terrain)
    assert log.failure is None and len(log.steps) == 2
    draw_walk_ground(meshcat, log, terrain)
    return meshcat, log, terrain


def _embedded_payloads(html):
    return [base64.b64decode(m) for m in re.findall(r"data:application/octet-[a-z]+;base64,([A-Za-z0-9+/=]+)", html)]


def test_static_html_is_self_contained(walk, tmp_path):
    meshcat, log, _ = walk
    path = write_html(meshcat, tmp_path / "walk.html")
    html = path.read_text(encoding="utf-8")
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:500].lower()
    # No server: not the live meshcat's URL, no localhost address, no external script.
    assert meshcat.web_url() not in html
    assert not re.search(r"(https?|wss?)://(localhost|127\.0\.0\.1)", html)
    assert not re.search(r"<script[^>]*\bsrc=", html)
    payload = b"".join(_embedded_payloads(html))
    # The recorded animation (robot poses and the follow transform) and the scene objects.
    assert b"set_animation" in payload
    assert ROBOT.encode() in payload and ROOT.encode() in payload and GROUND.encode() in payload
    assert payload.count(b"set_animation") >= 1 and len(payload) > 50_000


def test_ground_samples_follow_the_walk(walk):
    _, log, terrain = walk
    pts = ground_samples(log, terrain)
    last = log.records[-1]
    assert pts[:, 0].min() < 0 < last.foot[0] + last.diagnostics.length < pts[:, 0].max()
    np.testing.assert_allclose(pts[:, 1], [terrain.ground_for_step(0, (0, 0)).height(x) for x in pts[:, 0]],
                               atol=1e-12)


def test_walk_plots_are_png(walk, tmp_path):
    _, log, _ = walk
    paths = write_walk_plots(log, tmp_path / "plots")
    assert [p.name for p in paths] == ["fig3.png", "fig4.png"]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
