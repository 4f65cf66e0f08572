"""The report's sections, each computed on the `Mesh` in hand and ending with a note drawn from
what was computed (never fixed text about another mesh).

Sections: the mesh's statistics; Fig. 4 (the Poincaré section of a `FIG4_STEPS`-step walk of
the compiled engine on eq. 11's terrain with the controller drawn at random each step, from the
mesh's nominal state of controller 1); the safe bounds per policy (`questions.safety`) against
the paper's, with Figs. 7–8 and 5–6; Fig. 9 (`questions.sweeps`, eq. 15 per policy, with
simulation points `truth.validation.check_points` when ``budget`` > 0); Table V (eq. 15, the
chain's exact mean from the nominal state, the mesh Monte Carlo of eq. 14 with 1000 lives, and
full simulation on the mesh's slope columns when the budget buys `MIN_LIVES` lives of the
predicted length) beside the paper's four rows; a `fivelink validate` folder when given; the
fidelity study (`truth.fidelity`).
"""
from __future__ import annotations

import html
import json
import math
import time
from pathlib import Path

import numpy as np

from ..analysis.questions.safety import safety_report
from ..analysis.questions.policies import SIGMA_N
from ..analysis.questions.sweeps import names, sigma_curves
from ..analysis.truth.montecarlo import run_question
from ..analysis.truth.validation import TABLE_V, check_points, lives_for, paper_case
from ..resources import study_json
from .page import fmt, img, kv_table, section, table

FIG9_QUESTIONS = ((4.0, 2.0), (4.0, 3.0), (6.0, 1.0))
FIG4_STEPS = 1000
MC_MAX_STEPS = 100_000  # mesh Monte Carlo: a life is censored here (exponential estimator)
MIN_LIVES = 30          # full simulation of a Table V row only when the budget buys this many lives
PAPER_POINTS = 18_934   # the paper's mesh (Section IV-B, Table IV's metric)
METRICS = {"sensitivity": "the sensitivity metric (matched to the step map's Jacobian; docs: meshing)",
           "table_iv": "Table IV's distance (the paper's)"}


def _bounds(ab):
    return "none" if ab is None else f"{ab[0]:g} … {ab[1]:g}"


def mesh_section(mesh) -> str:
    n, k = mesh.M.shape
    meta = mesh.meta
    rows = [("points", n), ("columns (controller, slope)", k), ("closed", bool(meta.get("closed"))),
            ("frontier-closed", bool(meta.get("frontier_closed"))),
            ("failing transitions", f"{int(np.sum(mesh.M == n)):,} of {n * k:,}"),
            ("model", (meta.get("model") or {}).get("name", "literal")), ("paper's mesh", f"{PAPER_POINTS:,} points")]
    config = {k: ("0 (no limit)" if v == 0 and k in NO_LIMIT_WHEN_0 else v) for k, v in mesh.config.items()}
    return section("mesh", "Mesh", table(["", "value"], rows) + "<p>Config:</p>" + kv_table(config))


def fig4_section(mesh, out, seed: int) -> str:
    """Fig. 4 from a fast walk (module docstring); the walk's length, end and spread in the text."""
    from ..analysis.executors import step_map
    from ..fast.walker import FastWalker
    from ..model.terrain import SineTerrain
    from ..plots.figures import walk_fig4
    nominal = mesh.meta.get("nominal_points", {})
    start = mesh.P[nominal["1"]] if "1" in nominal else mesh.P[0]
    walker = FastWalker(fast=step_map(mesh.model, mesh.controller_set))  # the mesh's model and controllers
    ids = sorted(walker.controllers)
    log = walker.walk(start, FIG4_STEPS, "random" if len(ids) > 1 else ids[0], SineTerrain(), seed=seed)
    end = f"fell at step {len(log.steps) + 1} ({log.failure})" if log.failure else "no fall"
    body = (f"<p>{len(log.steps)} pre-impact states of a walk on eq. 11's terrain, controller drawn at random "
            f"each step, seed {seed}: {html.escape(end)}.</p>")
    if log.steps:  # a walk that falls at its first step has no section to draw
        walk_fig4(log, out / "fig4.png")
        body += img("fig4.png")
    return section("fig4", "Fig. 4: Poincaré section", body, _fig4_note(log))


def _fig4_note(log) -> str | None:
    if not log.steps:
        return None
    q = np.degrees(np.array([r.x_pre[:5] for r in log.records if r.x_pre is not None]))
    span = {f"q{i + 1}": np.ptp(q[:, i]) for i in range(5)}
    lo, hi = q[:, 0].min(), q[:, 0].max()
    return ("Spread of this walk's pre-impact angles (max − min, deg): "
            + ", ".join(f"{k} {v:.3g}" for k, v in span.items())
            + f". Its q1 spans {lo:.1f}°…{hi:.1f}° (the paper's Fig. 4: 195°…215°).")


def safety_section(mesh, out, validation=None) -> str:
    from ..plots.safety import write_pair_plots, write_safety_plots
    rep = safety_report(mesh)
    rows = []
    for key, r in rep["policies"].items():
        lev = r["unsafe_levels"]
        rows.append((key, _bounds(r["widest"]), _bounds(r["paper_bounds"]), r["safe_count"], lev.get("unsafe"),
                     lev.get("1"), (lev.get("1", 0) + lev.get("2", 0)) if lev else None))
    sw = rep["policies"].get("switching") or next(iter(rep["policies"].values()))
    safe = np.zeros(mesh.points, bool)
    safe[sw["safe_points"]] = True
    write_safety_plots(mesh.P, safe, out, f"switching, slopes {_bounds(sw['bounds'])} deg")
    write_pair_plots(mesh, out)
    body = (table(["policy", "widest bounds (deg)", "paper", "safe points", "unsafe points",
                   "fail within 1 step", "within 2 steps"], rows) + img("fig7.png") + img("fig8.png"))
    return (section("safety", "Safe sets (Figs. 7–8)", body, _safety_note(rep, validation))
            + section("fig56", "Figs. 5–6: mesh points by controller pair", img("fig5.png") + img("fig6.png")))


def _safety_note(rep, validation) -> str:
    diffs = "; ".join(f"{k}: lower {r['widest'][0] - r['paper_bounds'][0]:+g} deg, upper "
                      f"{r['widest'][1] - r['paper_bounds'][1]:+g} deg" for k, r in rep["policies"].items()
                      if r["widest"] is not None and r.get("paper_bounds"))
    note = f"Widest bounds minus the paper's: {diffs or 'no policy of the paper on this mesh'}. "
    checked = Path(validation) / "safety.json" if validation else None
    if checked is None or not checked.is_file():
        return note + ("These safe sets are the mesh map's; they were not checked by simulation for this report: "
                       "run `fivelink safety MESH --simulate` (`make validate` writes its result to safety.json).")
    sims = json.loads(checked.read_text())["policies"]
    falls = [(k, m, s["falls"], s["lives"]) for k, r in sims.items() for m, s in r.get("simulation", {}).items()
             if m != "unsafe"]
    told = "; ".join(f"{k} {m}: {f} of {n} lives fell" for k, m, f, n in falls)
    return note + f"Checked by simulation ({checked}): {told or 'no simulation recorded'}."


def fig9_sigma(mesh, mus, sigma: float, optimal: bool, budget: int, seed: int) -> dict:
    """One σ of Fig. 9 (`sweeps.sigma_curves`) and its simulation points (`FIG9_QUESTIONS` of
    this σ, `check_points`): {"steps": {name: [eq. 15 per µ]}, "points", "wall_s"}; independent
    of the other σs (the report runs them in forked processes, `report.forked.Jobs`)."""
    t0 = time.perf_counter()
    steps, kept = sigma_curves(mesh, mus, sigma, optimal=optimal)
    qs = [(n, mu, sg) for mu, sg in FIG9_QUESTIONS if mu in mus and sg == sigma for n in names(optimal, mesh)]
    points = check_points(mesh, qs, kept, budget, seed) if budget > 0 else []
    return {"steps": steps, "points": points, "wall_s": time.perf_counter() - t0}


def fig9_section(out, mus, parts: dict, wall_s: float) -> str:
    """Fig. 9 from its σs' `fig9_sigma` parts ({σ: part}), the points in `FIG9_QUESTIONS`' order."""
    from ..plots.fig9 import fig9
    sigmas = list(parts)
    data = {"mus": list(mus), "sigmas": sigmas, "sigma_n": SIGMA_N, "wall_s": wall_s,
            "steps": {n: {sg: parts[sg]["steps"][n] for sg in sigmas} for n in parts[sigmas[0]]["steps"]}}
    order = {(mu, sg): k for k, (mu, sg) in enumerate(FIG9_QUESTIONS)}
    points = sorted((p for part in parts.values() for p in part["points"]), key=lambda p: order[(p["mu"], p["sigma"])])
    fig9(data, out / "fig9.png", points)
    rows = [(p["policy"], p["mu"], p["sigma"], p["chain_exact_nominal"], p["sim_mean"],
             f"{p['sim_ci95'][0]:.4g} … {p['sim_ci95'][1]:.4g}", f"{100 * p['err']:+.1f}%") for p in points]
    tab = table(["policy", "µ", "σ", "chain (from nominal)", "simulation", "95%", "chain error"], rows) if rows else ""
    return section("fig9", "Fig. 9", img("fig9.png") + tab + f"<p class=meta>computed in {wall_s:.0f} s</p>",
                   _fig9_note(data, points))


def _fig9_note(data, points) -> str:
    steps = {n: np.array([data["steps"][n][sg] for sg in data["sigmas"]], float) for n in data["steps"]}
    fixed = [n for n in steps if n not in ("simple switching", "optimal")]
    best = np.max([steps[n] for n in fixed], axis=0) * (1 + 1e-9)
    if fixed == ["controller 1", "controller 2"]:
        c1, c2 = steps["controller 1"], steps["controller 2"]
        note = (f"On this mesh controller 1 outlives controller 2 (eq. 15) on {np.mean(c1 > c2):.0%} of the (µ, σ) "
                f"drawn (the paper: near level ground); the simple switching beats both fixed controllers on ")
    else:
        note = (f"Over this mesh's {len(fixed)} controllers ({', '.join(fixed)}), the simple switching (the best "
                f"fixed controller for the estimated slope) beats every fixed controller (eq. 15) on ")
    note += f"{np.mean(steps['simple switching'] > best):.0%}"
    if "optimal" in steps:
        note += f", the optimal policy on {np.mean(steps['optimal'] > best):.0%}"
    note += "."
    if points:
        worst = max(abs(p["err"]) for p in points if math.isfinite(p["err"]))
        note += f" Against simulation, the chain's exact mean is within {100 * worst:.0f}% at the {len(points)} points."
    return note


def table5_rows(mesh, budget: int, seed: int) -> list:
    rows = []
    for (c, mu, sg), paper in TABLE_V.items():
        if not paper_case(mesh, (c, mu, sg)):  # another set's ids 1, 2 are not the paper's controllers
            continue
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
    rows = table5_rows(mesh, budget, seed)
    if not rows:
        name = html.escape(mesh.controller_set.name)
        return section("table5", "Table V", f"<p>This mesh's controllers (the set <code>{name}</code>: "
                       f"{html.escape(', '.join(mesh.controller_set.names))}) are not the paper's two: Table V's rows "
                       "(the paper's controllers 1 and 2 on its four terrains) are not asked of it.</p>")
    return section("table5", "Table V", table(header, rows), _table5_note(mesh, rows))


def _table5_note(mesh, rows) -> str:
    factors = [max(r[3] / r[7], r[7] / r[3]) if math.isfinite(r[3]) and r[3] > 0 else math.inf for r in rows]
    within = sum(f <= 2 for f in factors)
    metric = METRICS.get(mesh.config.get("metric", "table_iv"), mesh.config.get("metric"))
    skipped = sum(r[6] is None for r in rows)
    return (f"This mesh: {mesh.points:,} points with {metric}; the paper's: {PAPER_POINTS:,} points with Table IV's. "
            f"Eq. 15 is within a factor of 2 of the paper's on {within} of {len(rows)} rows (factors "
            + ", ".join(fmt(f) for f in factors) + ")."
            + (f" Full simulation skipped (—) on {skipped} rows: the budget does not buy {MIN_LIVES} lives of the "
               "predicted length." if skipped else ""))


def validation_section(path) -> str:
    if path is None:
        return section("validation", "Validation", "<p>not included: this report was given no "
                       "<code>--validation DIR</code>. Run <code>fivelink validate MESH --out DIR</code> (the chain "
                       "against full simulation on the same questions) and pass that folder.</p>")
    rows = json.loads((Path(path) / "validation.json").read_text())["rows"]
    body = table(["controller", "µ", "σ", "exact from nominal", "simulation from nominal", "error"],
                 [(r["controller"], r["mu"], r["sigma"], r["exact_nominal"], r["sim_nominal"],
                   None if r["err_exact"] is None else f"{100 * r['err_exact']:+.1f}%") for r in rows])
    errs = [abs(r["err_exact"]) for r in rows if r["err_exact"] is not None]
    note = (f"The chain's exact mean from nominal is within {100 * max(errs):.1f}% of simulation on all {len(errs)} "
            f"cases (mean |error| {100 * np.mean(errs):.1f}%)." if errs else None)
    return section("validation", "Validation (chain against simulation, like with like)", body, note)


NO_LIMIT_WHEN_0 = ("max_iterations", "max_points")  # the mesh config's caps: 0 means none (`MeshConfig`)
FIDELITY_JSON = study_json("fidelity.json")  # the shipped study


def fidelity_section(path=None, mesh_model_name: str = "literal") -> str:
    """The fidelity study's table (`truth.fidelity`: the paper's claims, measured by full
    simulation on model variants; `fidelity_table.matrix`, short cells, each not-measurable
    reason once below it): `path` (a `scripts/fidelity.py` output), else the study shipped in
    docs/fidelity.json. The row of this mesh's model is marked, its values the study's."""
    from ..analysis.truth.fidelity_table import CELL_LEGEND, matrix
    path = Path(path) if path else FIDELITY_JSON
    if not path.is_file():
        return section("fidelity", "Fidelity to the paper", f"<p>no study at {html.escape(str(path))}: run "
                       "<code>python scripts/fidelity.py --out DIR</code> and pass <code>--fidelity DIR/fidelity.json</code></p>")
    results = json.loads(path.read_text())
    header, rows, notes = matrix(results, label=lambda n: n + (" *" if n == mesh_model_name else ""))
    settings = results[next(iter(results))]["settings"]
    foot = "".join(f"<li>[{k}] {html.escape(why)}</li>" for k, why in notes)
    mark = (f"* {mesh_model_name}: the model of this mesh; its row is the stored study's full simulation, not this "
            f"mesh's chain (this mesh's answers are Table V's above). " if mesh_model_name in results else "")
    body = table(header, rows) + f"<p class=meta>{html.escape(CELL_LEGEND)}</p>" + (f"<ul class=meta>{foot}</ul>" if foot else "")
    note = (f"From a stored study, not from this mesh: {mark}Each cell is measured by full simulation on that model "
            f"variant (continuous slopes, {settings['lives']} lives per question, censored at {settings['max_steps']:,} "
            f"steps, the exponential estimator; docs/fidelity.md explains each claim and variant and lists every "
            f"measurement). Source: {path}.")
    return section("fidelity", "Fidelity to the paper: its claims on model variants", body, note)


DESIGN_TABLE_JSON = study_json("design_table.json")  # the shipped runs of scripts/design_table.py


def design_section(mesh, path=None) -> str:
    """Table V's terrains for the paper's and the designed controllers, by full simulation, from a
    stored `scripts/design_table.py --json` (default docs/design_table.json): mean life (95%),
    cost of transport, peak |Ft/Fn|, least clearance, peak torque and speed per run; beside each
    row of a run whose model and controller set are this mesh's, the chain's exact mean from the
    nominal state on this mesh (its slope columns: not like with like with the continuous-slope
    simulation; the like-with-like check is the validation section)."""
    path = Path(path) if path else DESIGN_TABLE_JSON
    if not path.is_file():
        return section("design", "Designed controllers under the limits", f"<p>no table at {html.escape(str(path))}: "
                       "run <code>python scripts/design_table.py ... --json FILE</code></p>")
    runs = json.loads(path.read_text())["runs"]
    ours = [_mesh_run(mesh, run) for run in runs]
    rows = []
    for run, mine in zip(runs, ours):
        for r in run["terrains"]:
            chain = mesh.answer(mesh.controller_set.resolve(r["controller"]), r["mu"], r["sigma"]) if mine else None
            lo, hi = r["ci95"]
            rows.append((f"N({r['mu']:g}°, {r['sigma']:g}°)", run["label"], r["controller"], r["mean_life"],
                         f"{max(lo, 0.0):.4g} … {hi:.4g}", f"{r['lives']}, {r['cap']}, {r['censored']}", chain,
                         r["cost_of_transport"], r["friction_ratio"], r["impact_ratio"],
                         100 * r["least_clearance_m"], r["peak_torque"], r["speed_m_s"]))
    rows.sort(key=lambda row: row[0])
    header = ["terrain", "run", "controller", "mean life (simulation)", "95%", "lives, cap, censored",
              "chain, this mesh", "CoT", "|Ft/Fn| swing", "|Ft/Fn| impact", "least clearance (cm)", "peak torque (N m)",
              "speed (m/s)"]
    sources = "; ".join(f"{html.escape(run['label'])}: model {run['model']['name']} ({run['model']['digest']}), "
                        f"controllers {run['controllers']['name']}, <code>{html.escape(run.get('command', '?'))}</code>"
                        for run in runs)
    note = (f"From stored runs, not from this mesh: each simulated cell is full simulation on continuous slopes "
            f"(lives to the cap; the sample mean, or the exponential estimator when some are censored; "
            f"docs/design.md). The chain column is this mesh's, for the runs of its own model and controller set "
            f"({sum(ours)} of {len(runs)}). Source: {html.escape(str(path))}; {sources}.")
    return section("design", "Table V's terrains: the paper's and the designed controllers", table(header, rows), note)


def _mesh_run(mesh, run) -> bool:
    """Whether a stored run is of this mesh's model and controller set (same digests)."""
    return (run["controllers"].get("digest") == mesh.controller_set.digest()
            and run["model"].get("digest") == mesh.model.digest())


HOW_MANY_JSON = study_json("how_many_family8.json")  # the shipped study (K = 1, 2, 4, 8)


def how_many_section(out, path=None) -> str:
    """How many controllers are needed (`truth.how_many`: the optimal policy among the first K of
    a nested set, and the footstep task): `path` (a `scripts/how_many.py` output), else the study
    shipped in docs/how_many_family8.json; its figure redrawn here, its table, chain against simulation."""
    from ..analysis.truth.how_many import rows_from_json, terrain_name
    from ..plots.how_many import how_many
    path = Path(path) if path else HOW_MANY_JSON
    if not path.is_file():
        return section("how-many", "How many controllers", f"<p>no study at {html.escape(str(path))}: run "
                       "<code>make how-many</code> and pass <code>--how-many DIR/how_many.json</code></p>")
    study = json.loads(path.read_text())
    rows = rows_from_json(study["rows"])
    how_many(rows, out / "how_many.png")
    body = table(["terrain", "K", "policy", "chain: mean life", "chain: within H", "simulation: within H", "95%",
                  "chain error"],
                 [(terrain_name(r), r["K"], r["policy"].split(" [")[0], fmt(r["chain_exact"]), fmt(r["chain_within"]),
                   fmt(r["sim_within"]), f"{r['sim_within_ci95'][0]:.4g} … {r['sim_within_ci95'][1]:.4g}",
                   f"{100 * r['err_within']:+.1f}%") for r in rows])
    note = (f"On {html.escape(str(study['mesh']))} ({study['points']:,} points; controllers "
            f"{', '.join(study['controllers'])}): K = 1 the best fixed controller, K ≥ 2 the optimal policy among the "
            f"first K (on the footstep task the look-ahead policy of docs/controllers.md). Every row is simulated: "
            f"{rows[0]['lives']} lives each stopped at H = {rows[0]['horizon']} steps, all counted (no censoring "
            f"estimator). Source: {html.escape(str(path))}.") if rows else "the study has no rows"
    return section("how-many", "How many controllers are needed", img("how_many.png") + body, note)
