"""`fivelink report MESH --out DIR`: one HTML page (index.html and its PNGs in DIR) that sets the
mesh's results beside the paper's (Section IV, Figs. 4–9, Table V).

Sections: the mesh's statistics; Fig. 4 (the Poincaré section of a `FIG4_STEPS`-step walk of
the compiled engine on eq. 11's terrain with the controller drawn at random each step, from the
mesh's nominal state of controller 1, one panel per coordinate); the safe bounds per policy (`analysis.safety`) against the
paper's, with Figs. 7–8; Figs. 5–6; Fig. 9 (`analysis.fig9`, eq. 15 per policy; simulation
points when ``budget`` > 0); Table V (eq. 15, the chain's exact mean from the nominal state, the
mesh Monte Carlo of eq. 14 with 1000 lives, full simulation on the mesh's slope columns when the
budget buys 30 lives of the predicted length, "—" otherwise) beside
the paper's four rows; the validation table of `fivelink validate` when given; the fidelity
study (the paper's claims measured on model variants, `analysis.fidelity`). Each section
ends with a short note on where and why the numbers differ from the paper.
"""
from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

from .analysis.questions.safety import safety_report
from .analysis.questions.sweeps import MUS, NAMES, SIGMAS, curves
from .analysis.truth.montecarlo import run_question
from .analysis.truth.validation import TABLE_V, check_points, lives_for

FIG9_QUESTIONS = ((4.0, 2.0), (4.0, 3.0), (6.0, 1.0))
FIG4_STEPS = 1000
MC_MAX_STEPS = 100_000  # mesh Monte Carlo: a life is censored here (exponential estimator)
MIN_LIVES = 30          # full simulation of a Table V row only when the budget buys this many lives
NOTES = {
    "safety": "The safe sets are those of the mesh's map M, an approximation: check them with `fivelink "
              "safety MESH --simulate` (on the default mesh, 20 sampled safe points per policy walked 80 steps "
              "under a greedy adversary and under random admissible slopes: no fall; README). The model here "
              "is measurably more robust than the paper's downhill (README), which widens the bounds.",
    "fig9": "Where controller 2 outlives controller 1 near level ground (unlike the paper), the simple "
            "switching (controller 1 in a band around level ground) cannot beat controller 2; the optimal "
            "policy (beyond the paper) uses the state and the estimate. Simulation points test the chain.",
    "fig4": "The paper's Fig. 4 shows two thin 2-D sheets (one per controller); here the pre-impact states "
            "of the same kind of walk spread further in q3, q4 and the rates (README, 'Meshing at the "
            "paper's settings'), which is why Table IV's radii do not close the mesh.",
    "table5": "The paper's mesh has 18,934 points with the Table IV metric; this mesh uses a dynamics-matched "
              "metric. Expect factors, not digits: within a factor of 2 is the target. Full simulation is "
              "skipped (—) where the budget does not buy 30 lives of the predicted length.",
}


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, (float, np.floating)):
        return "∞" if v == math.inf else ("—" if not math.isfinite(v) else f"{v:.4g}")
    return html.escape(str(v))


def _table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_fmt(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _section(title, body, note=None) -> str:
    return f"<h2>{html.escape(title)}</h2>{body}" + (f"<p class=note>{html.escape(note)}</p>" if note else "")


def _img(name) -> str:
    return f'<img src="{name}" alt="{name}">'


def mesh_section(mesh) -> str:
    n, k = mesh["M"].shape
    fails = int(np.sum(mesh["M"] == n))
    meta = mesh.meta
    rows = [("points", n), ("columns (controller, slope)", k), ("closed", meta.get("closed")),
            ("frontier-closed", meta.get("frontier_closed")), ("failing transitions", f"{fails} of {n * k}"),
            ("config", json.dumps(meta.get("config", {}), sort_keys=True)), ("paper's mesh", "18,934 points")]
    return _section("Mesh", _table(["", "value"], rows))


def fig4_section(mesh, out, seed: int) -> str:
    """Fig. 4 from a fast walk (module docstring); the walk's length and end in the caption."""
    from .fast.walker import FastWalker
    from .model.terrain import SineTerrain
    from .plots.figures import walk_fig4
    nominal = mesh.meta.get("nominal_points", {})
    start = mesh["P"][nominal["1"]] if "1" in nominal else mesh["P"][0]
    walker = FastWalker()
    ids = sorted(walker.controllers)
    log = walker.walk(start, FIG4_STEPS, "random" if len(ids) > 1 else ids[0], SineTerrain(), seed=seed)
    walk_fig4(log, out / "fig4.png")
    end = f"fell at step {len(log.steps) + 1} ({log.failure})" if log.failure else "no fall"
    body = (f"<p>{len(log.steps)} pre-impact states of a walk on eq. 11's terrain, controller drawn at random "
            f"each step, seed {seed}: {html.escape(end)}.</p>" + _img("fig4.png"))
    return _section("Fig. 4: Poincaré section", body, NOTES["fig4"])


def safety_section(mesh, out) -> tuple[str, dict]:
    from .plots.safety import write_pair_plots, write_safety_plots
    rep = safety_report(mesh)
    rows = []
    for key, r in rep["policies"].items():
        lev = r["unsafe_levels"]
        rows.append((key, _bounds(r["widest"]), _bounds(r["paper_bounds"]), r["safe_count"], lev.get("unsafe"),
                     lev.get("1"), (lev.get("1", 0) + lev.get("2", 0)) if lev else None))
    sw = rep["policies"].get("switching") or next(iter(rep["policies"].values()))
    safe = np.zeros(len(mesh["P"]), bool)
    safe[sw["safe_points"]] = True
    write_safety_plots(mesh["P"], safe, out, f"switching, slopes {_bounds(sw['bounds'])} deg")
    write_pair_plots(mesh, out)
    body = (_table(["policy", "widest bounds (deg)", "paper", "safe points", "unsafe points",
                    "fail within 1 step", "within 2 steps"], rows) + _img("fig7.png") + _img("fig8.png"))
    diffs = "; ".join(f"{k}: lower {r['widest'][0] - r['paper_bounds'][0]:+g} deg, upper "
                      f"{r['widest'][1] - r['paper_bounds'][1]:+g} deg" for k, r in rep["policies"].items()
                      if r["widest"] is not None and r.get("paper_bounds"))
    return (_section("Safe sets (Figs. 7–8)", body, f"Widest bounds minus the paper's: {diffs or 'none'}. "
                     + NOTES["safety"])
            + _section("Figs. 5–6: mesh points by controller pair", _img("fig5.png") + _img("fig6.png"))), rep


def _bounds(ab):
    return "none" if ab is None else f"{ab[0]:g} … {ab[1]:g}"


def fig9_section(mesh, out, mus, optimal: bool, budget: int, seed: int) -> str:
    from .plots.fig9 import fig9
    data = curves(mesh, mus, SIGMAS, optimal=optimal)
    names = [n for n in NAMES if optimal or n != "optimal"]
    points = []
    if budget > 0:
        qs = [(n, mu, sg) for mu, sg in FIG9_QUESTIONS if mu in mus for n in names]
        points = check_points(mesh, qs, data["policies"], budget, seed)
    fig9(data, out / "fig9.png", points)
    rows = [(p["policy"], p["mu"], p["sigma"], p["chain_exact_nominal"], p["sim_mean"],
             f"{p['sim_ci95'][0]:.4g} … {p['sim_ci95'][1]:.4g}", f"{100 * p['err']:+.1f}%") for p in points]
    table = _table(["policy", "µ", "σ", "chain (from nominal)", "simulation", "95%", "chain error"], rows) if rows else ""
    c1, c2 = (np.array([data["steps"][n][sg] for sg in SIGMAS]) for n in ("controller 1", "controller 2"))
    share = f"Controller 1 outlives controller 2 (eq. 15) on {np.mean(c1 > c2):.0%} of the (µ, σ) drawn. "
    return _section("Fig. 9", _img("fig9.png") + table + f"<p>computed in {data['wall_s']:.0f} s</p>",
                    share + NOTES["fig9"])


def table5_rows(mesh, budget: int, seed: int) -> list:
    rows = []
    for (c, mu, sg), paper in TABLE_V.items():
        q = mesh.question(c, mu, sg)
        mc = q.chain_lives(1000, seed=seed, max_steps=MC_MAX_STEPS).summary()
        exact = q.steps_exact_nominal
        affordable = budget > 0 and budget >= MIN_LIVES * exact
        sim = (run_question(c, mu, sg, lives_for(exact, budget), mesh=mesh, seed=seed) if affordable else {"mean": None})
        rows.append((c, mu, sg, q.steps_eq15, exact, mc["mean"], sim["mean"], *paper))
    return rows


def table5_section(mesh, budget, seed) -> str:
    header = ["controller", "µ", "σ", "eq. 15", "exact from nominal", "mesh MC", "full simulation (mesh slopes)",
              "paper eq. 15", "paper mesh MC", "paper full simulation"]
    return _section("Table V", _table(header, table5_rows(mesh, budget, seed)), NOTES["table5"])


def validation_section(path) -> str:
    if path is None:
        return _section("Validation", "<p>not given: run <code>fivelink validate MESH --out DIR</code> and pass "
                        "<code>--validation DIR</code></p>")
    rows = json.loads((Path(path) / "validation.json").read_text())["rows"]
    body = _table(["controller", "µ", "σ", "exact from nominal", "simulation from nominal", "error"],
                  [(r["controller"], r["mu"], r["sigma"], r["exact_nominal"], r["sim_nominal"],
                    None if r["err_exact"] is None else f"{100 * r['err_exact']:+.1f}%") for r in rows])
    return _section("Validation (chain against simulation, like with like)", body)


FIDELITY_JSON = Path(__file__).resolve().parents[1] / "docs" / "fidelity.json"  # the shipped study


def fidelity_section(path=None, mesh_model_name: str = "literal") -> str:
    """The fidelity study's table (`analysis.fidelity`: the paper's claims, measured by full
    simulation on model variants): `path` (a `scripts/fidelity.py` output), else the study
    shipped in docs/fidelity.json."""
    from .analysis.truth.fidelity import CLAIM_TITLES, CLAIMS
    path = Path(path) if path else FIDELITY_JSON
    if not path.is_file():
        return _section("Fidelity to the paper", f"<p>no study at {html.escape(str(path))}: run "
                        "<code>python scripts/fidelity.py --out DIR</code> and pass <code>--fidelity DIR/fidelity.json</code></p>")
    results = json.loads(path.read_text())
    names = list(results)
    header = ["claim (paper)"] + [n + (" (this mesh)" if n == mesh_model_name else "") for n in names]
    rows = [[CLAIM_TITLES[c]] + [("✓ " if results[n]["rows"][c]["pass"] else "✗ ") + results[n]["rows"][c]["text"]
                                 for n in names] for c in CLAIMS]
    rows.append(["claims satisfied"] + [f"{results[n]['score']} of {len(CLAIMS)}" for n in names])
    settings = results[names[0]]["settings"]
    note = (f"Each cell is measured by full simulation on that model variant ({settings['lives']} lives per question, "
            f"censored at {settings['max_steps']} steps with the exponential estimator; docs/fidelity.md explains "
            f"each claim and variant). Source: {path}.")
    return _section("Fidelity to the paper: its claims on model variants", _table(header, rows), note)


STYLE = ("body{font-family:sans-serif;max-width:1800px;margin:1em auto}table{border-collapse:collapse;margin:.5em 0}"
         "td,th{border:1px solid #aaa;padding:2px 6px;text-align:right;vertical-align:top}img{max-width:100%;display:block}"
         ".note{background:#ffd;padding:.4em}")


def build_report(mesh, out, mesh_name: str, mus=MUS, optimal: bool = True, budget: int = 3000,
                 seed: int = 0, validation=None, fidelity=None) -> Path:
    """Write DIR/index.html and its PNGs; the page's path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    safety_html, _ = safety_section(mesh, out)
    parts = [mesh_section(mesh), fig4_section(mesh, out, seed), safety_html,
             fig9_section(mesh, out, tuple(mus), optimal, budget, seed), table5_section(mesh, budget, seed),
             validation_section(validation), fidelity_section(fidelity, (mesh.meta.get("model") or {}).get("name", "literal"))]
    title = f"fivelink-drake report: {html.escape(mesh_name)}"
    page = (f"<!doctype html><html><head><meta charset=utf-8><title>{title}</title><style>{STYLE}</style></head>"
            f"<body><h1>{title}</h1><p>Saglam &amp; Byl, ICRA 2013: every result beside the paper's.</p>"
            + "".join(parts) + "</body></html>")
    path = out / "index.html"
    path.write_text(page)
    return path
