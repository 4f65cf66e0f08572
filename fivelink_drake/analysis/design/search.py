"""The design loop: CMA-ES (`cma`, Hansen's package) over the normalized box, a generation at a time.

Each generation: ``es.ask()`` proposes λ candidates u ∈ [0, 1]^d (the box's bounds handled by
`cma`'s own ``bounds`` option); every candidate's level-ground gait is checked
(`objective.nominal_check`, one task each on the executor); the admissible ones walk their lives
together (`truth.montecarlo.simulate_many` on the same executor, common random numbers); then
``es.tell(U, −scores)`` (cma minimizes). After the tell the checkpoint is written
(`checkpoint`), so ``resume`` after a kill continues from the last whole generation and, since
the candidates depend only on CMA's state and numpy's global generator (both saved) and the
scores only on the candidates and the generation's seed, ends with the same result as an
uninterrupted run, on every executor.

The search's result is its best evaluated candidate (highest score over all generations). That
score is biased upward by selection (the best of many noisy estimates): `remeasure` walks the
winner again on fresh seeds (never used by the search) with many more lives.
"""
from __future__ import annotations

import dataclasses
import math
import sys
import time

import numpy as np

from . import checkpoint
from .objective import (WeightedTerrain, energy_score, generation_seed, geometric_mle, life_job, life_score,
                        nominal_check, table_totals)
from .space import PARAMETERS, Box

REMEASURE_TAG = 2**31 - 1  # the re-measure's seeds: generation index never reached by a search


@dataclasses.dataclass(frozen=True)
class DesignConfig:
    """A design's settings: the name of the designed controller, the searched `params`, the
    `terrains`, L `lives` capped at `horizon` steps per candidate and terrain, CMA's `popsize`
    λ and initial step `sigma0` (in box units), `generations`, `seed`, the admissibility `margin`,
    the impact friction's own margin `impact_margin` (None: `margin`), the weight `cot_weight` w of the nominal cost of transport in the score
    (`objective.energy_score`; 0: the life score alone)."""

    name: str = "designed"
    params: tuple = PARAMETERS
    terrains: tuple = (WeightedTerrain(0.0, 2.0),)
    lives: int = 16
    horizon: int = 200
    popsize: int = 12
    generations: int = 40
    sigma0: float = 0.06
    seed: int = 0
    margin: float = 0.03
    cot_weight: float = 0.0
    impact_margin: float = None

    def record(self) -> dict:
        """Plain data of every setting (what a checkpoint must match and the output records);
        `cot_weight` and `impact_margin` only when set (a checkpoint of a design before them
        stays resumable)."""
        d = dataclasses.asdict(self)
        for key, unset in (("cot_weight", 0.0), ("impact_margin", None)):
            if d[key] == unset:
                del d[key]
        d["params"] = list(self.params)
        d["terrains"] = [[t.mu, t.sigma, t.weight] for t in self.terrains]
        return d


def evaluate(U, box: Box, model, config: DesignConfig, generation: int, executor) -> list:
    """One generation's candidates U (λ × d): per candidate {u, entry, score, check, lives}."""
    from ..truth.montecarlo import simulate_many
    entries = [box.entry(u) for u in U]
    checks = [None] * len(U)
    tasks = ((i, (e, config.name, model, config.margin, config.impact_margin)) for i, e in enumerate(entries))
    for i, res in executor.run(tasks, fn=nominal_check):
        checks[i] = res
    ok = [i for i, c in enumerate(checks) if c["violation"] == 0.0]
    jobs = [life_job(checks[i]["x"], entries[i], config.name, model, t, config.lives, config.horizon,
                     generation_seed(config.seed, generation, j)) for i in ok for j, t in enumerate(config.terrains)]
    workers = getattr(executor, "workers", 1)
    tables = simulate_many(executor, jobs, chunk=max(1, math.ceil(config.lives / workers))) if jobs else []
    nt = len(config.terrains)
    out = []
    for i, (u, e, c) in enumerate(zip(U, entries, checks)):
        check = {k: v for k, v in c.items() if k != "x"} | {"x_start": None if c["x"] is None else list(map(float, c["x"]))}
        rec = {"u": np.asarray(u, float).tolist(), "entry": e, "check": check,
               "score": -c["violation"], "lives": None}
        if i in ok:
            k = ok.index(i)
            mine = tables[k * nt:(k + 1) * nt]
            rec["life"] = life_score(mine, config.terrains)
            rec["score"] = energy_score(rec["life"], c["diagnostics"].get("cot", math.nan), config.cot_weight)
            rec["lives"] = [dict(zip(("steps", "failures"), table_totals(t))) for t in mine]
        out.append(rec)
    return out


def evaluated_row(generation: int, r: dict) -> dict:
    """A candidate's row of the design's record of every evaluated candidate: generation, score,
    life (its life score; None when inadmissible), admissible, violation (0 when admissible) and
    its nominal step's diagnostics when it has a gait (peak_torque N m, max_friction_ratio and
    impulse_ratio |Ft/Fn|, scuff_depth m, speed m/s, cot, ...), and its `entry` (the controller)."""
    c = r["check"]
    return {"generation": generation, "score": r["score"], "life": r.get("life"), "admissible": r["lives"] is not None,
            "violation": c["violation"], **(c["diagnostics"] or {}), "entry": r["entry"]}


def _summary(generation: int, records: list, wall: float) -> dict:
    s = np.array([r["score"] for r in records])
    return {"generation": generation, "best": float(s.max()), "median": float(np.median(s)),
            "admissible": int(sum(r["lives"] is not None for r in records)), "candidates": len(records),
            "wall_s": wall}


def _record(box, model, config) -> dict:
    """What a checkpoint must match to be resumed: every setting but the number of generations
    (a resume may extend a finished design: generation k's candidates do not depend on it)."""
    return {k: v for k, v in config.record().items() if k != "generations"} | {
        "box": list(box.params), "base": box.base, "model": model.digest()}


def _new_state(u0, config: DesignConfig) -> dict:
    import cma
    opts = {"bounds": [0.0, 1.0], "popsize": config.popsize, "seed": config.seed + 1, "verbose": -9,
            "maxiter": 10**9, "tolfun": 0.0, "tolx": 0.0, "tolflatfitness": 10**9,
            "tolfunhist": 0.0, "tolstagnation": 10**9}
    es = cma.CMAEvolutionStrategy(list(u0), config.sigma0, opts)  # seeds numpy's global generator
    return {"es": es, "np_state": np.random.get_state(), "generation": 0, "history": [], "best": None,
            "evaluated": [], "config": config.record()}


def design(box: Box, u0, model, config: DesignConfig, executor, checkpoint_path=None, resume: bool = False,
           progress=True) -> dict:
    """Run (or resume) the design; the final state {history, best, evaluated, ...} (module docstring).

    evaluated: per admissible candidate (score, its nominal diagnostics) for the figures; best:
    the best record ({u, entry, score, check, lives, generation})."""
    record = _record(box, model, config)
    if resume:
        state = checkpoint.load(checkpoint_path, record)
    else:
        state = _new_state(u0, config)
        state["config"] = record
    es = state["es"]
    while state["generation"] < config.generations:
        g, t0 = state["generation"], time.perf_counter()
        np.random.set_state(state["np_state"])
        U = es.ask()
        records = evaluate(U, box, model, config, g, executor)
        es.tell(U, [-r["score"] for r in records])
        for r in records:
            if state["best"] is None or r["score"] > state["best"]["score"]:
                state["best"] = dict(r, generation=g)
            state["evaluated"].append(evaluated_row(g, r))
        state["history"].append(_summary(g, records, time.perf_counter() - t0))
        state["np_state"], state["generation"] = np.random.get_state(), g + 1
        if checkpoint_path is not None:
            checkpoint.save(checkpoint_path, state)
        if progress:
            h = state["history"][-1]
            print(f"design: generation {g + 1}/{config.generations}: best so far {state['best']['score']:.4g} "
                  f"(this generation {h['best']:.4g}), median {h['median']:.4g}, admissible "
                  f"{h['admissible']}/{h['candidates']}, {h['wall_s']:.0f} s", file=sys.stderr, flush=True)
    return state


def remeasure(best: dict, model, config: DesignConfig, lives: int, cap: int, executor=None, progress=False,
              terrains=None) -> list:
    """The winner's lives on fresh seeds under `model` as given (its full failure set): per
    terrain (default the design's) {terrain, mean, ci95, failures, steps, lives, censored,
    median, causes} (geometric MLE; every life run to failure or to `cap` steps)."""
    from ..truth.montecarlo import simulate_many, simulate_lives
    terrains = config.terrains if terrains is None else terrains
    jobs = [life_job(best["check"]["x_start"], best["entry"], config.name, model, t, lives, cap,
                     generation_seed(config.seed, REMEASURE_TAG, j)) for j, t in enumerate(terrains)]
    for job in jobs:
        job["walkers"] = min(512, lives)
    if executor is None:
        tables = [simulate_lives(**job, progress=progress) for job in jobs]
    else:
        tables = simulate_many(executor, jobs, progress=progress, chunk=max(1, math.ceil(lives / (4 * getattr(executor, "workers", 1)))))
    out = []
    for t, table in zip(terrains, tables):
        T, F = table_totals(table)
        out.append({"terrain": t.label(), "model": model.name, "lives": int(lives), "cap": int(cap), "censored": int(table.censored.sum()),
                    "median": float(np.median(table.lengths)), "causes": dict(table.causes), **geometric_mle(T, F)})
    return out
