"""Elasticity of the mean life to one model parameter, by full simulation with common random numbers.

For a question (controller or policy, per-step slopes ~ N(µ, σ), lives from each variant's own
nominal level-ground state) and a parameter p of the model file (`model.spec.PARAMETERS`), three
models are simulated: the base, p(1 - R) and p(1 + R). Life i draws the same slope sequence
under every model (``default_rng([seed, i])``, `analysis.truth.montecarlo.simulate_lives`): common
random numbers, so the difference between two variants is measured on the same terrain and its
noise largely cancels. The elasticity of the mean life N is

    E = d ln N / d ln p ≈ ln(N₊ / N₋) / ln((1 + R) / (1 - R)),

and its 95% interval is a *paired bootstrap*: lives are resampled by index, jointly for the
two variants (a resampled life keeps its terrain under both), the estimator recomputed on each
of `BOOT` resamples, and the 2.5% and 97.5% quantiles taken (percentile interval). Every launched
life runs to failure or to `max_steps`; a censored life enters the exponential maximum-likelihood
mean Σ lengths / failures (`LifeTable`), which the bootstrap recomputes the same way.

A variant whose controller falls while settling on level ground has no nominal state: its entry
says so (``error``) and has no means. A relative perturbation of a parameter that is 0 or
infinite (q3_ref, q4_ref2, an unlimited torque) does nothing and is refused for `--param`,
skipped for `--all` (listed in ``skipped``), as is µs when the model's failure set has no
friction check.
"""
from __future__ import annotations

import math

import numpy as np

from ...errors import UserError
from ...model.spec import CONTROLLER_PARAMETERS, GAINS, PARAMETERS, REFERENCES, ModelFileError
from ..chain.lives import Z95, LifeTable
from .montecarlo import SlopeSampler, simulate_lives

BOOT = 2000  # bootstrap resamples


def perturbable(model, name: str, controller) -> str | None:
    """None if `name` can be perturbed relatively on this model and question, else why not."""
    if name not in PARAMETERS:
        raise ModelFileError(f"unknown parameter {name!r}: choose among {', '.join(PARAMETERS)}")
    value = model.value(name, _ref_controller(name, controller))
    if value == 0 or not math.isfinite(value):
        return f"{name} is {value:g}: a relative change does nothing"
    if name == "mu_s" and not (model.failures.friction or model.failures.impact_friction):
        return "mu_s only matters with [failures] friction or impact_friction on"
    return None


def _ref_controller(name, controller):
    """The controller whose reference set a Table III parameter changes (None for the rest)."""
    if name not in REFERENCES:
        return None
    try:
        return int(controller)
    except (TypeError, ValueError):
        raise ModelFileError(f"parameter {name}: a Table III reference belongs to one controller; "
                             f"ask the question of controller 1 or 2, not {controller!r}") from None


def variant(model, name: str, factor: float, controller):
    """`model` with parameter `name` multiplied by `factor`."""
    ref = _ref_controller(name, controller)
    return model.with_value(name, model.value(name, ref) * factor, controller=ref)


def variant_set(cset, base, model):
    """The question's controller set `cset` (a `ControllerSet` under the `base` model) under
    `model`, a variant of it: the variant's own controllers when `cset` is the base model's own
    (`control.sets.is_model_set`: a perturbed Table III reference is then felt), else `cset` read
    again under the variant (its Table II gains and options apply to the controllers that do not
    give their own; the file's references stay)."""
    from ...control.sets import is_model_set, model_controllers, parse_controller_set
    if is_model_set(cset, base):
        return model_controllers(model)
    return parse_controller_set(cset.to_toml(), source=cset.source or cset.name, model=model)


def _lives(model, controller, mu, sigma, lives, seed, max_steps, walkers, executor, progress, cset):
    """(LifeTable, None) or (None, why this variant has no nominal state); `cset`: the question's
    controller set under `model` (`variant_set`)."""
    from ..chain.markov import start_controller
    from ..executors import settled_nominal
    ids = tuple(range(1, len(cset) + 1))
    try:
        x0 = settled_nominal(start_controller(controller, ids), model, cset)
    except (RuntimeError, ValueError) as err:  # it falls, or its reference guess is no state at all
        return None, f"no level-ground gait: {err}"
    table = simulate_lives(x0, lives, SlopeSampler(mu, sigma), controller, ids=ids, max_steps=max_steps,
                           walkers=walkers, seed=seed, executor=executor, progress=progress, model=model,
                           controller_set=cset)
    return table, None


def life_mean(lengths: np.ndarray, censored: np.ndarray) -> np.ndarray:
    """The mean-life estimator along the last axis: the sample mean, or Σ L / failures when a
    life is censored (the exponential MLE), as `LifeTable.mean_ci`."""
    L = np.asarray(lengths, float)
    fails = np.sum(~np.asarray(censored), axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(fails > 0, L.sum(axis=-1) / np.maximum(fails, 1), np.inf)


def paired_elasticity(minus: LifeTable, plus: LifeTable, rel: float, seed: int, boot: int = BOOT):
    """(elasticity, [lo, hi] 95% paired-bootstrap percentile interval)."""
    scale = math.log((1 + rel) / (1 - rel))
    rng = np.random.default_rng([seed, 20190])
    n = len(minus.lengths)
    e = math.log(life_mean(plus.lengths, plus.censored) / life_mean(minus.lengths, minus.censored)) / scale
    draws = []
    for a in range(0, boot, 250):  # bounded memory: 250 × n indices at a time
        idx = rng.integers(n, size=(min(250, boot - a), n))
        m_minus = life_mean(minus.lengths[idx], minus.censored[idx])
        m_plus = life_mean(plus.lengths[idx], plus.censored[idx])
        draws.append(np.log(m_plus / m_minus) / scale)
    d = np.concatenate(draws)
    d = d[np.isfinite(d)]
    lo, hi = (np.quantile(d, [0.025, 0.975]).tolist() if len(d) else [math.nan, math.nan])
    return float(e), [float(lo), float(hi)]


def _entry(table: LifeTable | None, error: str | None) -> dict:
    if table is None:
        return {"error": error}
    mean, hw, _ = table.mean_ci()
    return {"mean": mean, "ci95": [mean - hw, mean + hw], "censored": int(table.censored.sum()),
            "causes": dict(table.causes)}


def sensitivity(model, controller, mu: float, sigma: float, names, rel: float, lives: int, *, seed: int = 0,
                max_steps: int = 100_000, walkers: int = 512, executor=None, progress=None,
                controller_set=None) -> dict:
    """The elasticities of the mean life to each parameter of `names` (module docstring), as the
    JSON object of `fivelink sensitivity --json`. progress: a callable(text) told of each
    simulation as it starts (or None). controller_set: a `control.sets.ControllerSet` whose ids
    `controller` names (read again under every variant, `variant_set`; its Table III references
    are the file's, so they are not perturbed, unless it is the model's own set; not given: the
    model's own, `control.sets.model_and_set`)."""
    from ...control.sets import is_model_set, model_and_set
    model, controller_set = model_and_set(model, controller_set)
    if not 0 < rel < 1:
        raise UserError(f"the relative change R must lie in (0, 1), got {rel}")
    own = is_model_set(controller_set, model)
    for name in names:
        why = ("with --controllers the Table III references are the controller file's: edit the file instead"
               if not own and name in REFERENCES else perturbable(model, name, controller))
        if why:
            raise ModelFileError(f"--param {name}: {why}")
    say = progress or (lambda text: None)
    run = dict(mu=mu, sigma=sigma, lives=lives, seed=seed, max_steps=max_steps, walkers=walkers, executor=executor,
               progress=False)
    say("base model")
    base, base_err = _lives(model, controller, **run, cset=variant_set(controller_set, model, model))
    out = {"question": {"controller": str(controller), "mu_deg": mu, "sigma_deg": sigma, "lives": lives, "rel": rel,
                        "seed": seed, "max_steps": max_steps, "start": "each variant's own nominal state",
                        "model": model.summary(), "base": _entry(base, base_err),
                        "common_random_numbers": "life i draws its slopes from default_rng([seed, i]) in every variant",
                        "elasticity_ci": f"paired bootstrap, {BOOT} resamples of lives, percentile 95% interval",
                        "estimator": "sample mean; exponential MLE (sum of lengths / failures) if any life is censored"},
           "parameters": {}}
    if not own:
        out["question"]["controller_set"] = controller_set.summary()
    for name in names:
        ref = _ref_controller(name, controller)
        value = model.value(name, ref)
        tables = {}
        for side, factor in (("minus", 1 - rel), ("plus", 1 + rel)):
            say(f"{name} x {factor:g}")
            try:
                other = variant(model, name, factor, controller)
                tables[side] = _lives(other, controller, **run, cset=variant_set(controller_set, model, other))
            except (ValueError, ModelFileError) as err:  # an unphysical value (e.g. a COM off its link)
                tables[side] = (None, str(err))
        entry = {"value": value, "unit": _unit(name), "mean_base": _entry(base, base_err).get("mean"),
                 "mean_minus": _entry(*tables["minus"]).get("mean"), "mean_plus": _entry(*tables["plus"]).get("mean"),
                 "minus": _entry(*tables["minus"]), "plus": _entry(*tables["plus"])}
        if tables["minus"][0] is not None and tables["plus"][0] is not None:
            entry["elasticity"], entry["elasticity_ci95"] = paired_elasticity(tables["minus"][0], tables["plus"][0],
                                                                              rel, seed)
        else:
            entry["elasticity"], entry["elasticity_ci95"] = None, None
        out["parameters"][name] = entry
    return out


def all_parameters(model, controller, controller_set=None) -> tuple[list, dict]:
    """(the parameters `--all` perturbs, {skipped name: why}) for `controller` of `controller_set`
    (a `ControllerSet`; not given: the model's own) under `model`."""
    from ...control.sets import is_model_set, model_and_set
    model, controller_set = model_and_set(model, controller_set)
    keep, skipped = [], {}
    own = is_model_set(controller_set, model)
    for name in PARAMETERS:
        if name in REFERENCES and not own:
            skipped[name] = "with --controllers the references are the controller file's"
            continue
        if name in REFERENCES and not str(controller).isdigit():
            skipped[name] = "a Table III reference belongs to one controller"
            continue
        why = perturbable(model, name, controller)
        (skipped.__setitem__(name, why) if why else keep.append(name))
    return keep, skipped


def _unit(name: str) -> str:
    if name in REFERENCES:
        return "deg"
    if name in GAINS:
        return {"tau": "s", "k": "rad/s^2 per (rad/s)^(2 alpha - 1)", "alpha": "1"}[name.split("_")[0]]
    return {"m": "kg", "I": "kg m^2", "l": "m", "p": "m", "g": "m/s^2"}.get(name.split("_")[0],
                                                                            "N m" if name == "torque_limit" else "1")


__all__ = ["sensitivity", "all_parameters", "paired_elasticity", "life_mean", "variant", "perturbable",
           "CONTROLLER_PARAMETERS", "Z95"]
