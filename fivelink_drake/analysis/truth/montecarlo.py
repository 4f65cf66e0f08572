"""Monte Carlo estimates of the number of steps before failure: the ground truth for the chain.

Two kinds, one life-length bookkeeping (`LifeTable`):

* `simulate_lives` — full simulation with the compiled step map (`fast.stepmap.FastStepMap`,
  the same failure set as the mesh: `analysis.mesh.executors.step_rows`, optionally with the
  unilateral-contact checks). A life starts at a pre-impact state and takes steps on ramps of
  slope s_k, a new s_k per step from `SlopeSampler` (continuous N(µ, σ), or rounded to a mesh's
  slope columns as eq. 14 does), with the controller chosen per step by a policy; its length is
  the number of steps taken *including the failing one* (the convention of the chain's
  m = 1 + Q m and of eq. 15). Many lives run as one batch (`walkers` rows per call); a slot whose
  life ended takes the next life, so the batch stays full until the last lives.
* `chain_lives` — the same on a Markov chain T ((n+1)×(n+1), absorbing failure state n):
  the mesh Monte Carlo of eq. 14 when T comes from the mesh.

Every launched life is run to its end (no bias from stopping at a time limit). A life that
reaches `max_steps` is *censored*; `LifeTable` then reports the exponential (constant hazard)
maximum-likelihood mean Σ lengths / failures and says so in `estimator`. A simulated
`LifeTable` also holds the cost of transport of the distance walked (the completed steps,
`fast.step`): ``mean_cost_of_transport`` = Σ work / (m g Σ length).

Reproducibility: life i draws its slopes and controllers from ``default_rng([seed, i])``, so
results do not depend on the batch size.
"""
from __future__ import annotations

import dataclasses
import math
import time
from collections import Counter

import numpy as np

from ...errors import UserError
from ..chain.lives import LifeTable
from .life_progress import LifeProgress  # noqa: F401 - re-exported (callers import it from here)
from .sampling import SlopeSampler, controller_chooser  # noqa: F401 - re-exported (callers import them from here)


# --- full simulation ----------------------------------------------------------------------------
def simulate_lives(starts, lives: int, slopes: SlopeSampler, controller="1", *, ids=(1, 2),
                   check_liftoff: bool = False, max_steps: int = 1_000_000, walkers: int = 512,
                   seed: int = 0, progress: bool = False, failure_names=None, first_life: int = 0,
                   executor=None, chunk: int = 256, model=None, controller_set=None, gaps=None,
                   observe=None) -> LifeTable:
    """Run `lives` lives of the compiled step map, each to failure (or `max_steps`).

    With an `executor` (`analysis.mesh.executors`: process pool or Dask) the lives run in chunks of
    `chunk` lives, one task each; life i always draws from ``default_rng([seed, i])``, so the
    result is the same on every executor.
    starts: (10,) pre-impact state for every life, or (lives, 10) one per life (rad, rad/s);
    controller: an id, "random" or a policy callable (see `controller_chooser`); each step the
    slope is drawn first, then the controller. model: a `model.spec.ModelSpec` (its step map and
    failure set; default the literal model). The same seed gives life i the same slopes under
    every model (common random numbers, `analysis.truth.sensitivity`). controller_set: a
    `control.sets.ControllerSet` whose ids `ids` and the policy's choices are (default the
    model's own controllers). gaps: a `questions.footstep.GapTask`: each step also draws its gap
    (after the slope, before the choice), and a step whose length lands in it fails as ``gap``.
    observe: optional ``observe(rows)`` called with each batch's `step_rows` dict (serial only;
    e.g. `truth.admissibility`'s per-step maxima).
    """
    from ..executors import failure_names as names_fn, step_rows
    lives, walkers, max_steps = int(lives), int(walkers), int(max_steps)
    if lives < 1 or walkers < 1 or max_steps < 1:
        raise UserError("lives, walkers and max_steps must be positive integers")
    starts = np.asarray(starts, float)
    starts = np.broadcast_to(starts, (lives, 10)) if starts.shape == (10,) else starts
    if starts.shape != (lives, 10) or not np.all(np.isfinite(starts)):
        raise UserError(f"start states must be a finite (10,) or ({lives}, 10) array, got {starts.shape}")
    choose = controller_chooser(controller, ids)
    if executor is not None and observe is not None:
        raise UserError("simulate_lives: observe runs in this process only (executor=None)")
    if executor is not None:
        job = life_job(starts, lives, slopes, controller, ids, check_liftoff, max_steps, walkers, seed, model,
                       controller_set, gaps)
        return simulate_many(executor, [job], progress=progress, chunk=chunk)[0]
    names = failure_names or names_fn()
    lengths = np.zeros(lives, np.int64)
    censored = np.zeros(lives, bool)
    causes = Counter()
    slot_life = np.full(walkers, -1)
    rngs = [None] * walkers
    X = np.zeros((walkers, 10))
    nxt, steps, t0 = 0, 0, time.perf_counter()
    work_per_mg, distance = 0.0, 0.0
    bar = LifeProgress(lives, max_steps, progress)

    def launch(slot):
        nonlocal nxt
        if nxt < lives:
            slot_life[slot], X[slot], rngs[slot] = nxt, starts[nxt], np.random.default_rng([seed, first_life + nxt])
            nxt += 1
        else:
            slot_life[slot] = -1

    for slot in range(walkers):
        launch(slot)
    while np.any(slot_life >= 0):
        act = np.flatnonzero(slot_life >= 0)
        s = np.array([slopes.draw(rngs[i], 1, lengths[slot_life[i]])[0] for i in act])
        d = np.array([gaps.draw(rngs[i]) for i in act]) if gaps is not None else np.full(len(act), np.nan)
        c = np.array([choose(rngs[i], X[i], s[j], d[j]) for j, i in enumerate(act)])
        res = step_rows(X[act], c, s, check_liftoff, model, controller_set)
        if gaps is not None:  # a step that lands in its gap fails (code -1)
            res["codes"] = np.where((res["codes"] == 0) & gaps.in_gap(res["length"], d), -1, res["codes"])
        steps += len(act)
        if observe is not None:
            observe(res)
        walked = (res["codes"] == 0) & np.isfinite(res["cost_of_transport"])
        work_per_mg += float(np.sum(res["cost_of_transport"][walked] * res["length"][walked]))
        distance += float(np.sum(res["length"][walked]))
        lengths[slot_life[act]] += 1
        ended = []
        for j, i in enumerate(act):
            life, code = slot_life[i], int(res["codes"][j])
            if code == 0 and lengths[life] < max_steps:
                X[i] = res["x_next"][j]
                continue
            if code:
                causes["gap" if code < 0 else names[code]] += 1
            else:
                censored[life] = True
            ended.append(lengths[life])
            launch(i)
        running = slot_life[slot_life >= 0]
        bar.update(len(act), ended, lengths[running])
    bar.close()
    return LifeTable(lengths, censored, dict(causes), time.perf_counter() - t0, steps,
                     work_per_mg=work_per_mg, distance=distance)


def life_job(starts, lives, slopes, controller, ids, check_liftoff, max_steps, walkers, seed, model,
             controller_set, gaps) -> dict:
    """A `simulate_lives` run as a dict of its arguments (a job of `simulate_many`; ``starts`` one
    row per life): the one place the job's fields are named."""
    return {"starts": starts, "lives": lives, "slopes": slopes, "controller": controller, "ids": tuple(ids),
            "check_liftoff": check_liftoff, "max_steps": max_steps, "walkers": walkers, "seed": seed,
            "model": model, "controller_set": controller_set, "gaps": gaps}


def check_picklable(jobs, executor) -> None:
    """Refuse, in one clear line, a callable controller that cannot be sent to `executor`'s worker
    processes; each distinct controller is pickled once, however many jobs share it."""
    if executor.name == "serial":
        return
    import pickle
    seen = set()
    for job in jobs:
        spec = job["controller"]
        if not callable(spec) or id(spec) in seen:
            continue
        seen.add(id(spec))
        try:
            pickle.dumps(spec)
        except (pickle.PicklingError, AttributeError, TypeError):
            raise UserError("this policy cannot be sent to worker processes (not picklable): "
                             "use the serial executor") from None


def _chunk_task(job: dict, first_life: int):
    t = simulate_lives(**job, first_life=first_life)
    return {"lengths": t.lengths, "censored": t.censored, "causes": t.causes, "steps": t.steps,
            "work_per_mg": t.work_per_mg, "distance": t.distance}


def simulate_many(executor, jobs, predicted=None, progress=False, chunk: int = 256, tasks_per_worker: int = 8,
                  done=None) -> list:
    """Several `simulate_lives` runs as one pool of tasks on `executor` (its workers never idle
    between runs): each job a dict of `simulate_lives`'s arguments (``starts`` one row per life).
    Their lives run in chunks of at most `chunk` lives; with `predicted` (the expected steps of a
    life of each job, e.g. the chain's) a job's chunks hold about 1/(`tasks_per_worker` ×
    workers) of all the predicted steps each, and the largest run first, so that no worker is
    left with a long chunk at the end. Life i of a job draws from ``default_rng([seed, i])``, so
    the `LifeTable`s are those of `simulate_lives` without an executor, on every executor (each
    table's ``wall_s`` is the pool's until its last chunk). ``done(k, table)`` is called as each
    job's last chunk ends."""
    check_picklable(jobs, executor)
    cost = [max(1.0, min(float(p), j["max_steps"])) if p is not None and math.isfinite(p) else float(j["max_steps"])
            for j, p in zip(jobs, predicted or [None] * len(jobs))]
    share = sum(c * j["lives"] for c, j in zip(cost, jobs)) / (tasks_per_worker * getattr(executor, "workers", 1))
    tasks = []
    for k, (job, c) in enumerate(zip(jobs, cost)):
        size = chunk if predicted is None else int(min(chunk, max(1, share // c)))
        for a in range(0, job["lives"], size):
            part = dict(job, starts=np.array(job["starts"][a:a + size]), lives=len(job["starts"][a:a + size]))
            part["walkers"] = min(job["walkers"], part["lives"])
            tasks.append(((k, a), (part, a), c * part["lives"]))
    tasks.sort(key=lambda t: -t[2])
    parts, left, out, t0 = {}, Counter(key[0] for key, _, _ in tasks), [None] * len(jobs), time.perf_counter()
    bar = LifeProgress(sum(j["lives"] for j in jobs), max(j["max_steps"] for j in jobs), progress,
                       expected=None if predicted is None else sum(t[2] for t in tasks))
    for key, res in executor.run(((key, args) for key, args, _ in tasks), fn=_chunk_task):
        parts[key] = res
        bar.update(res["steps"], res["lengths"])
        left[key[0]] -= 1
        if not left[key[0]]:
            out[key[0]] = _joined([parts.pop(p) for p in sorted(p for p in parts if p[0] == key[0])],
                                  time.perf_counter() - t0)
            if done is not None:
                done(key[0], out[key[0]])
    bar.close()
    return out


def _joined(chunks, wall) -> LifeTable:
    causes = Counter()
    for res in chunks:
        causes.update(res["causes"])
    return LifeTable(np.concatenate([r["lengths"] for r in chunks]), np.concatenate([r["censored"] for r in chunks]),
                     dict(causes), wall, int(sum(r["steps"] for r in chunks)),
                     work_per_mg=float(sum(r["work_per_mg"] for r in chunks)),
                     distance=float(sum(r["distance"] for r in chunks)))


# --- one question, as `fivelink montecarlo` asks it -------------------------------------------------
def run_question(controller, mu: float, sigma: float, lives: int, *, start="nominal", mesh=None,
                 chain: bool = False, check_liftoff: bool = False, burn_in: int = 10,
                 max_steps: int = 1_000_000, walkers: int = 512, seed: int = 0, progress: bool = False,
                 executor=None, model=None, controllers=None, engine: str = "fast", checkpoint=None) -> dict:
    """Mean steps before failure for `controller` on slopes ~ N(mu, sigma), as a summary dict.

    Without a mesh: full simulation on continuous slopes from `start` ("nominal": the
    controller's level-ground pre-impact state, controller 1's for "random"; or a (10,) state).
    With a mesh (a `questions.mesh.Mesh`): its slope columns (eq. 14) and failure set (its
    ``check_liftoff`` or the argument), and ``start="qsd"`` samples the start states from the
    chain's quasi-stationary distribution; ``chain=True`` walks the mesh's chain itself (mesh
    Monte Carlo, `Question.chain_lives`) instead. model: a `model.spec.ModelSpec` (default: the
    mesh's model, else the literal one; a model other than the mesh's is refused). controllers:
    a `control.sets.ControllerSet` whose ids `controller` names (default: the mesh's set, else
    the model's own controllers; a set other than the mesh's is refused); when it is not the
    model's own, the summary records it (``controller_set``) and the controller's name.
    engine: "fast" (the compiled map), "contact" (`contact_lives`: the same lives and slope
    streams on Drake's compliant contact, serially, resumable from `checkpoint`) or "drake" (the
    same on the reference Drake diagram).
    """
    from ...control.sets import is_model_set
    model, cset, ids, slopes, check_liftoff, q = _question_setup(controller, mu, sigma, mesh, check_liftoff, model,
                                                                 controllers)
    warnings = [] if q is None else list(q.checks)
    if chain:
        if mesh is None:
            raise UserError("the chain Monte Carlo needs a mesh")
        if not (isinstance(start, str) and start in ("nominal", "qsd")):
            raise UserError("on a mesh's chain, --start must be nominal or qsd")
        table = q.chain_lives(lives, seed=seed, max_steps=max_steps, start=start)
    elif engine in ("contact", "drake"):
        from .contact_lives import contact_lives
        table = contact_lives(**_job((model, cset, ids, slopes, check_liftoff, q), controller, start, mesh, lives,
                                     max_steps, walkers, seed), checkpoint=checkpoint, engine=engine,
                              progress=progress and f"{engine} engine: controller {controller}, N({mu:g}, {sigma:g}) deg")
    else:
        table = simulate_lives(**_job((model, cset, ids, slopes, check_liftoff, q), controller, start, mesh, lives,
                                      max_steps, walkers, seed), executor=executor,
                               progress=progress and (f"simulation: controller {controller}, N({mu:g}, {sigma:g}) deg, "
                                                      + ("mesh columns" if mesh is not None else "continuous")))
    out = table.summary(burn_in)
    if engine != "fast":
        out["short_steps"] = table.short_steps
    if gap_task(controller) is not None:
        out["gaps"] = gap_task(controller).summary()
    out.update({"controller": str(controller), "mu_deg": mu, "sigma_deg": sigma, "kind": "chain" if chain else
                "simulation", "slopes": "mesh columns" if mesh is not None else "continuous",
                "start": start if isinstance(start, str) else np.rad2deg(start).tolist(),
                "check_liftoff": bool(check_liftoff), "seed": int(seed), "warnings": warnings, "engine": engine,
                "model": model.summary()})
    if not is_model_set(cset, model):
        out["controller_set"] = cset.summary()
        if isinstance(controller, (int, np.integer)) or (isinstance(controller, str) and controller.isdigit()):
            out["controller_name"] = cset.name_of(int(controller))
    return out


def question_job(controller, mu: float, sigma: float, lives: int, *, start="nominal", mesh=None,
                 check_liftoff: bool = False, max_steps: int = 1_000_000, walkers: int = 512, seed: int = 0,
                 model=None, controllers=None) -> dict:
    """The full simulation `run_question` runs for these arguments, as `simulate_lives`'s
    arguments (a dict, ``starts`` one row per life): `simulate_many` runs several at once."""
    setup = _question_setup(controller, mu, sigma, mesh, check_liftoff, model, controllers)
    return _job(setup, controller, start, mesh, lives, max_steps, walkers, seed)


def _job(setup, controller, start, mesh, lives, max_steps, walkers, seed) -> dict:
    model, cset, ids, slopes, check_liftoff, q = setup
    starts = np.broadcast_to(_starts(start, controller, ids, mesh, q, lives, seed, model, cset), (lives, 10))
    return life_job(starts, lives, slopes, controller, ids, check_liftoff, max_steps, walkers, seed, model, cset,
                    gap_task(controller))


def _question_setup(controller, mu, sigma, mesh, check_liftoff, model, controllers):
    """(model, controller set, ids, slope sampler, check_liftoff, mesh question or None) of a
    `run_question`: the mesh's model, set, slope columns and failure set when a mesh is given;
    an unknown controller refused before any work. `model` and `controllers` are what the caller
    names: on a mesh, checked to be its own (not given: the mesh's); without one, read by
    `control.sets.model_and_set` (not given: the literal model, the model's own set)."""
    from ...control.sets import model_and_set
    from ..mesh.artifact import check_given
    q, slopes = None, SlopeSampler(mu, sigma)
    if mesh is None:
        model, cset = model_and_set(model, controllers)
        ids = tuple(range(1, len(cset) + 1))
    else:
        check_given(mesh.meta, model, controllers)
        model, cset = mesh.model, mesh.controller_set
        q = mesh.question(controller, mu, sigma)
        ids = tuple(mesh.controllers)
        slopes = SlopeSampler(mu, sigma, tuple(mesh.slopes))
        check_liftoff = check_liftoff or mesh.check_liftoff
    controller_chooser(controller, ids)
    return model, cset, ids, slopes, check_liftoff, q


def mesh_lives(mesh, controller, mu: float, sigma: float, lives: int, max_steps: int, seed: int = 0,
               progress=False, stretch: int = 0) -> LifeTable:
    """The lives of `run_question` on a mesh (its slope columns, failure set, model and set, from
    the nominal state), each stopped at `max_steps`, as the `LifeTable` itself; ``stretch`` > 0:
    on the alternating terrain of `SlopeSampler`."""
    model, cset, ids, slopes, check_liftoff, q = _question_setup(controller, mu, sigma, mesh, False, None, None)
    slopes = dataclasses.replace(slopes, stretch=int(stretch))
    return simulate_lives(_starts("nominal", controller, ids, mesh, q, lives, seed, model, cset), lives, slopes,
                          controller, ids=ids, check_liftoff=check_liftoff, max_steps=max_steps, seed=seed,
                          model=model, controller_set=cset, progress=progress, gaps=gap_task(controller))


def gap_task(controller):
    """The footstep task a policy was built for (`questions.footstep.Footstep`), else None: its
    lives are simulated on that task's gaps."""
    return getattr(controller, "task", None) if getattr(controller, "sees_gap", False) else None


def _starts(start, controller, ids, mesh, q, lives, seed, model, cset):
    """Start states: drawn from the chain's quasi-stationary distribution ("qsd"), the nominal
    state (the mesh's own point when it has one), or the given state."""
    if isinstance(start, str) and start == "qsd":
        from ..chain.markov import quasi_stationary
        p = quasi_stationary(q.T_mesh)
        idx = np.random.default_rng([seed, 99]).choice(len(p), size=lives, p=p / p.sum())
        return mesh["P"][idx]
    if isinstance(start, str) and start == "nominal":
        if mesh is not None:
            return mesh.nominal_state(controller)
        from ..chain.markov import start_controller
        from ..executors import settled_nominal
        return settled_nominal(start_controller(controller, ids), model, cset)
    return np.asarray(start, float)
