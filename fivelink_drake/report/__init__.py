"""`fivelink report MESH --out DIR`: one HTML page (index.html and its PNGs in DIR) that sets the
mesh's results beside the paper's (Section IV, Figs. 4–9, Table V); the sections and their notes
are `sections`, the page's HTML and style `page`.
"""
from __future__ import annotations

import contextlib
import functools
import html
import time
from pathlib import Path

from ..analysis.questions.sweeps import MUS, SIGMAS
from . import sections as sec
from .forked import Jobs, one_thread
from .page import page

PAGE_ORDER = ("mesh", "fig4", "safety", "fig9", "table5", "design", "validation", "fidelity", "how_many")  # the sections on the page


def build_report(mesh, out, mesh_name: str, mus=MUS, optimal: bool = True, budget: int = 3000,
                 seed: int = 0, validation=None, fidelity=None, progress=None, workers=None, how_many=None,
                 design_table=None) -> Path:
    """Write DIR/index.html and its PNGs for a `Mesh`; the page's path. ``progress``: called
    with a line of text as each section starts (and as each σ of Fig. 9 is done). Fig. 9's four
    σ are started first, in `workers` forked processes (default: 2 on a machine of two or more
    cores; `report.forked`), and the other sections are computed meanwhile; the page is the same for
    any number of workers. ``how_many``: a `scripts/how_many.py` how_many.json (default: the
    study shipped in docs/how_many_family8.json). ``design_table``: a `scripts/design_table.py --json`
    output (default: docs/design_table.json)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    say = (lambda text: progress(f"[{time.perf_counter() - t0:5.0f} s] {text}")) if progress else None
    mus = tuple(mus)
    fig9 = Jobs(functools.partial(sec.fig9_sigma, mesh, mus, optimal=optimal, budget=budget, seed=seed), workers,
                len(SIGMAS))
    fig9_parts = fig9.run(SIGMAS)  # started now in the children: the other sections are computed meanwhile
    sections = {"mesh": ("mesh statistics", lambda: sec.mesh_section(mesh)),
                "fig4": (f"Fig. 4: a {sec.FIG4_STEPS}-step walk", lambda: sec.fig4_section(mesh, out, seed)),
                "safety": ("safe sets (Figs. 5–8)", lambda: sec.safety_section(mesh, out, validation)),
                "table5": ("Table V", lambda: sec.table5_section(mesh, budget, seed)),
                "design": ("designed controllers", lambda: sec.design_section(mesh, design_table)),
                "validation": ("validation", lambda: sec.validation_section(validation)),
                "fidelity": ("fidelity study",
                             lambda: sec.fidelity_section(fidelity, (mesh.meta.get("model") or {}).get("name", "literal"))),
                "how_many": ("how many controllers", lambda: sec.how_many_section(out, how_many)),
                "fig9": ("Fig. 9" + (f" ({len(SIGMAS)} σ, {fig9.workers} processes, started at 0 s)" if fig9.parallel
                                     else ""), lambda: _fig9(fig9_parts, out, mus, say, t0))}
    done = {}
    try:  # Fig. 9 last: the other sections are computed while its children run (on one thread here)
        for k, (key, (what, make)) in enumerate(sections.items(), 1):
            say and say(f"{k}/{len(sections)} {what}")
            with one_thread() if fig9.parallel and key != "fig9" else contextlib.nullcontext():
                done[key] = make()
    finally:
        fig9.close()
    parts = [done[key] for key in PAGE_ORDER]
    title = f"fivelink-drake report: {mesh_name}"
    subtitle = (f"Saglam &amp; Byl, ICRA 2013: every result beside the paper's, computed on {html.escape(mesh_name)} "
                f"({mesh.points:,} points) in {time.perf_counter() - t0:.0f} s.")
    path = out / "index.html"
    path.write_text(page(title, subtitle, parts))
    return path


def _fig9(parts_done, out, mus, say, t0) -> str:
    parts = {}
    for sigma, part in parts_done:
        parts[sigma] = part
        say and say(f"Fig. 9: σ = {sigma:g} deg done ({len(parts)} of {len(SIGMAS)}; {len(mus)} mean slopes, "
                    f"{len(part['steps'])} policies, {len(part['points'])} points simulated; {part['wall_s']:.0f} s)")
    return sec.fig9_section(out, mus, parts, time.perf_counter() - t0)
