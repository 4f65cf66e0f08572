"""How far a controller is from the physical limits, and how long it lives within them: by simulation.

The measuring tool of docs/design.md (issue 34, deliverable 6). For one controller of a set
under a model (`model.spec.ModelSpec`, e.g. ``load_model("limits")``):

* `nominal_row`: its level-ground gait (`gaits.level_gaits`, settled under the model's plant
  and controllers with the optional failures off; if the controller has no gait under the
  model's torque limit, the gait without the limit, and the row says so in ``start``), then
  one level step from it under the model: peak |Ft/Fn| of the stance foot during the swing and
  of the impact impulse that starts the step (Table I: µs = 0.7), the least swing-foot
  clearance before touchdown is armed (m; −scuff_depth, so negative = the scuff depth; 0 when
  the foot never goes below the ground, since it starts on it), the peak *commanded* torque
  (N m: the law's torque on the same step with the torque limit removed, so saturation does
  not hide what the law asks), the peak applied torque, the speed (step length / duration,
  m/s), the cost of transport ∫Σ|u_i q̇_i| dt / (m g d) (`fast.step`), and the failure the
  model's failure set gives that step (None: admissible).
* `terrain_row`: lives from that gait on slopes drawn per step from N(mu, sigma) (deg), each
  to its failure or to a cap of `cap` steps, under the model's full failure set
  (`truth.montecarlo.simulate_lives`, the compiled map). Mean life: the sample mean when no
  life is censored, else the exponential (constant-hazard) maximum-likelihood mean
  Σ lengths / failures (`chain.lives.LifeTable`); its 95% interval. Mean cost of transport and
  speed (Σ length / Σ duration) over the steps walked (accepted); peak |Ft/Fn| (swing and
  impact), least clearance and peak applied torque over the steps swung to touchdown (accepted,
  or failed by the model's failure set: how far the failing step misses; the map's own falls
  excluded). NaN ("-") where there is no such step.

`limits_table` gives both for every controller and terrain; `scripts/limits_table.py` prints it.
"""
from __future__ import annotations

import dataclasses
import math

from ...errors import UserError

import numpy as np

NO_FAILURES = {"failures.friction": False, "failures.impact_friction": False, "failures.scuff": False,
               "failures.liftoff": False}


def without_failures(model, limit: bool = True):
    """`model` with its optional failures off (and, limit=False, its torque limit removed)."""
    from ...model.spec import patched
    changes = dict(NO_FAILURES, **({} if limit else {"control.torque_limit": math.inf}))
    return patched(model, changes, f"{model.name}_free", f"{model.name} without its optional failures")


def unlimited(cset):
    """`cset` with every controller's torque limit removed (a set read under a model carries it)."""
    return dataclasses.replace(cset, params=tuple(dataclasses.replace(p, torque_limit=math.inf) for p in cset.params))


def start_state(model, cset, name):
    """(pre-impact state, how it was found) of controller `name`: its level gait under the model
    (failures off), else under the model without its torque limit; ValueError if neither."""
    from ...gaits import level_gaits, step_map
    for limit, how in ((True, "gait under the model"), (False, "gait without the torque limit")):
        one = (cset if limit else unlimited(cset)).subset([name])
        gaits, refused = level_gaits(one, step_map(one, without_failures(model, limit)))
        if name in gaits:
            return gaits[name].x, how
    raise UserError(f"controller {name}: no level-ground gait under {model.name}, with or without its limit "
                     f"({refused[name]})")


def nominal_row(model, cset, name) -> dict:
    """The nominal level step of controller `name` of `cset` under `model` (module docstring)."""
    from ...engines import make_walker
    x, how = start_state(model, cset, name)
    cid = cset.id_of(name)
    one = cset.subset([name])
    step = make_walker("fast", model=without_failures(model), controllers=one).step(x, 1, 0.0)
    free = make_walker("fast", model=without_failures(model, limit=False), controllers=unlimited(one)).step(x, 1, 0.0)
    verdict = make_walker("fast", model=model, controllers=one).step(x, 1, 0.0)
    d = step.diagnostics
    return {"controller": name, "id": cid, "start": how, "failure": verdict.failure,
            "friction_ratio": d.max_friction_ratio, "impact_ratio": d.impulse_ratio,
            "least_clearance_m": -d.scuff_depth, "peak_commanded_torque": float(np.max(free.diagnostics.peak_torque)),
            "peak_torque": float(np.max(d.peak_torque)), "speed_m_s": d.length / d.duration,
            "cost_of_transport": d.cost_of_transport, "step_length_m": d.length, "step_time_s": d.duration}


class _StepStats:
    """Extremes over the swung steps of a batch stream (`simulate_lives`' observe): the steps that
    reached touchdown, accepted or failed by the model's failure set (slip, scuff, lift-off; not
    the map's own falls, whose diagnostics stop at the fall); speed over the accepted steps."""

    def __init__(self):
        self.ratio = self.impact = self.torque = self.clearance = math.nan
        self.length = self.duration = 0.0

    def __call__(self, res):
        from ...records import MAP_FAILURES
        codes = res["codes"]
        swung = (codes == 0) | (codes >= len(MAP_FAILURES))
        ok = codes == 0
        self.length += float(np.sum(res["length"][ok]))
        self.duration += float(np.sum(res["duration"][ok]))
        if not swung.any():
            return
        ok = swung
        self.ratio = np.fmax(self.ratio, float(np.max(res["max_friction_ratio"][ok])))
        self.impact = np.fmax(self.impact, float(np.max(res["impulse_ratio"][ok])))
        self.clearance = np.fmin(self.clearance, float(np.min(-res["scuff_depth"][ok])))
        self.torque = np.fmax(self.torque, float(np.max(res["peak_torque"][ok])))


def terrain_row(model, cset, name, mu: float, sigma: float, lives: int = 200, cap: int = 1000,
                seed: int = 0, start=None) -> dict:
    """Lives of controller `name` on N(mu, sigma) (deg) under `model` (module docstring); start:
    the pre-impact state (default `start_state`)."""
    from .montecarlo import SlopeSampler, simulate_lives
    x = start_state(model, cset, name)[0] if start is None else start
    stats = _StepStats()
    table = simulate_lives(x, lives, SlopeSampler(mu, sigma), str(cset.id_of(name)), ids=tuple(range(1, len(cset) + 1)),
                           max_steps=cap, seed=seed, model=model, controller_set=cset, observe=stats)
    mean, hw, _ = table.mean_ci()
    return {"controller": name, "mu": mu, "sigma": sigma, "lives": lives, "cap": cap, "seed": seed,
            "mean_life": mean, "ci95": [mean - hw, mean + hw], "estimator": table.estimator,
            "censored": int(table.censored.sum()), "causes": dict(table.causes),
            "cost_of_transport": table.mean_cost_of_transport, "friction_ratio": stats.ratio,
            "impact_ratio": stats.impact, "least_clearance_m": stats.clearance, "peak_torque": stats.torque,
            "speed_m_s": stats.length / stats.duration if stats.duration > 0 else math.nan}


@dataclasses.dataclass(frozen=True)
class TerrainCase:
    """A controller on a slope distribution N(mu, sigma) (deg)."""

    controller: str
    mu: float
    sigma: float


def limits_table(model, cset, terrains, lives: int = 200, cap: int = 1000, seed: int = 0, progress=None) -> dict:
    """{"nominal": [nominal_row per controller], "terrains": [terrain_row per TerrainCase]}."""
    out = {"model": model.summary(), "controllers": cset.summary(), "nominal": [], "terrains": []}
    starts = {}
    for name in dict.fromkeys(t.controller for t in terrains):
        row = nominal_row(model, cset, name)
        out["nominal"].append(row)
        starts[name] = start_state(model, cset, name)[0]
    for t in terrains:
        out["terrains"].append(terrain_row(model, cset, t.controller, t.mu, t.sigma, lives, cap, seed, starts[t.controller]))
        if progress is not None:
            progress(out["terrains"][-1])
    return out
