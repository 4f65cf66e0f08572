"""A design candidate's score: admissibility of its level-ground gait, then its censored lives.

**Admissibility** (`nominal_check`). The candidate's level-ground gait is found by
`gaits.level_gaits` (settled from its reference guess) under the model *without* its torque
limit, so that the nominal step's peak torques are the commanded ones; its failure set is then
read off that step's diagnostics with a margin m (`--margin`, default 0.03). The violation

    V = max(0, max_i |u_i| / ((1 − m) u_max) − 1)                  torque (u_max: torque_limit)
      + max(0, max |Ft/Fn| / ((1 − m) µs) − 1)                    friction during the step
      + max(0, |Ft/Fn|_impact / ((1 − m_i) µs) − 1)               friction of the impact impulse
      + max(0, scuff depth − tolerance) / 1 cm                     swing foot below ground
      + [Fn_min ≤ 0] (1 + |Fn_min| / 100 N) + [v_liftoff ≤ 0] (1 + |v| / 0.1 m/s)   lift-off

(m_i: `--impact-margin`, default m; a larger one keeps the nominal impulse ratio further from
µs, since the impact's friction ends most lives on rough ground; each term only when the model's failure set has it, and the torque term only with a finite
limit) is 0 for an admissible candidate. One that has no gait gets V = 100 + 1 − k/100 (k: the
settling steps it walked before falling) and one whose diagnostics are not finite V = 100 (a
gait's own V is capped at 99, so having a gait always ranks above having none); one
with V = 0 whose nominal step still fails under the full model (e.g. a timeout), or that falls
when settled from its reference guess under the saturating model (as ``--controllers FILE``
settles it), V = 1e-3. An
inadmissible candidate scores −V, below every admissible one (whose score is ≥ 1 step): CMA-ES
ranks candidates only, so the grading leads the search from the paper's inadmissible
controllers towards the admissible region. With a gait under the limit (peak ≤ u_max) the
saturating model walks exactly this gait (no torque is ever clipped on it).

**Lives** (`generation_jobs`, `life_score`). An admissible candidate walks L lives from its own
nominal pre-impact state, each capped at H steps, on each terrain of the design (slopes ~ N(µ,
σ) per step, `truth.montecarlo.SlopeSampler`), under the full model (saturation and failure
set). Common random numbers: every candidate of a generation walks the same slope sequences
(one seed per generation and terrain, life i from ``default_rng([seed, i])``). With T the steps
walked (the failing ones included) and F the failures, the constant-hazard (geometric) MLE of
the mean life is T / F, with the 95 % interval [2T / χ²(0.975; 2F + 2), 2T / χ²(0.025; 2F)]
(`geometric_mle`; exact for a Poisson count of failures in T steps, ∞ above when F = 0). The
score ranks by T / (F + 1): the MLE shrunk by one pseudo-failure, finite when no life failed.
With several weighted terrains the score is Σ w_j T_j / (F_j + 1) (weights summing to 1).

**Energy** (`energy_score`, ``design --cot-weight w``). An admissible candidate's score may weigh
its nominal level step's mechanical cost of transport c = ∫ Σ|u_i q̇_i| dt / (m g d):

    score = S / (1 + w c)        (S: the life score above; w ≥ 0, default 0: S alone)

A ratio rather than S − w c because S spans 1 to 10⁴ steps while c is O(0.1–1): a difference
would weigh energy only where S is small. At w = 0 it is the life score; as w grows it tends
to S / (w c), mean steps per unit cost of transport, so at a large w a 10 % lower CoT is worth
10 % more life, and at w = 1 / c₀ (c₀ a gait's CoT) a 10 % lower CoT is worth about 5 % more
life. It stays ≥ 1 / (1 + w c) > 0 for an admissible candidate, above every inadmissible one
(−V), so the admissibility grading is unchanged. Nominal (not per-life) CoT: one number of the
gait, free from the nominal check, the same for every candidate's lives of a generation.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

NO_GAIT = 100.0  # a candidate without a gait: V in [100, 101], worse than any gait's (capped below 100)


@dataclasses.dataclass(frozen=True)
class WeightedTerrain:
    """Slopes ~ N(mu, sigma) (deg) per step, weighted `weight` in the design's score."""

    mu: float
    sigma: float
    weight: float = 1.0

    def label(self) -> str:
        return f"N({self.mu:g}, {self.sigma:g})"


def unsaturated(model):
    """`model` without its actuator limit (the commanded torques are then the applied ones) and
    without its optional failures (the step map applies a model's failure set itself: the gait
    is settled, and its step's diagnostics read, whatever limits it breaks)."""
    from ...model.spec import FailureSet
    return dataclasses.replace(model, torque_limit=math.inf, failures=FailureSet(), name=model.name + "-unsaturated")


def _over(value, bound) -> float:
    return max(0.0, value / bound - 1.0)


def violation(diag, model, margin: float, impact_margin=None) -> tuple:
    """(V, {term: value}) of a nominal step's `StepDiagnostics` under `model` (module docstring;
    `impact_margin` None: `margin`)."""
    f, mu = model.failures, model.mu_s
    values = [float(np.max(np.abs(diag.peak_torque))), diag.max_friction_ratio, diag.impulse_ratio,
              diag.scuff_depth, diag.min_normal_force, diag.liftoff_velocity]
    if not all(math.isfinite(v) for v in values[:4]):
        return NO_GAIT, {"nonfinite": NO_GAIT}
    terms = {}
    if math.isfinite(model.torque_limit):
        terms["torque"] = _over(values[0], (1 - margin) * model.torque_limit)
    if f.friction:
        terms["friction"] = _over(values[1], (1 - margin) * mu)
    if f.impact_friction:
        terms["impact_friction"] = _over(values[2], (1 - (margin if impact_margin is None else impact_margin)) * mu)
    if f.scuff:
        terms["scuff"] = max(0.0, values[3] - f.scuff_tolerance_m) / 0.01
    if f.liftoff:
        terms["stance_liftoff"] = (1 + abs(values[4]) / 100.0) if not values[4] > 0 else 0.0
        terms["no_liftoff"] = (1 + abs(values[5]) / 0.1) if not values[5] > 0 else 0.0
    return min(float(sum(terms.values())), NO_GAIT - 1.0), terms


def nominal_check(entry: dict, name: str, model, margin: float, impact_margin=None) -> dict:
    """A candidate's level-ground gait and its violation (module docstring), as plain data:
    {violation, terms, reason, x (pre-impact state, rad; None without a gait), diagnostics}."""
    from ...gaits import SETTLE_STEPS, level_gaits, step_map
    from ..mesh.executors import step_rows
    from .space import candidate_set
    free = unsaturated(model)
    cset = candidate_set(entry, name, free)
    fast = step_map(cset, free)
    gaits, refused = level_gaits(cset, free, fast)
    if name not in gaits:
        reason = refused[name]
        k = int(reason.split("falls at step ")[1].split()[0]) if "falls at step " in reason else 0
        return {"violation": NO_GAIT + 1.0 - min(k, SETTLE_STEPS) / SETTLE_STEPS, "terms": {}, "reason": reason,
                "x": None, "diagnostics": None}
    gait = gaits[name]
    diag = fast.step(gait.x, 1, 0.0).diagnostics
    v, terms = violation(diag, model, margin, impact_margin)
    reason = ", ".join(f"{k} {t:.3g}" for k, t in terms.items() if t > 0)
    if v == 0.0:
        mine = candidate_set(entry, name, model)
        code = int(step_rows(gait.x[None], [1], [0.0], False, model, mine)["codes"][0])
        if code:
            v, reason = 1e-3, f"nominal step fails under the model (code {code})"
        elif name not in level_gaits(mine, model)[0]:  # what `--controllers FILE --model M` settles
            v, reason = 1e-3, "no level-ground gait when settled under the saturating model"
    d = {"peak_torque": float(np.max(np.abs(diag.peak_torque))), "max_friction_ratio": diag.max_friction_ratio,
         "impulse_ratio": diag.impulse_ratio, "scuff_depth": diag.scuff_depth, "min_normal_force": diag.min_normal_force,
         "liftoff_velocity": diag.liftoff_velocity, "step_length": gait.step_length, "step_time": gait.step_time,
         "speed": gait.step_length / gait.step_time, **({"cot": float(diag.cost_of_transport)} if hasattr(diag, "cost_of_transport") else {})}
    return {"violation": v, "terms": terms, "reason": reason or "admissible", "x": gait.x, "diagnostics": d}


def generation_seed(seed: int, generation: int, terrain: int) -> int:
    """The seed of a generation's (and terrain's) slope sequences: shared by all its candidates."""
    return int(np.random.SeedSequence([int(seed), int(generation), int(terrain)]).generate_state(1)[0])


def life_job(x, entry: dict, name: str, model, terrain: WeightedTerrain, lives: int, horizon: int, seed: int) -> dict:
    """`truth.montecarlo.simulate_lives`'s arguments for `lives` lives of the candidate from x."""
    from ..truth.montecarlo import SlopeSampler
    from .space import candidate_set
    return {"starts": np.broadcast_to(np.asarray(x, float), (lives, 10)), "lives": int(lives),
            "slopes": SlopeSampler(terrain.mu, terrain.sigma), "controller": 1, "ids": (1,), "check_liftoff": False,
            "max_steps": int(horizon), "walkers": int(lives), "seed": int(seed), "model": model,
            "controller_set": candidate_set(entry, name, model), "gaps": None}


def geometric_mle(steps: float, failures: int) -> dict:
    """{mean, ci95, failures, steps}: the constant-hazard MLE T / F of the mean life and its
    95 % chi-square interval (module docstring)."""
    from scipy.stats import chi2
    T, F = float(steps), int(failures)
    mean = T / F if F else math.inf
    lo = 2 * T / chi2.ppf(0.975, 2 * F + 2)
    hi = 2 * T / chi2.ppf(0.025, 2 * F) if F else math.inf
    return {"mean": mean, "ci95": [lo, hi], "failures": F, "steps": T, "estimator": "geometric MLE T/F"}


def energy_score(life: float, cot: float, weight: float) -> float:
    """S / (1 + w c) (module docstring); S itself when w is 0, or when c is not finite and w > 0: −∞
    would rank an admissible candidate below the inadmissible, so an unknown c counts as 0."""
    if not weight:
        return float(life)
    return float(life) / (1.0 + float(weight) * (float(cot) if math.isfinite(cot) else 0.0))


def table_totals(table) -> tuple:
    """(T, F) of a `LifeTable`: steps walked (failing steps included), failures."""
    return float(np.sum(table.lengths)), int(table.failures)


def life_score(tables, terrains) -> float:
    """Σ_j w_j T_j / (F_j + 1) over the terrains' life tables (`LifeTable` each; module docstring)."""
    total = sum(t.weight for t in terrains)
    return float(sum(t.weight / total * T / (F + 1) for t, (T, F) in zip(terrains, map(table_totals, tables))))
