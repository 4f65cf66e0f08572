"""Fig. 9's data: expected steps before failure against the mean slope, per σ and policy.

For each σ (deg) and mean slope µ (deg), eq. 15's 1/(1 - λ2) on the chain reachable from the
nominal point (`analyze.steps_eq15`, the paper's quantity) for controller 1, controller 2, the
simple switching (`policies.SimpleSwitching`) and the optimal policy (`policies.optimal_policy`,
computed per (µ, σ), warm-started from the previous µ). Simulation points
(`simulation_points`): full simulation of the same question — the mesh's slope columns and
failure set, from the nominal state (`montecarlo.run_question`) — beside the chain's exact
mean from the nominal state (`analyze.analyze`), which is what that simulation measures.
"""
from __future__ import annotations

import time

from .analyze import analyze, steps_eq15
from .montecarlo import run_question
from .policies import SIGMA_N, Fixed, SimpleSwitching, nominal_starts, optimal_policy

SIGMAS = (1.0, 1.5, 2.0, 3.0)
MUS = tuple(float(m) for m in range(-10, 11))
NAMES = ("controller 1", "controller 2", "simple switching", "optimal")


def fixed_policies(sigma_n: float = SIGMA_N) -> dict:
    return {"controller 1": Fixed(1), "controller 2": Fixed(2), "simple switching": SimpleSwitching(sigma_n)}


def curves(mesh: dict, meta: dict, mus=MUS, sigmas=SIGMAS, sigma_n: float = SIGMA_N, optimal: bool = True) -> dict:
    """{"mus", "sigmas", "steps": {name: {σ: [eq. 15 per µ]}}, "wall_s"}; with `optimal`, the
    optimal tables are kept in "policies" {(µ, σ): Optimal} for simulation."""
    t0 = time.perf_counter()
    pols = fixed_policies(sigma_n)
    steps = {name: {} for name in NAMES if optimal or name != "optimal"}
    kept, starts = {}, nominal_starts(mesh, meta)
    for sg in sigmas:
        for name, pol in pols.items():
            steps[name][sg] = [steps_eq15(mesh, meta, pol, mu, sg) for mu in mus]
        if optimal:
            steps["optimal"][sg], table = [], None
            for mu in mus:
                best = optimal_policy(mesh, mu, sg, sigma_n, table=table, starts=starts)
                table, kept[(mu, sg)] = best.table, best
                steps["optimal"][sg].append(steps_eq15(mesh, meta, best, mu, sg))
    return {"mus": list(mus), "sigmas": list(sigmas), "sigma_n": sigma_n, "steps": steps, "policies": kept,
            "wall_s": time.perf_counter() - t0}


def simulation_points(mesh: dict, meta: dict, questions, policies: dict, budget_steps: int = 4000,
                      seed: int = 0) -> list:
    """For each (name, µ, σ) of `questions`: the chain's exact mean from the nominal state and
    a full simulation of it with lives = budget / prediction (at least 30). `policies` maps the
    names to policies and (µ, σ) to optimal ones (computed here when missing)."""
    from .validation import lives_for
    out = []
    for name, mu, sg in questions:
        pol = (policies.get(name) or policies.get((mu, sg))
               or optimal_policy(mesh, mu, sg, SIGMA_N, starts=nominal_starts(mesh, meta)))
        chain = analyze(mesh, meta, pol, mu, sg)["steps_exact_nominal"]
        lives = lives_for(chain, budget_steps, floor=30)
        sim = run_question(pol, mu, sg, lives, mesh=mesh, meta=meta, seed=seed)
        out.append({"policy": name, "mu": mu, "sigma": sg, "chain_exact_nominal": chain,
                    "chain_eq15": steps_eq15(mesh, meta, pol, mu, sg), "sim_mean": sim["mean"],
                    "sim_ci95": sim["ci95"], "lives": sim["lives"], "sim_steps": sim["steps"],
                    "err": (chain - sim["mean"]) / sim["mean"]})
    return out
