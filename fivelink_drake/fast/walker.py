"""`FastWalker`: `sim.walker.Walker`'s API on the compiled step map (`fast.kernels`).

``walk(x0, steps, controller, terrain, seed, progress)`` and ``step(x_pre, controller,
slope_deg)`` return the same `WalkLog` / `StepRecord` objects as the Drake walker, with the same
conventions: the walk starts with the impact at x0 with the impacting foot at the world origin
(the first stance foot is (0, 0)); the stance foot of step k+1 is the swing foot's world position
at step k's touchdown; step k's ground is ``terrain.ground_for_step(k, stance_foot)`` and its
controller ``policy(x_pre, ground, k)`` (`policy.make_policy`: an id, ``"random"``, a
callable, or a `policy.Chooser` such as `analysis.questions.policies.SimpleSwitching` or `Optimal`); `StepRecord.foot` is the stance foot in the world, ``t_end`` the cumulative time of the
step's end, ``slope_deg`` the ground's nominal slope (for a height field: the local slope at the
stance foot, as `HeightFunction.ground_for_step` gives it).

Terrains: whatever the kernel's ground (a ramp plus a sum of sines in world x) represents —
`Level`, `SineTerrain` (eq. 11, or other sine terms), and any terrain whose grounds are ramps
(`Ramps`, `RandomSlopes`, ...). An arbitrary `HeightFunction` raises a ValueError (use
engine="drake").

Failure names are the fast map's (`fast.kernels.FAILURE_NAMES`: stance_knee, swing_knee, hip,
torso_top, timeout, non_finite), plus ``no_liftoff`` with ``check_liftoff`` (the trailing foot's
velocity along the ground normal after the impact that starts a step is ≤ 0; the record's x_end
is then the post-impact state, as the Drake walker's) and ``stance_liftoff`` (the stance foot's
normal force reached zero during the swing; the record ends at the touchdown). ``friction_limit`` is not supported by
the fast engine (it raises). The Drake walker's integration settings (integrator, accuracy,
max_step_size) do not apply: the fast engine's accuracy is set by its integrator (``method``) and step ``h``.

``FastWalker(model=spec)`` walks a model file (`model.spec.ModelSpec`): `FastStepMap(model=spec)`
(its Table I through its URDF's plant, its controllers) and its failure set, applied to every
step the map completes by `fast.failures.apply_failure_set` as the mesh and Monte Carlo do
(``timeout`` for timeout_s < 3 s, ``scuff``, ``impact_slip``, ``slip`` at Table I's µs, and the
lift-off checks above with ``failures.liftoff``); the record of such a step ends at its
touchdown (x_end), its x_pre is None. The Drake walker (`sim.walker.Walker(model=spec)`)
names the same failures at the same thresholds but stops at the first failing sample.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import UserError
from ..control.sets import controller_id
from ..model.terrain import Ground, HeightFunction, Level, SineTerrain, Terrain, check_slope
from ..policy import make_policy
from ..records import BatchResult, StepDiagnostics, StepRecord, WalkLog, check_state
from . import kernels as kn
from .stepmap import FastStepMap

_NO_TERMS = np.zeros((0, 2))


@dataclasses.dataclass
class FastImpactEvent:
    """What `FastWalker.walk` passes to `progress` at each touchdown (the Drake walker passes its
    `ImpactEvent`; the fields step, time and x_minus are common)."""

    step: int
    time: float
    x_minus: np.ndarray
    controller: int
    foot: tuple
    ground: Ground


class FastWalker:
    """The walker on the compiled step map.

    controllers: a `ControllerSet` or {id: ControllerParams} (default the model's own); options: a
    `sim.walker.WalkerOptions` (only check_liftoff and max_step_time = 3 s are meaningful here;
    friction_limit, impact_friction_limit, scuff_tolerance and record_trajectory raise);
    check_liftoff: overrides options'; method, h:
    the integrator and its step (s) (`FastStepMap`); fast: an existing `FastStepMap` to reuse
    (then controllers, method, h and model are its own); model: a model file's name, path or
    `model.spec.ModelSpec` (default: the literal model): its map and failure set (module
    docstring); an explicit check_liftoff, or
    options' check_liftoff = True, wins over its ``failures.liftoff``.
    """

    def __init__(self, controllers=None, options=None, *, check_liftoff=None, friction_limit=None,
                 h=None, method=None, fast: FastStepMap | None = None, params=None, model=None):
        if options is not None:
            if getattr(options, "friction_limit", None) is not None:
                friction_limit = options.friction_limit
            if getattr(options, "record_trajectory", False):
                raise UserError("record_trajectory is not supported by the fast engine: use engine='drake'")
            mst = getattr(options, "max_step_time", kn.MAX_STEP_TIME)
            if mst != kn.MAX_STEP_TIME:
                raise UserError(f"max_step_time={mst!r} is not supported by the fast engine "
                                 f"(fixed at {kn.MAX_STEP_TIME} s): use engine='drake'")
            for name in ("impact_friction_limit", "scuff_tolerance"):
                if getattr(options, name, None) is not None:
                    raise UserError(f"{name} is not supported by the fast engine: use a model file's [failures] "
                                     "(model=...) or engine='drake'")
            if check_liftoff is None and getattr(options, "check_liftoff", False):
                check_liftoff = True
        if friction_limit is not None:
            raise UserError("friction_limit is not supported by the fast engine: use engine='drake'")
        if fast is None:
            fast = FastStepMap(controllers, params=params, h=h, method=method, model=model)
        self.fast, self.model, self.failures = fast, fast.model, fast.failures
        self.check_liftoff = bool(self.failures.liftoff if check_liftoff is None else check_liftoff)
        self.controllers = self.fast.controllers
        self.K = self.fast.K
        self._cp = {c: np.ascontiguousarray(self.fast.CP[i]) for i, c in enumerate(self.fast.ids)}
        self._h = {c: float(self.fast.h[i]) for i, c in enumerate(self.fast.ids)}
        self._method = self.fast.method_code

    # --- public API ---------------------------------------------------------------------------------
    def step(self, x_pre, controller: int, slope_deg: float) -> StepRecord:
        """One step of the Poincaré map from pre-impact x_pre on a ramp of slope_deg through the
        stance foot (at the origin), like `Walker.step`."""
        controller = self._check_controller(controller)
        check_slope(slope_deg)
        return self.fast.step(x_pre, controller, slope_deg, check_liftoff=self.check_liftoff)

    def walk(self, x0, steps: int, controller=1, terrain: Terrain | None = None, seed: int = 0,
             progress=None) -> WalkLog:
        """Walk up to `steps` steps from pre-impact x0 (see `Walker.walk`); progress, if given, is
        called with a `FastImpactEvent` at each touchdown."""
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise UserError(f"steps must be a positive integer, got {steps!r}")
        policy = make_policy(controller, self.controllers, seed)
        terrain = terrain if terrain is not None else Level()
        terms = self._terrain_terms(terrain)
        x = check_state(x0)
        log = WalkLog()
        K, cps, hs, method = self.K, self._cp, self._h, self._method
        foot = (0.0, 0.0)
        t = 0.0
        diag = np.empty(kn.NDIAG)
        counts = np.zeros(2)
        for k in range(int(steps)):
            ground = terrain.ground_for_step(k, foot)
            cid = int(policy(x, ground, k))
            slope, gc0, ST = self._kernel_ground(terrain, terms, ground, foot, k)
            if self.check_liftoff:
                rec = self._liftoff_failure(x, ground, foot, k, cid, t)
                if rec is not None:
                    log.records.append(rec)
                    log.failure = rec.failure
                    break
            x_next = np.empty(10)
            x_end = np.empty(10)
            code = kn.step_one(x, K, cps[cid], slope, foot[0], gc0, ST, hs[cid], method, x_next, x_end,
                               diag, counts)
            t_end = t + diag[kn.D_DUR]
            r = self.fast.apply_failures(BatchResult.from_vectors(x_next[None], x_end[None], np.array([code]), diag[None],
                                                                  counts[:1], np.array([cid]), np.array([slope])),
                                         self.check_liftoff)  # the map's failure set, lift-off included
            failure = None if r.ok[0] else r.failure_names[0]
            log.records.append(StepRecord(
                index=k, controller=cid, slope_deg=ground.slope_deg, x_pre=None if failure else x_next,
                failure=failure, x_end=x_end, t_end=t_end, foot=foot, diagnostics=StepDiagnostics.from_vector(diag)))
            if failure:
                log.failure = failure
                break
            if progress is not None:
                progress(FastImpactEvent(k, t_end, x_next, cid, foot, ground))
            fx, fz = _swing_foot(K, x_next)
            foot = (foot[0] + fx, foot[1] + fz)
            x, t = x_next, t_end
        return log

    # --- internals ------------------------------------------------------------------------------------
    def _check_controller(self, cid) -> int:
        return controller_id(cid, self.controllers)  # an id, "2" or a name (e.g. "c2")

    @staticmethod
    def _terrain_terms(terrain):
        """The sine terms (K, 2) of a height-field terrain, None for per-step-ramp terrains."""
        if not isinstance(terrain, Terrain):
            raise UserError(f"terrain must be a Terrain, got {terrain!r}")
        if isinstance(terrain, SineTerrain):
            terms = np.ascontiguousarray(np.asarray(terrain.terms, dtype=np.float64).reshape(-1, 2))
            if not np.all(np.isfinite(terms)):
                raise UserError("SineTerrain terms must be finite")
            return terms if len(terms) else _NO_TERMS
        if isinstance(terrain, Level):
            return _NO_TERMS
        if isinstance(terrain, HeightFunction):
            raise UserError(f"the fast engine supports level, sine and ramp terrains, not an arbitrary "
                             f"height function ({type(terrain).__name__}): use engine='drake'")
        return None

    @staticmethod
    def _kernel_ground(terrain, terms, ground, foot, k):
        """(ramp slope deg, gc0, sine terms) of step k's ground for the kernel (`fast.kernels`)."""
        if terms is not None:  # a height field h(x) = Σ a sin(w x): ramp part 0 through z = 0
            return 0.0, foot[1], terms
        if not ground.is_ramp:
            raise UserError(f"the fast engine supports level, sine and ramp terrains; step {k}'s ground from "
                             f"{type(terrain).__name__} is not a ramp: use engine='drake'")
        s = ground.slope_deg
        ax, az = ground.anchor
        gc0 = 0.0 if (ax == foot[0] and az == foot[1]) else foot[1] - (az + math.tan(math.radians(s)) * (foot[0] - ax))
        return s, gc0, _NO_TERMS

    def _liftoff_failure(self, x, ground, foot, k, cid, t):
        x_plus, F, vt = kn.impact_alloc(self.K, x)
        tan, n = ground.frame(foot[0])
        lift = float(vt @ n)
        if not lift <= 0:
            return None
        fn = float(F @ n)
        ratio = abs(float(F @ tan)) / fn if fn > 0 else math.inf
        length = float(kn.swing_foot_x(x_plus, self.K)) if np.all(np.isfinite(x_plus)) else math.nan
        diag = StepDiagnostics(duration=0.0, length=length, peak_torque=np.zeros(4), max_friction_ratio=0.0,
                               min_normal_force=math.inf, impulse_ratio=ratio, liftoff_velocity=lift,
                               scuff_depth=0.0)
        return StepRecord(index=k, controller=cid, slope_deg=ground.slope_deg, x_pre=None, failure="no_liftoff",
                          x_end=x_plus, t_end=t, foot=foot, diagnostics=diag)


def _swing_foot(K, x):
    """Swing foot (x, z) relative to the stance foot at state x (m)."""
    p = kn.points(K, x[:5])
    return float(p[5, 0]), float(p[5, 1])
