"""`make validate`: the chain's answers against full simulation of the same questions.

For every case (controller, µ, σ) of `CASES`, compared like with like — the mesh's slope
columns (eq. 14's rounding) and failure set in both:

* chain: eq. 15's 1/(1 - λ2), the exact solve from the nominal state's point, and the mesh
  Monte Carlo (eq. 14: lives walked on the chain from the nominal point);
* simulation (`montecarlo.simulate_lives`, every life run to failure): the mean life from the
  nominal state and the mean residual life after `burn_in` steps (the quasi-stationary
  counterpart of eq. 15), each with its 95% interval; also, for Table V's cases, continuous
  slopes (the paper's "full simulation" column).

Errors: exact-from-nominal vs simulation-from-nominal, eq. 15 vs residual life. The number of
lives per case is fixed before the run from the chain's own prediction (`lives_for`: enough for
±5% intervals on both the mean and the residual life when the step budget allows), so no
stopping rule biases the mean. The continuous-slope runs (Table V's "full simulation",
compared with the paper within a factor of 2) get a quarter of the budget. Outputs: ``validation.json``, ``validation.md``,
``validation.png``.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ...errors import UserError
from ..mesh.artifact import json_ready
from ..executors import SerialExecutor
from .montecarlo import question_job, run_question, simulate_many

# (controller, mu, sigma); the first four are Table V's (paper: eq. 15, mesh MC, full simulation)
TABLE_V = {("1", -4.0, 1.5): (740.8, 740.84, 871.75), ("1", 0.0, 3.0): (71.45, 72.041, 87.32),
           ("2", 4.0, 2.0): (21.67, 19.2928, 18.88), ("2", 5.0, 1.0): (9.692, 8.0525, 9.693)}
CASES = list(TABLE_V) + [("2", 6.0, 1.5), ("1", 3.0, 2.0), ("1", 1.0, 2.0), ("2", 0.0, 3.0), ("2", 2.0, 3.0),
                         ("random", 0.0, 3.0), ("random", 4.0, 2.0), ("random", 2.0, 2.0),
                         ("simple", 4.0, 2.0), ("optimal", 4.0, 2.0)]
MESH_POLICIES = ("optimal",)  # policies whose table is computed on the mesh
LIVES_FOR_5PCT = 1600        # (1.96 / 0.05)²: a ±5% interval on a roughly geometric mean life
LIVES_FOR_TARGET = 1900      # (1.96 / 0.045)²: ±4.5%, so the interval is ±5% with some slack
LIVES_CAP = 8000


def lives_for(predicted: float, budget_steps: int, cap: int = LIVES_FOR_5PCT, floor: int = 30,
              burn_in: int = 0) -> int:
    """Lives for a case whose chain predicts `predicted` steps, fixed before the run (no stopping
    rule). Without `burn_in`: min(cap, budget / predicted). With `burn_in`: enough lives that
    the residual life after `burn_in` steps also gets ±5% — LIVES_FOR_TARGET survivors, with
    survival to `burn_in` estimated as (1 - 1/predicted)^burn_in — capped by LIVES_CAP and
    the step budget."""
    if not math.isfinite(predicted) or predicted <= 0:
        return floor
    if burn_in:
        survive = (1.0 - 1.0 / max(predicted, 1.0 + 1e-9)) ** burn_in
        cap = int(min(LIVES_CAP, math.ceil(LIVES_FOR_TARGET / max(survive, 1e-9))))
    return int(max(floor, min(cap, budget_steps // max(predicted, 1.0))))


def max_steps_for(predicted: float, factor: float = 10.0, least: int = 2000) -> int:
    """Censoring point of a life: `factor` × the chain's prediction (at least `least` steps),
    so one very long life cannot hold a case for hours; censored lives use the exponential
    estimator (`montecarlo.LifeTable`), and the count is reported."""
    if not math.isfinite(predicted):
        return 100_000
    return int(max(least, factor * predicted))


def _rel(a, b):
    return (a - b) / b if (math.isfinite(a) and math.isfinite(b) and b) else math.nan


SIM_KEYS = ("sim_nominal", "sim_nominal_ci95", "sim_residual", "sim_residual_ci95", "lives", "sim_steps",
            "causes", "censored", "max_steps", "estimator", "sim_halfwidth", "sim_continuous", "sim_continuous_ci95",
            "truth_key")


def truth_key(mesh, case, seed: int, burn_in: int) -> str:
    """What a simulated truth depends on: the case, the slope columns, the failure set, seed and
    burn-in (not the mesh's resolution), so a later validation of another mesh can reuse it —
    except for a policy computed on the mesh ("optimal"), whose simulation belongs to that mesh
    (its key carries the mesh's checksum)."""
    cols = sorted(set(np.asarray(mesh["columns"])[:, 1].tolist()))
    key = [list(case), cols, mesh.check_liftoff, seed, burn_in]
    if case[0] in MESH_POLICIES:
        key.append(mesh.meta.get("checksum", ""))
    return json.dumps(key)


def paper_case(mesh, case) -> bool:
    """Whether `case` is one of Table V's rows of the paper: its controller ids name the paper's
    controllers (a mesh of the model's own pair or of the `paper` set), not another set's (on
    the designed set, id 1 is `level`)."""
    return case in TABLE_V and (getattr(mesh, "own_controllers", True) or mesh.controller_set.name == "paper")


def question(mesh, case):
    """The `Question` of a case (controller, mu, sigma) on a `Mesh`: the policies "simple" and
    "optimal" (default σn and band) are the mesh's own (`Mesh.policy`)."""
    controller, mu, sigma = case
    return mesh.question(mesh.policy(controller, mu, sigma), mu, sigma)


def plan_case(mesh, case, budget_steps: int, seed: int, burn_in: int = 10, continuous: bool = False,
              truth: dict | None = None) -> dict:
    """A case's chain answers (`Question.answer`) and what it needs simulated: {"question",
    "answer", "truth_key", "truth": the reused simulated fields, or "jobs": {"nominal": ...,
    ["continuous": ...]} (`montecarlo.question_job`'s, lives and censoring fixed before the run
    from the chain's prediction)}."""
    q = question(mesh, case)
    a = q.answer(burn_in)
    plan = {"case": case, "question": q, "answer": a, "truth_key": truth_key(mesh, case, seed, burn_in)}
    if truth and plan["truth_key"] in truth:
        return dict(plan, truth=dict(truth[plan["truth_key"]]))
    predicted = a["steps_exact_nominal"]
    cap = max_steps_for(predicted)
    jobs = {"nominal": question_job(q.controller, q.mu, q.sigma, lives_for(predicted, budget_steps, burn_in=burn_in),
                                    mesh=mesh, seed=seed, max_steps=cap)}
    if continuous:
        jobs["continuous"] = question_job(q.controller, q.mu, q.sigma, lives_for(predicted, budget_steps // 4),
                                          seed=seed + 1, max_steps=cap, check_liftoff=mesh.check_liftoff,
                                          model=mesh.model, controllers=mesh.controller_set)
    return dict(plan, jobs=jobs)


def _truth_row(plan, tables, burn_in) -> dict:
    """The simulated fields of a planned case from its jobs' `LifeTable`s."""
    sim = tables["nominal"].summary(burn_in)
    row = {"sim_nominal": sim["mean"], "sim_nominal_ci95": sim["ci95"], "sim_residual": sim["residual_mean"],
           "sim_residual_ci95": sim["residual_ci95"], "lives": sim["lives"], "sim_steps": sim["steps"],
           "censored": sim["censored"], "max_steps": plan["jobs"]["nominal"]["max_steps"], "estimator": sim["estimator"],
           "causes": sim["causes"], "truth_key": plan["truth_key"],
           "sim_halfwidth": (sim["ci95"][1] - sim["ci95"][0]) / 2 / sim["mean"] if sim["mean"] else math.nan}
    if "continuous" in tables:
        cont = tables["continuous"].summary(burn_in)
        row["sim_continuous"], row["sim_continuous_ci95"] = cont["mean"], cont["ci95"]
    return row


def _chain_row(q, case, a, truth_row, seed, burn_in) -> dict:
    """The chain's answers (`Question.answer` a, the mesh Monte Carlo) beside a simulated truth."""
    controller, mu, sigma = case
    chain = q.chain_lives(LIVES_FOR_5PCT * 4, seed=seed).summary(burn_in)
    row = {"controller": controller, "mu": mu, "sigma": sigma, "eq15": a["steps_eq15"],
           "exact_nominal": a["steps_exact_nominal"], "exact_qsd": a["steps_exact_qsd"],
           "chain_residual": a["steps_residual"], "mesh_mc": chain["mean"], "mesh_mc_ci95": chain["ci95"],
           "warnings": a["warnings"], **truth_row}
    row["err_exact"] = _rel(row["exact_nominal"], row["sim_nominal"])
    row["err_eq15"] = _rel(row["eq15"], row["sim_residual"])
    row["err_residual"] = _rel(row["chain_residual"], row["sim_residual"])
    if paper_case(q.mesh, case):
        row["paper"] = dict(zip(("eq15", "mesh_mc", "full_simulation"), TABLE_V[case]))
    return row


def load_truth(path) -> dict:
    """{truth_key: simulated fields} from an earlier validation.json (missing file: empty)."""
    path = Path(path)
    if not path.exists():
        return {}
    try:
        rows = json.loads(path.read_text())["rows"]
    except (OSError, ValueError, KeyError, TypeError):
        raise UserError(f"{path} is not a validation.json written by `fivelink validate`") from None
    return {r["truth_key"]: {k: _unnull(r[k]) for k in SIM_KEYS if k in r} for r in rows if "truth_key" in r}


def _unnull(v):
    """A value read back from JSON: null (written for inf / nan) as nan, an interval's null
    bounds as -inf / +inf (an interval without bound)."""
    if isinstance(v, list) and len(v) == 2:
        return [-math.inf if v[0] is None else v[0], math.inf if v[1] is None else v[1]]
    return math.nan if v is None else v


def _fmt(v, ci=None):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "∞" if v == math.inf else "—"
    s = f"{v:.4g}"
    if not ci:
        return s
    half = (ci[1] - ci[0]) / 2
    return s + (f" ± {half:.2g}" if math.isfinite(half) else " ± ∞")


def markdown(rows, mesh_desc: str) -> str:
    out = [f"Mesh: {mesh_desc}", "",
           "| controller | µ | σ | eq. 15 | chain residual life | sim. residual life | err eq. 15 | err residual | "
           "exact from nominal | mesh MC | sim. from nominal | err | lives (censored) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['controller']} | {r['mu']:g} | {r['sigma']:g} | {_fmt(r['eq15'])} | "
                   f"{_fmt(r['chain_residual'])} | {_fmt(r['sim_residual'], r['sim_residual_ci95'])} | "
                   f"{_pct(r['err_eq15'])} | {_pct(r['err_residual'])} | "
                   f"{_fmt(r['exact_nominal'])} | {_fmt(r['mesh_mc'], r['mesh_mc_ci95'])} | "
                   f"{_fmt(r['sim_nominal'], r['sim_nominal_ci95'])} | {_pct(r['err_exact'])} | {r['lives']} ({r['censored']}) |")
    return "\n".join(out) + "\n"


def _pct(x):
    return "—" if not math.isfinite(x) else f"{100 * x:+.1f}%"


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 5))
    for key, sim, ci, mk, lab in (("exact_nominal", "sim_nominal", "sim_nominal_ci95", "o", "exact solve vs sim. from nominal"),
                                  ("eq15", "sim_residual", "sim_residual_ci95", "s", "eq. 15 vs sim. residual life")):
        x = np.array([r[sim] for r in rows]); y = np.array([r[key] for r in rows])
        lo = np.array([r[ci][0] for r in rows]); hi = np.array([r[ci][1] for r in rows])
        ax.errorbar(x, y, xerr=[x - lo, hi - x], fmt=mk, label=lab, capsize=2)
    lim = [1, max(10, max(max(r["sim_nominal"], r["exact_nominal"]) for r in rows if math.isfinite(r["exact_nominal"])) * 2)]
    ax.plot(lim, lim, "k-", lw=0.8)
    ax.fill_between(lim, [v / 1.15 for v in lim], [v * 1.15 for v in lim], color="0.85", label="±15%")
    ax.set(xscale="log", yscale="log", xlabel="simulation (steps before failure)", ylabel="chain (steps)",
           title="Chain vs simulation, like with like")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_validation(mesh, out_dir, cases=None, budget_steps: int = 200_000, seed: int = 0,
                   continuous: bool = True, progress: bool = False, log=print, truth: dict | None = None,
                   executor=None, burn_in: int = 10) -> list:
    """Every case's row (`_chain_row`), written to `out_dir` as each case's simulations end. The
    simulations of all cases run as one pool of tasks on `executor` (`montecarlo.simulate_many`;
    default in this process), so both cores stay busy through the long cases' last lives; the
    rows are those of any executor."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cases = sorted(cases or CASES, key=lambda c: question(mesh, c).steps_exact_nominal)  # cheap ones first
    plans = [plan_case(mesh, c, budget_steps, seed, burn_in, continuous and paper_case(mesh, c), truth) for c in cases]
    rows = {}

    def finish(i, truth_row):
        rows[i] = _chain_row(plans[i]["question"], plans[i]["case"], plans[i]["answer"], truth_row, seed, burn_in)
        r = rows[i]
        log(f"{plans[i]['case']}: exact {r['exact_nominal']:.4g} vs sim {r['sim_nominal']:.4g} ({_pct(r['err_exact'])}); "
            f"eq15 {r['eq15']:.4g} vs residual {r['sim_residual']:.4g} ({_pct(r['err_eq15'])})")
        _write([rows[k] for k in sorted(rows)], mesh, out)

    for i, plan in enumerate(plans):
        if "truth" in plan:
            finish(i, plan["truth"])
    jobs = [(i, kind, job) for i, p in enumerate(plans) for kind, job in p.get("jobs", {}).items()]
    if jobs:
        tables = {}

        def done(k, table):
            i, kind, _ = jobs[k]
            tables.setdefault(i, {})[kind] = table
            if len(tables[i]) == len(plans[i]["jobs"]):
                finish(i, _truth_row(plans[i], tables[i], burn_in))

        simulate_many(executor or SerialExecutor(), [job for *_, job in jobs],
                      predicted=[plans[i]["answer"]["steps_exact_nominal"] for i, *_ in jobs],
                      progress=progress and f"simulation: {len(jobs)} runs of {len(plans)} cases", done=done)
    return [rows[k] for k in sorted(rows)]


def _write(rows, mesh, out):
    desc = (f"{mesh.points} points, config {json.dumps(mesh.config, sort_keys=True)}")
    clean = json_ready(rows)
    (out / "validation.json").write_text(json.dumps({"mesh": desc, "rows": clean}, indent=1))
    (out / "validation.md").write_text(markdown(rows, desc))
    plot(rows, out / "validation.png")


# --- convergence over resolutions ---------------------------------------------------------------
def convergence(meshes: dict, rows: list) -> list:
    """For meshes {label: Mesh} of one family (other radius_scale), the chain's answers
    on the validated cases against the simulations already in `rows` (the truth does not depend
    on the resolution: same slope columns, failure set and start). Returns one dict per mesh:
    points, build time (s, the sum of its iterations), mean / max |error| of the exact solve and
    of eq. 15 over the cases with a finite simulated mean."""
    out = []
    for label, mesh in meshes.items():
        e_exact, e_eq15 = [], []
        for r in rows:
            q = question(mesh, (r["controller"], r["mu"], r["sigma"]))
            e_exact.append(abs(_rel(q.steps_exact_nominal, r["sim_nominal"])))
            e_eq15.append(abs(_rel(q.steps_eq15, r["sim_residual"])))
        ex, eq = np.array(e_exact, float), np.array(e_eq15, float)
        out.append({"mesh": label, "points": int(len(mesh["P"])), "radius_scale": mesh.config["radius_scale"],
                    "build_s": float(np.sum(mesh["iter_wall_s"])), "steps": int(np.sum(mesh["iter_rows"])),
                    "mean_err_exact": float(np.nanmean(ex)), "max_err_exact": float(np.nanmax(ex)),
                    "mean_err_eq15": float(np.nanmean(eq)), "max_err_eq15": float(np.nanmax(eq))})
    return out


def convergence_markdown(table: list) -> str:
    lines = ["| mesh | radius scale | points | steps | build (s) | exact: mean / max abs. error | "
             "eq. 15: mean / max abs. error |", "|---|---|---|---|---|---|---|"]
    for t in table:
        lines.append(f"| {t['mesh']} | {t['radius_scale']:g} | {t['points']} | {t['steps']} | {t['build_s']:.0f} | "
                     f"{100 * t['mean_err_exact']:.1f}% / {100 * t['max_err_exact']:.1f}% | "
                     f"{100 * t['mean_err_eq15']:.1f}% / {100 * t['max_err_eq15']:.1f}% |")
    return "\n".join(lines) + "\n"


def plot_convergence(table: list, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5, 3.6))
    pts = [t["points"] for t in table]
    for key, lab in (("mean_err_exact", "exact solve, mean"), ("max_err_exact", "exact solve, max"),
                     ("mean_err_eq15", "eq. 15, mean"), ("max_err_eq15", "eq. 15, max")):
        ax.plot(pts, [100 * t[key] for t in table], "o-", label=lab)
    ax.set(xscale="log", xlabel="mesh points", ylabel="|chain - simulation| / simulation (%)",
           title="Convergence over mesh resolution")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --- points of a sweep, checked by simulation -------------------------------------------------------
def check_points(mesh, questions, policies: dict, budget_steps: int = 4000, seed: int = 0) -> list:
    """For each (name, µ, σ) of `questions` on a `Mesh`: the chain's exact mean from the nominal
    state and a full simulation of it with lives = budget / prediction (at least 30). `policies`
    maps (name, σ) or the names to policies and (µ, σ) to optimal ones (`questions.sweeps.curves`'s;
    the mesh's own optimal policy when missing)."""
    out = []
    for name, mu, sg in questions:
        pol = policies.get((name, sg)) or policies.get(name) or policies.get((mu, sg)) or mesh.policy("optimal", mu, sg)
        q = mesh.question(pol, mu, sg)
        chain = q.steps_exact_nominal
        sim = run_question(pol, mu, sg, lives_for(chain, budget_steps, floor=30), mesh=mesh, seed=seed)
        out.append({"policy": name, "mu": mu, "sigma": sg, "chain_exact_nominal": chain,
                    "chain_eq15": q.steps_eq15, "sim_mean": sim["mean"],
                    "sim_ci95": sim["ci95"], "lives": sim["lives"], "sim_steps": sim["steps"],
                    "err": (chain - sim["mean"]) / sim["mean"]})
    return out
