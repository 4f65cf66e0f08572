"""Meshing the reachable pre-impact states into a step-to-step Markov map (Section IV-B).

Recipe (paper, Section IV-B): start from `seed_states` pre-impact states observed while walking on
the eq. 11 terrain with the controller picked at random each step; for every mesh point, every
controller and every slope of the slope set, take one step of the compiled map; a resulting
state x is a new point when ``d_closest(x) = min_p Σ_i ((x_i - p_i)/R_i)² > threshold`` (eqs.
12–13, R of Table IV times ``radius_scale``; or, with ``metric = "sensitivity"``, the metric matched
to the dynamics of `analysis.mesh.metric`: d = |L (x - p)|²); repeat on the new points until none is
added (or, as a guard, until ``max_iterations`` iterations or more than ``max_points`` points:
the artifact is then marked not closed; with ``max_points_strict = true`` an iteration admits
only its first candidates up to ``max_points`` and the guard holds at ``max_points``, so that
with many columns one iteration cannot overshoot the budget several times over). Nearest neighbours come from a KD-tree (scipy) in the
metric's coordinates z = L x.

Frontier closure (``frontier_closure = true``): when the guard stops the growth, the points not
yet expanded are still stepped on every column and their successors assigned to their nearest
existing points (no new points), so the chain is complete; the assignment distance (``dist``)
stays in the artifact as the error indicator, and the artifact is marked ``frontier_closed``.
With ``frontier_far`` > 0 a successor farther than that (d²) from every point is not snapped
(a far snap can turn a point into its own successor on every column: an immortal trap) but
sent to the failure state, as a step out of the meshed set; ``cause`` stays 0 (the step itself
did not fail), ``dist`` keeps the distance. With ``frontier_self_fails = true`` a successor
that would be snapped back onto its own point from outside that point's cell (d² above the
threshold) goes to the failure state too: the walker moved by more than a cell into a region
with no point, and the snap would make it stand still — a point whose every successor does this
never fails in the chain (measured on a 150,000-point controller-2 mesh: 13 such points,
reachable from the nominal state, made every mean life infinite); with column selection the
rule covers borrowed transitions as well (`guided.GuidedGrowth._borrow`). Guided growth
(``guide_tolerance`` > 0, `analysis.mesh.guide`) then expands the frontier where the probe
questions' chains use it, until no guided probe exceeds the tolerance or the mesh has ``guide_max_points``; with
``guide_repair_points``, up to REPAIR_ROUNDS more rounds admit only what probes trapped in a
quasi-stationary cluster select (`_round_plan`). With ``guide_column_weight`` w a guided point
is stepped only on the columns its selecting probes weigh at least w, and every (point, column)
never stepped borrows the transition of the nearest point that stepped that column (`_borrow`;
the artifact's ``borrowed_from``).
With ``nominal_seeds = true`` the first seeds are the controllers' nominal (level-ground)
pre-impact states (`nominal`), recorded in the metadata as ``nominal_points``.

Determinism: an iteration's rows are (parent index, column) in that order; its new points are
admitted in that order (a candidate is admitted unless it lies within the threshold of an
existing point or of a candidate admitted before it), so the mesh depends on neither batch
size nor executor. The final map M points every transition at its nearest point of the final
mesh (``n`` for the absorbing failure state).

Checkpoints (``OUT.ckpt/``, `checkpoint`): a run killed at any moment resumes with
``resume=True`` without redoing finished batches. The guided rounds are in `guided`.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import shutil
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ...errors import UserError
from .artifact import atomic_savez, load_npz, save_mesh
from .config import MeshConfig
from .checkpoint import Checkpoints
from ..executors import RESULT_FIELDS, SerialExecutor, failure_names
from .guided import GuidedGrowth, origin_of

SEED_WARMUP_STEPS = 5  # steps walked before the seed states are recorded (start-up transient)
SEED_WALKS = 20  # seeding walks that may fall before the seeds are refused (each a new seed, SEED_STRIDE apart)
SEED_STRIDE = 1_000_003


def model_hash(config: MeshConfig, model=None, controllers=None) -> str:
    """Hash of what a mesh's transitions depend on besides its config, computed one way: the
    model's digest (`ModelSpec.digest`: Table I, gains, references, options, failure set), the
    meshed controllers' parameters (`controllers_digest` of the config's ids in `controllers`, a
    `control.sets.ControllerSet`; a set other than the model's own, `is_model_set`, enters with
    its digest, as its ids name its controllers) and the compiled map's integration settings.
    Either not given: `control.sets.model_and_set`'s (the literal model, the model's own set)."""
    from ...control.params import controllers_digest
    from ...control.sets import is_model_set, model_and_set
    from ...fast import settings  # not `fast.stepmap`: that imports numba (~0.25 s)
    model, controllers = model_and_set(model, controllers)
    known = controllers.by_id()
    missing = [c for c in config.controllers if c not in known]
    if missing:
        raise UserError(f"mesh config: controllers {list(config.controllers)} name ids {missing} that the controller "
                         f"set does not have (ids {', '.join(map(str, sorted(known)))})")
    doc = {"model": model.digest(), "controllers": controllers_digest({c: known[c] for c in config.controllers}),
           "h": settings.DEFAULT_H, "kernel": settings.KERNEL_VERSION,
           "controller_set": None if is_model_set(controllers, model) else controllers.digest()}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def observe_seed_states(config: MeshConfig, engine: str = "fast", model=None, controllers=None) -> np.ndarray:
    """Pre-impact states of a walk on the eq. 11 terrain, controller random each step (seeded),
    after `SEED_WARMUP_STEPS` steps from the first controller's reference guess; a walk that
    falls (a set of controllers that do not all walk on each other's states) keeps its states
    and is followed by another from the same guess, seed + `SEED_STRIDE` (on `model`,
    a `model.spec.ModelSpec`; the config's controllers are ids of `controllers`, a `ControllerSet`;
    either not given: `control.sets.model_and_set`'s)."""
    from ...control.sets import model_and_set
    from ...engines import make_walker
    from ...model.terrain import SineTerrain
    from ...nominal import reference_guess
    model, cset = model_and_set(model, controllers)
    known = cset.by_id()
    controllers = {c: known[c] for c in config.controllers}
    walker = make_walker(engine, controllers=controllers, model=model)
    x0 = reference_guess(controllers[config.controllers[0]])
    found, falls = [], []
    while sum(map(len, found)) < config.seed_states:  # a walk that falls is followed by another
        if len(falls) == SEED_WALKS:
            raise UserError(f"mesh seeding: {SEED_WALKS} walks on the eq. 11 terrain with the controller drawn at "
                             f"random each step fell ({', '.join(falls[:3])}, ...) before {config.seed_states} "
                             "pre-impact states were seen: the set's controllers do not walk on each other's states; "
                             "lower seed_states or leave the controller that falls out of the set")
        log = walker.walk(x0, config.seed_states - sum(map(len, found)) + SEED_WARMUP_STEPS, "random", SineTerrain(),
                          seed=config.seed + SEED_STRIDE * len(falls))
        found.append(log.pre_impact_states()[SEED_WARMUP_STEPS:])
        if log.failure:
            falls.append(f"{log.failure} at step {len(log.steps)}")
    seeds = np.vstack(found)[:config.seed_states]
    if config.nominal_seeds:
        from ...nominal import nominal_state
        seeds = np.vstack([[nominal_state(c, walker.step, controllers) for c in config.controllers], seeds])
    return seeds


@dataclasses.dataclass
class MeshResult:
    path: Path
    points: int
    iterations: list
    total_steps: int
    failures: dict
    wall_s: float
    closed: bool = True
    frontier_closed: bool = False

    def summary(self) -> str:
        lines = [f"mesh: {self.points} points after {len(self.iterations)} iterations, "
                 f"{self.total_steps} steps, {self.wall_s:.1f} s wall"
                 + ("" if self.closed else
                    " — frontier-closed (the growth ended, converged below guide_tolerance or at "
                    "max_points/max_iterations; the last points' successors were assigned to their "
                    "nearest points)" if self.frontier_closed else
                    " — NOT CLOSED (stopped by max_iterations/max_points; the last points were not expanded)")]
        for it in self.iterations:
            lines.append(f"  iteration {it['iteration']}: {it['rows']} steps from {it['parents']} points, "
                         f"{it['added']} added, {it['failures']} failed"
                         + (f" (guided: worst guided probe {it['guide_worst']:.3g} frontier transitions per life)"
                            if math.isfinite(it.get("guide_worst", math.nan)) else ""))
        lines.append("  failures by cause: " + (", ".join(f"{k} {v}" for k, v in sorted(self.failures.items()))
                                                 or "none"))
        return "\n".join(lines)


class MeshBuilder(Checkpoints, GuidedGrowth):
    """One mesh build (module docstring); `run` grows it, `_finish` writes the artifact."""

    def __init__(self, config: MeshConfig, out, executor=None, resume: bool = False,
                 progress: bool = True, seed_fn=observe_seed_states, model=None, controllers=None):
        from ...control.sets import model_and_set
        from .artifact import mesh_records
        self.model, self.cset = model_and_set(model, controllers)
        if seed_fn is observe_seed_states:
            seed_fn = functools.partial(observe_seed_states, model=self.model, controllers=self.cset)
        self.config, self.out = config, Path(out)
        self.executor = executor or SerialExecutor()
        self.ckpt = Path(str(self.out) + ".ckpt")
        self.resume, self.progress, self.seed_fn = resume, progress, seed_fn
        self.columns = config.columns
        self._cache = {}  # (iteration, parents) -> that iteration's step results (`_results`)
        self.L = None  # the metric's map z = L x, fixed once the seeds are known (`_metric`)
        self.meta = {"config": config.mesh_dict(), "config_digest": config.digest(),
                     "model_hash": model_hash(config, self.model, self.cset), **mesh_records(self.model, self.cset)}

    def _z(self, X) -> np.ndarray:
        return np.asarray(X) @ self.L.T

    # --- the algorithm --------------------------------------------------------------------------------
    def run(self) -> MeshResult:
        t0 = time.perf_counter()
        self._open_checkpoint()
        P, origin, stats, stepped, pending = self._state()
        self.L = self._metric()
        ncol = len(self.columns)
        while len(pending):
            frontier = self._guard_hit(P, stats)
            if frontier and not self.config.frontier_closure:
                break
            it = len(stats) + 1
            t_it = time.perf_counter()
            res = self._iterate(it, P, pending)
            stats.append({"iteration": it, "points": len(P), "parents": len(np.unique(pending // ncol)),
                          "rows": len(pending), "added": 0, "failures": int(np.sum(res["codes"] != 0)),
                          "frontier": int(frontier), "guide_worst": math.nan})
            stepped = np.r_[stepped, pending]
            expand, columns = np.zeros(0, np.int64), None  # columns None: every column of the new points
            if not frontier:
                rows = self._admit(P, res["x_next"], np.flatnonzero(res["codes"] == 0))
                if self.config.max_points_strict:  # the first candidates, in the admission order
                    rows = rows[:max(self.config.max_points - len(P), 0)]
                new, parent = res["x_next"][rows], origin_of(pending[rows], ncol)
            elif self.config.guided:
                new, parent, stats[-1]["guide_worst"], columns, expand = self._guide(P, stats, stepped)
            else:
                new, parent = np.zeros((0, 10)), np.zeros((0, 2), np.int64)
            stats[-1].update(added=len(new), wall_s=time.perf_counter() - t_it)
            pending = np.r_[expand, self._all_rows(len(P), len(P) + len(new)) if columns is None else
                            len(P) * ncol + np.flatnonzero(columns)]
            P = np.vstack([P, new])
            origin = np.vstack([origin, parent])
            self._save_state(P, origin, stats, stepped, pending)
        return self._finish(P, origin, stats, stepped, time.perf_counter() - t0)

    def _transitions(self, P, res):
        """M, d² and the borrowing source (-1: stepped) of every (point, column): `_snap` for the
        stepped rows, and with ``guide_column_weight`` `_borrow` for the others."""
        ok = res["codes"] == 0
        M, d2 = self._snap(P, res["x_next"], ok)
        stepped = res["codes"] >= 0
        source = np.full(M.shape, -1, np.int32)
        if self.config.guide_column_weight and not stepped.all():
            self._borrow(P, M, d2, source, stepped)
        else:
            M[~stepped] = -1
        return M, d2, source

    def _nominal_points(self) -> dict:
        """{controller: index of its nominal point} (the first seeds, with ``nominal_seeds``)."""
        return {c: i for i, c in enumerate(self.config.controllers)} if self.config.nominal_seeds else {}

    def _guard_hit(self, P, stats) -> bool:
        c = self.config
        full = len(P) >= c.max_points if c.max_points_strict else len(P) > c.max_points
        return bool((c.max_iterations and len(stats) >= c.max_iterations) or (c.max_points and full))

    def _rows(self, P, rows):
        """The step map's inputs (states, controllers, slopes) of flat rows point · ncol + column."""
        ncol = len(self.columns)
        cols = rows % ncol
        return P[rows // ncol], self.columns[cols, 0].astype(np.int64), self.columns[cols, 1]

    def _iterate(self, it, P, rows) -> dict:
        X, c, s = self._rows(P, rows)
        B = self.config.batch_rows
        nb = math.ceil(len(X) / B)
        todo = [b for b in range(nb) if not self._batch_ok(it, b)]
        tag = self.meta["config_digest"]
        check = self.config.check_liftoff
        tasks = ((f"{tag}-{it}-{b}", (X[b * B:(b + 1) * B], c[b * B:(b + 1) * B], s[b * B:(b + 1) * B], check,
                                      self.model, self.cset)) for b in todo)
        bar = self._bar(it, len(X), len(P), (nb - len(todo)) * B)
        for key, res in self.executor.run(tasks):
            b = int(key.rsplit("-", 1)[1])
            atomic_savez(self._batch_path(it, b), **res)
            bar.update(len(res["codes"]))
        bar.close()
        parts = [load_npz(self._batch_path(it, b), "checkpoint batch") for b in range(nb)]
        return {f: np.concatenate([p[f] for p in parts]) for f in RESULT_FIELDS}

    def _bar(self, it, total, points, done):
        from tqdm import tqdm
        return tqdm(total=total, initial=min(done, total), unit="step", disable=not self.progress,
                    desc=f"iteration {it} ({points} points)", file=sys.stderr, smoothing=0.1)

    def _admit(self, P, x_next, rows, threshold: float | None = None) -> np.ndarray:
        """The rows (in order) whose next states become new points (see the module docstring):
        farther than `threshold` (d², default the config's) from every point and from every
        candidate admitted before them."""
        if len(rows) == 0:
            return rows
        threshold = self.config.threshold if threshold is None else threshold
        thr = math.sqrt(threshold)
        Y = self._z(x_next[rows])
        d, _ = cKDTree(self._z(P)).query(Y)
        idx = np.flatnonzero(d ** 2 > threshold)
        Y = Y[idx]
        tree = cKDTree(Y)
        keep = np.ones(len(idx), bool)
        for i in range(len(idx)):
            if keep[i]:
                near = np.asarray(tree.query_ball_point(Y[i], thr), dtype=np.int64)
                keep[near[near > i]] = False
        # query_ball_point counts distances <= thr: a candidate at exactly the threshold of an
        # admitted one is not new, as the rule "> threshold" says.
        return rows[idx[keep]]

    def _finish(self, P, origin, stats, stepped, wall) -> MeshResult:
        n, ncol = len(P), len(self.columns)
        frontier = bool(stats and stats[-1]["frontier"])
        closed = (not stats or stats[-1]["added"] == 0) and not frontier
        names = ("max_friction_ratio", "min_normal_force", "scuff_depth", "liftoff_velocity", "impulse_ratio",
                 "duration")
        fields = {f: np.full((n, ncol), np.nan, np.float32) for f in names}
        cause = np.full((n, ncol), -1, np.int8)
        M = np.full((n, ncol), -1, np.int32)
        dist = np.full((n, ncol), np.nan, np.float32)
        borrowed = {}
        if stats:
            res = self._results(stats, stepped, n)
            cause[:], fields = res["codes"], {f: res[f].astype(np.float32) for f in names}
            M[:], dist[:], source = self._transitions(P, res)
            if self.config.guide_column_weight:
                borrowed = {"borrowed_from": source}
        failures = self._failure_counts(cause)
        arrays = {"P": P, "M": M, "cause": cause, "dist": dist, "columns": self.columns,
                  "origin_parent": origin[:, 0].astype(np.int32), "origin_column": origin[:, 1].astype(np.int16),
                  "parent_iteration": self._point_iterations(stats, n),
                  "iter_points": np.array([s["points"] for s in stats], np.int64),
                  "iter_added": np.array([s["added"] for s in stats], np.int64),
                  "iter_rows": np.array([s["rows"] for s in stats], np.int64),
                  "iter_failures": np.array([s["failures"] for s in stats], np.int64),
                  "iter_wall_s": np.array([s["wall_s"] for s in stats]), "metric": self.L,
                  "iter_guide_worst": np.array([s.get("guide_worst", math.nan) for s in stats]),
                  **{("friction_ratio" if f == "max_friction_ratio" else f): v for f, v in fields.items()},
                  **borrowed}
        nominal = {str(c): i for c, i in self._nominal_points().items()}
        save_mesh(self.out, arrays, {**self.meta, "seed": self.config.seed, "closed": bool(closed),
                                     "frontier_closed": frontier, "nominal_points": nominal,
                                     "failure_names": self._failure_names(), "versions": _versions()})
        shutil.rmtree(self.ckpt, ignore_errors=True)
        iters = [{"iteration": int(s["iteration"]), "parents": int(s["parents"]), "rows": int(s["rows"]),
                  "added": int(s["added"]), "failures": int(s["failures"]),
                  "guide_worst": float(s.get("guide_worst", math.nan))} for s in stats]
        return MeshResult(self.out, n, iters, int(sum(s["rows"] for s in stats)), failures, wall, bool(closed),
                          frontier)

    @staticmethod
    def _point_iterations(stats, n):
        out = np.zeros(n, np.int16)
        for s in stats:
            out[int(s["points"]):] = int(s["iteration"])
        return out

    @staticmethod
    def _failure_names():
        return failure_names()

    def _failure_counts(self, cause) -> dict:
        names = self._failure_names()
        codes, counts = np.unique(cause[cause > 0], return_counts=True)
        return {names[int(c)]: int(k) for c, k in zip(codes, counts)}


def _versions() -> dict:
    from importlib import metadata
    out = {}
    for pkg in ("fivelink-drake", "numpy", "scipy", "numba", "drake"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def build_mesh(config: MeshConfig, out, executor=None, resume=False, progress=True, seed_fn=observe_seed_states,
               model=None, controllers=None):
    """Grow the mesh of `config` into the artifact `out` (module docstring); `model` a
    `model.spec.ModelSpec`, `controllers` a `control.sets.ControllerSet` whose ids the config's
    controllers are (either not given: `control.sets.model_and_set`'s; recorded in the
    artifact's meta as `artifact.mesh_records` says)."""
    return MeshBuilder(config, out, executor, resume, progress, seed_fn, model, controllers).run()
