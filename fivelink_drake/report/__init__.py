"""`fivelink report MESH --out DIR`: one HTML page (index.html and its PNGs in DIR) that sets the
mesh's results beside the paper's (Section IV, Figs. 4–9, Table V); the sections and their notes
are `sections`, the page's HTML and style `page`.
"""
from __future__ import annotations

import html
import time
from pathlib import Path

from ..analysis.questions.sweeps import MUS
from . import sections as sec
from .page import page


def build_report(mesh, out, mesh_name: str, mus=MUS, optimal: bool = True, budget: int = 3000,
                 seed: int = 0, validation=None, fidelity=None, progress=None) -> Path:
    """Write DIR/index.html and its PNGs for a `Mesh`; the page's path. ``progress``: called
    with a line of text as each section starts (and within Fig. 9)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    say = (lambda text: progress(f"[{time.perf_counter() - t0:5.0f} s] {text}")) if progress else None
    steps = [("mesh statistics", lambda: sec.mesh_section(mesh)),
             (f"Fig. 4: a {sec.FIG4_STEPS}-step walk", lambda: sec.fig4_section(mesh, out, seed)),
             ("safe sets (Figs. 5–8)", lambda: sec.safety_section(mesh, out, validation)),
             ("Fig. 9", lambda: sec.fig9_section(mesh, out, tuple(mus), optimal, budget, seed, say)),
             ("Table V", lambda: sec.table5_section(mesh, budget, seed)),
             ("validation", lambda: sec.validation_section(validation)),
             ("fidelity study", lambda: sec.fidelity_section(fidelity, (mesh.meta.get("model") or {}).get("name", "literal")))]
    parts = []
    for k, (what, make) in enumerate(steps, 1):
        say and say(f"{k}/{len(steps)} {what}")
        parts.append(make())
    title = f"fivelink-drake report: {mesh_name}"
    subtitle = (f"Saglam &amp; Byl, ICRA 2013: every result beside the paper's, computed on {html.escape(mesh_name)} "
                f"({mesh.points:,} points) in {time.perf_counter() - t0:.0f} s.")
    path = out / "index.html"
    path.write_text(page(title, subtitle, parts))
    return path
