"""The playback page's captions: a title naming the walk and an overlay driven by the animation.

`decorate_html(html, log, title)` takes Meshcat's static page (``Meshcat.StaticHtml()``) and

* sets the page ``<title>`` to `title` (e.g. ``walk_title(log, controller="1", terrain="sine")``:
  "fivelink walk: controller 1, sine terrain, 8 steps, no fall");
* adds a caption box in the top-left corner with the title, a legend, and a status line that a
  small script refreshes on every animation frame from Meshcat's animation clock
  (``viewer.animator.time``, in s of simulated time):
  ``t = 1.23 s  step 2  controller 1  slope -0.4°`` (and the failure cause on a failed step).

The status line comes from the walk's timeline (`timeline(log)`: one row per step, start and end
time in s, step index, controller, nominal slope in deg, failure or null), embedded as JSON. The
element ids ``fivelink-title`` and ``fivelink-status`` are stable (tests read them).
"""
from __future__ import annotations

import html as html_lib
import json

STATUS_ID = "fivelink-status"
TITLE_ID = "fivelink-title"
LEGEND = "leg a blue, leg b red; the view follows the hip; Open Controls > Animations pauses, scrubs, replays"

_BOX_STYLE = ("position:fixed;top:8px;left:8px;z-index:10;pointer-events:none;"
              "font:14px/1.45 system-ui,sans-serif;background:rgba(255,255,255,0.88);"
              "padding:6px 10px;border-radius:4px;box-shadow:0 1px 3px rgba(0,0,0,0.3)")

_SCRIPT = """
(function () {
  const steps = %(steps)s;
  const status = document.getElementById("%(status_id)s");
  function current(t) {
    for (const s of steps) { if (t < s[1]) return s; }
    return steps.length ? steps[steps.length - 1] : null;
  }
  function tick() {
    const t = (typeof viewer !== "undefined" && viewer.animator) ? viewer.animator.time : 0;
    const s = current(t);
    let text = "t = " + t.toFixed(2) + " s";
    if (s) {
      text += "   step " + s[2] + "   controller " + s[3] + "   slope " + s[4].toFixed(1) + "\\u00b0";
      if (s[5] && t >= s[0]) text += "   FAILED: " + s[5];
    }
    status.textContent = text;
    status.dataset.time = t.toFixed(3);
    window.requestAnimationFrame(tick);
  }
  tick();
})();
"""


def timeline(log) -> list:
    """[[t_start s, t_end s, step, controller, slope deg, failure or None], ...] of a `WalkLog`."""
    return [[float(r.t_end - r.diagnostics.duration), float(r.t_end), int(r.index), int(r.controller),
             float(r.slope_deg), r.failure] for r in log.records]


def walk_title(log, controller=None, terrain=None) -> str:
    """A one-line name of the walk for the page title."""
    s = log.summary()
    parts = [f"controller {controller}" if controller is not None else None,
             f"{terrain} terrain" if terrain else None,
             f"{s['steps']} step{'s' if s['steps'] != 1 else ''}",
             f"fell at step {s['failed_at_step']} ({s['failure']})" if s["failure"] else "no fall"]
    return "fivelink walk: " + ", ".join(p for p in parts if p)


def decorate_html(page: str, log, title: str) -> str:
    """Meshcat's static page with `title` as its <title> and the caption overlay (module doc)."""
    safe = html_lib.escape(title)
    head_end = page.find("</head>")
    if "<title>" in page:
        start, end = page.index("<title>"), page.index("</title>") + len("</title>")
        page = page[:start] + f"<title>{safe}</title>" + page[end:]
    elif head_end >= 0:
        page = page[:head_end] + f"<title>{safe}</title>" + page[head_end:]
    steps = json.dumps(timeline(log)).replace("<", "\\u003c")  # a JS literal (NaN allowed)
    box = (f'<div id="fivelink-overlay" style="{_BOX_STYLE}">'
           f'<div id="{TITLE_ID}" style="font-weight:600">{safe}</div>'
           f'<div id="{STATUS_ID}">t = 0.00 s</div>'
           f'<div style="font-size:12px;color:#555">{html_lib.escape(LEGEND)}</div></div>\n'
           f"<script>{_SCRIPT % {'steps': steps, 'status_id': STATUS_ID}}</script>\n")
    body_end = page.rfind("</body>")
    return page[:body_end] + box + page[body_end:] if body_end >= 0 else page + box
