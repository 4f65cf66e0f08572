"""Meshcat playback (self-contained static HTML, opened in headless Chromium) and the Fig. 3 /
Fig. 4 plots of a short walk.

The browser tests need Debian's ``chromium`` (``.ci/run`` installs it); without it they fail,
unless FIVELINK_SKIP_BROWSER=1 is set.
"""
import base64
import html as html_lib
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from fivelink_drake.model.terrain import SineTerrain
from fivelink_drake.plots.convention import convention_figure
from fivelink_drake.plots.figures import write_walk_plots
from fivelink_drake.sim.overlay import STATUS_ID, TITLE_ID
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


def test_page_is_titled_and_captioned(walk, tmp_path):
    meshcat, log, _ = walk
    html = write_html(meshcat, tmp_path / "walk.html", log, controller=1, terrain="sine").read_text()
    title = "fivelink walk: controller 1, sine terrain, 2 steps, no fall"
    assert f"<title>{title}</title>" in html and "Drake MeshCat" not in html
    assert f'id="{TITLE_ID}"' in html and f'id="{STATUS_ID}"' in html
    duration = log.records[-1].t_end
    # Recorded at 30 frames a second: the viewer script (~2.2 MB) plus well under 100 kB a second.
    assert len(html) < 2_300_000 + 100_000 * duration


def test_convention_figure_is_png(tmp_path, dynamics):
    data = convention_figure(tmp_path / "angles.png", dynamics=dynamics).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


# --- in the browser ---------------------------------------------------------------------------------
ROOT_DIR = Path(__file__).resolve().parents[1]
# Injected first into a copy of the page: records every uncaught error and rejected promise.
ERROR_TRAP = ("<script>window.addEventListener('error', e => document.documentElement.setAttribute("
              "'data-js-errors', (document.documentElement.getAttribute('data-js-errors') || '') + e.message + ';'));"
              "window.addEventListener('unhandledrejection', e => document.documentElement.setAttribute("
              "'data-js-errors', (document.documentElement.getAttribute('data-js-errors') || '') + e.reason + ';'));"
              "</script>")
BROWSER_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--enable-logging=stderr", "--v=0"]


@pytest.fixture(scope="module")
def chromium():
    if os.environ.get("FIVELINK_SKIP_BROWSER") == "1":
        pytest.skip("FIVELINK_SKIP_BROWSER=1")
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    assert path, "chromium is needed for the playback tests: apt-get install -y chromium (or FIVELINK_SKIP_BROWSER=1)"
    return path


@pytest.fixture(scope="module")
def page(walk, tmp_path_factory):
    meshcat, log, _ = walk
    return write_html(meshcat, tmp_path_factory.mktemp("page") / "walk.html", log, controller=1, terrain="sine")


def test_page_loads_without_errors_and_the_caption_follows_the_clock(chromium, page, tmp_path):
    trapped = tmp_path / "trapped.html"
    trapped.write_text(page.read_text().replace("<head>", "<head>" + ERROR_TRAP, 1))
    r = subprocess.run([chromium, *BROWSER_FLAGS, f"--user-data-dir={tmp_path / 'profile'}",
                        "--virtual-time-budget=1500", "--dump-dom", trapped.as_uri()],
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0 and "<html" in r.stdout, r.stderr[-2000:]
    errors = re.search(r'data-js-errors="([^"]*)"', r.stdout)
    assert errors is None, html_lib.unescape(errors.group(1))
    assert "Uncaught" not in r.stderr, r.stderr[-2000:]
    status = re.search(rf'id="{STATUS_ID}" data-time="([0-9.]+)">([^<]*)<', r.stdout)
    assert status, r.stdout[-3000:]
    t = float(status.group(1))
    # the animation clock ran, within the 1.5 s of page time given (on a loaded machine most of it
    # goes to loading the page: 0.13 s was seen with the test suite and a mesh build beside it)
    assert 0.0 < t < 2.5
    shown = re.match(r"t = (\d+\.\d\d) s", status.group(2))
    assert shown and abs(float(shown.group(1)) - t) <= 0.0051, (t, status.group(2))  # the caption shows the clock
    assert re.fullmatch(r"t = \d+\.\d\d s\s+step [01]\s+controller 1\s+slope -?\d+\.\d°", status.group(2)), status.group(2)


def test_page_draws_the_robot(chromium, page, tmp_path):
    from PIL import Image
    shot = tmp_path / "walk.png"
    subprocess.run(["bash", str(ROOT_DIR / "scripts" / "check_html.sh"), str(page), str(shot), "1500", "900x600"],
                   check=True, capture_output=True, timeout=180)
    rgb = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    blue = np.count_nonzero((b > 150) & (r < 90) & (g < 130))  # leg a
    red = np.count_nonzero((r > 170) & (g < 90) & (b < 90))  # leg b
    ground = np.count_nonzero((r > 60) & (r < 130) & (g > 40) & (g < 100) & (b < 60))
    assert blue > 500 and red > 500 and ground > 2000, (blue, red, ground)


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
