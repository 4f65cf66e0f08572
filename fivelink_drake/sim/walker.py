"""`Walker`: the reference Drake diagram of the walker and its step-to-step map.

Diagram: `FiveLinkHybrid` (swing-phase state, witness-function events, impact and relabeling)
⇄ `SlidingModeController` (eqs. 4–10); optionally the floating MultibodyPlant's geometry in a
SceneGraph drawn by Drake's `MeshcatVisualizer` (`visualize=True`).

* ``walker.step(x_pre, controller, slope_deg)``: the Poincaré map of Section IV — impact at the
  pre-impact state x_pre, one swing phase on a ramp of the given slope through the new stance
  foot, stopped at the next touchdown: a `StepRecord` with the next pre-impact state or a
  failure cause, and the step's diagnostics.
* ``walker.walk(x0, steps, controller_or_policy, terrain, seed)``: many steps in one
  ``Simulator.AdvanceTo``; a `WalkLog`. The policy may be a `policy.Chooser` (the analysis
  policies are), choosing each step's controller from the state and the step's slope.

``Walker(model=spec)`` runs a model file (`model.spec.ModelSpec`, e.g. ``load_model("literal")``)
instead of models/rabbit.urdf: the pinned plant of the swing phase and the controller
(`model.dynamics.SwingDynamics`), the floating plant of the impact (`model.impact.ImpactModel`)
and of the playback come from its URDF and gravity, the controllers default to its Tables
II/III (`control.params.controllers_from_model`), and its failure set becomes feasibility
options (`options_for_model`).

Per-step diagnostics are sampled after every integrator step (peak |u| per joint in N m, the
largest |Ft/Fn| and the smallest Fn in N of the ground reaction at the stance foot, the deepest
penetration of the swing foot below the ground before touchdown is armed, in m) or computed at
the impact that starts the step (|Ft/Fn| of the impulse, lift-off velocity of the trailing foot
along the ground normal in m/s). The cost of transport ∫Σ|u_i q̇_i| dt / (m g length) (u_i on the
actuated relative joints q1..q4; m the total mass) is the trapezoid rule on those samples, the
step's post-impact state its first (`fast.step` accumulates the same integral on its own samples).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.systems.analysis import Simulator, ApplySimulatorConfig, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, EventStatus

from ..errors import UserError
from ..checks import check_accuracy, is_real
from ..control.sets import as_params, controller_id
from ..control.smc import SlidingModeController
from ..model.dynamics import SwingDynamics
from ..model.impact import ImpactModel
from ..model.spec import MAX_STEP_TIME_S, load_model
from ..model.terrain import Level, Terrain, check_slope, ramp
from .hybrid import FiveLinkHybrid, ImpactEvent, Mode
from ..records import StepDiagnostics, StepRecord, WalkLog, check_state
from ..policy import make_policy


@dataclasses.dataclass(frozen=True)
class WalkerOptions:
    """Integration and feasibility options.

    integrator: a Drake integration scheme (`pydrake.systems.analysis.GetIntegrationSchemes`).
    accuracy: error-controlled integrator's accuracy (also sets witness isolation), within
    `checks.ACCURACY_RANGE` (finer takes hours per step, coarser is not a simulation).
    max_step_size: the integrator's largest step (s, > 0); max_step_time: a step longer than
    this (s, > 0) is the ``timeout`` failure.
    friction_limit: µ; when set, a stance foot needing |Ft/Fn| > µ during the swing fails
    (``slip``; Fn ≤ 0 counts as |Ft/Fn| = ∞), and so does an impact impulse with |Ft/Fn| > µ
    (``impact_slip``) unless impact_friction_limit is set.
    impact_friction_limit: µ for the impact impulse alone (> 0; ``math.inf``: no impact check;
    None: friction_limit's).
    scuff_tolerance: when set (m, ≥ 0), the swing foot deeper than this below the ground before
    touchdown is armed fails (``scuff``; the diagnostics' scuff_depth).
    check_liftoff: when set, unilateral contact is enforced: a trailing foot that does not
    leave the ground after impact fails (``no_liftoff``), and so does a stance foot that would
    need a pulling normal force during the swing (``stance_liftoff``, named so before ``slip``).

    The swing-phase checks run after every integrator step and end the walk at the first
    failing sample; the impact checks run at the impact that starts a step (``no_liftoff``
    before ``impact_slip``). The thresholds, strict inequalities and names are those of the
    compiled pipeline (`fast.failures.apply_failure_set`); see `options_for_model`.
    """

    integrator: str = "runge_kutta3"
    accuracy: float = 1e-4
    max_step_size: float = 1e-2
    max_step_time: float = MAX_STEP_TIME_S
    friction_limit: float | None = None
    check_liftoff: bool = False
    record_trajectory: bool = False
    impact_friction_limit: float | None = None
    scuff_tolerance: float | None = None

    def __post_init__(self):
        from pydrake.systems.analysis import GetIntegrationSchemes
        schemes = GetIntegrationSchemes()
        if self.integrator not in schemes:
            raise UserError(f"integrator {self.integrator!r} is not a Drake scheme: choose one of {schemes}")
        check_accuracy(self.accuracy)
        for name in ("max_step_size", "max_step_time"):
            value = getattr(self, name)
            if not is_real(value) or value <= 0:
                raise UserError(f"{name} must be a positive number of seconds, got {value!r}")
        if self.friction_limit is not None and (not is_real(self.friction_limit) or self.friction_limit <= 0):
            raise UserError(f"friction_limit must be a positive number (Table I: 0.7) or None, "
                             f"got {self.friction_limit!r}")
        if self.impact_friction_limit is not None and (not _real_or_inf(self.impact_friction_limit)
                                                       or self.impact_friction_limit <= 0):
            raise UserError(f"impact_friction_limit must be a positive number (Table I: 0.7), inf (no impact "
                             f"check) or None (friction_limit's), got {self.impact_friction_limit!r}")
        if self.scuff_tolerance is not None and (not is_real(self.scuff_tolerance) or self.scuff_tolerance < 0):
            raise UserError(f"scuff_tolerance must be a number of metres >= 0 or None, got {self.scuff_tolerance!r}")

    @property
    def impact_limit(self) -> float | None:
        """µ of the impact check (None: none)."""
        return self.friction_limit if self.impact_friction_limit is None else self.impact_friction_limit


def _real_or_inf(v) -> bool:
    return is_real(v) or (isinstance(v, (int, float, np.floating)) and not isinstance(v, bool) and v == math.inf)


def options_for_model(options: WalkerOptions | None, model) -> WalkerOptions:
    """`options` (default `WalkerOptions()`) with the failure set of `model` (a
    `model.spec.ModelSpec`'s ``failures``, µs of its Table I) in the feasibility fields the
    caller left at their defaults (a field set to anything else is the caller's and wins):

    friction → friction_limit = µs; impact_friction → the impact's µ = µs (impact_friction
    alone: impact_friction_limit = µs; friction alone: impact_friction_limit = inf); scuff →
    scuff_tolerance = scuff_tolerance_m; liftoff → check_liftoff; timeout_s → max_step_time.
    The Drake walker then names the failures as `fast.failures.apply_failure_set` does for the
    compiled map (``slip``, ``impact_slip``, ``scuff``, ``timeout``, ``stance_liftoff``,
    ``no_liftoff``), at the same thresholds.
    """
    base = options if options is not None else WalkerOptions()
    f, mu = model.failures, float(model.mu_s)
    implied = {"friction_limit": mu if f.friction else None,
               "impact_friction_limit": None if f.impact_friction == f.friction else (mu if f.impact_friction else math.inf),
               "scuff_tolerance": float(f.scuff_tolerance_m) if f.scuff else None,
               "check_liftoff": bool(f.liftoff),
               "max_step_time": float(f.timeout_s)}
    default = WalkerOptions()
    changes = {k: v for k, v in implied.items()
               if getattr(base, k) == getattr(default, k) and v != getattr(default, k)}
    return dataclasses.replace(base, **changes) if changes else base


class Walker:
    """The Drake diagram (module docstring).

    controllers: a `ControllerSet` or {id: ControllerParams} (default: the model's own,
    `control.sets.as_params`);
    options: `WalkerOptions`; meshcat: a `Meshcat` to draw into (playback); model: a model
    file's name, path or `model.spec.ModelSpec` (default: the literal model,
    models/literal.toml), its failure set merged into options by `options_for_model`.
    """

    def __init__(self, controllers=None, options: WalkerOptions | None = None, meshcat=None, model=None):
        self.model = model = load_model(model)
        self.controllers = as_params(controllers, model)
        self.options = options_for_model(options, model)
        self.dynamics = SwingDynamics(model=model)
        self.impact = ImpactModel(self.dynamics, model=model)
        self._terrain, self._policy = Level(), make_policy(1, self.controllers)
        self._events: list[ImpactEvent] = []
        self._progress = None
        builder = DiagramBuilder()
        self.hybrid = builder.AddSystem(FiveLinkHybrid(
            _Delegate(self, "_terrain"), lambda *a: self._policy(*a), self.dynamics, self.impact,
            self.options.max_step_time, self._on_event, self._impact_failure, controllers=self.controllers))
        self.controller = builder.AddSystem(SlidingModeController(
            self.controllers, SwingDynamics(model=model)))
        builder.Connect(self.hybrid.GetOutputPort("state"), self.controller.state_port)
        builder.Connect(self.hybrid.GetOutputPort("mode"), self.controller.mode_port)
        builder.Connect(self.controller.GetOutputPort("torque"), self.hybrid.torque_port)
        self.meshcat, self.visualizer = meshcat, None
        if meshcat is not None:
            from .playback import add_visualization
            self.visualizer = add_visualization(builder, self.hybrid, meshcat, model=model)
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        ApplySimulatorConfig(SimulatorConfig(
            integration_scheme=self.options.integrator, accuracy=self.options.accuracy,
            max_step_size=self.options.max_step_size, use_error_control=True,
            target_realtime_rate=0.0, publish_every_time_step=False), self.simulator)
        self.simulator.set_monitor(self._monitor)
        self.context = self.simulator.get_mutable_context()
        self.context.SetAccuracy(self.options.accuracy)
        self.hybrid_context = self.hybrid.GetMyMutableContextFromRoot(self.context)
        self.controller_context = self.controller.GetMyContextFromRoot(self.context)

    # --- public API ---------------------------------------------------------------------------------
    def step(self, x_pre, controller: int, slope_deg: float) -> StepRecord:
        """One step of the Poincaré map from pre-impact x_pre on a ramp of slope_deg."""
        controller = self._check_controller(controller)
        check_slope(slope_deg)
        log = self._run(x_pre, 1, make_policy(controller, self.controllers), _SingleRamp(slope_deg))
        return log.records[0]

    def walk(self, x0, steps: int, controller=1, terrain: Terrain | None = None, seed: int = 0,
             progress=None) -> WalkLog:
        """Walk up to `steps` steps from pre-impact x0.

        controller: an id (1, 2), ``"random"`` (uniform each step, seeded), a policy
        ``f(x_pre, ground, step) -> id``, or a `policy.Chooser` such as the analysis
        policies (`analysis.questions.policies`: Fixed, Random, SimpleSwitching, Optimal), called with
        ``chooser_rng(seed, step)``, the state and the step's slope. terrain: a `Terrain` (default level).
        progress: optional callable, called with each touchdown's `ImpactEvent`.
        """
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise UserError(f"steps must be a positive integer, got {steps!r}")
        policy = make_policy(controller, self.controllers, seed)
        return self._run(x0, int(steps), policy, terrain if terrain is not None else Level(), progress)

    # --- internals ------------------------------------------------------------------------------------
    def _on_event(self, event: ImpactEvent):
        self._events.append(event)
        if self._progress is not None:
            self._progress(event)

    def _check_controller(self, cid) -> int:
        return controller_id(cid, self.controllers)  # an id, "2" or a name (e.g. "c2")

    def _impact_failure(self, result, ground, foot_world) -> str | None:
        """Failure cause of an impact under the feasibility options, or None: ``no_liftoff``
        (trailing foot's velocity along the ground normal ≤ 0 m/s), then ``impact_slip``
        (impulse |Ft/Fn| > µ, Fn ≤ 0 as ∞) — the compiled pipeline's precedence."""
        o = self.options
        t, n = ground.frame(foot_world[0])
        if o.check_liftoff and not float(result.trailing_foot_velocity @ n) > 0:
            return "no_liftoff"
        mu = o.impact_limit
        if mu is not None and _ratio(result.impulse, t, n) > mu:
            return "impact_slip"
        return None

    def _swing_failure(self, ft, fn, scuff) -> str | None:
        """Failure cause of one swing-phase sample (ground reaction ft, fn in N along the ground's
        tangent and normal; scuff: depth of the swing foot below the ground in m before arming,
        else None) under the feasibility options, or None. At one sample ``stance_liftoff`` comes
        before ``slip`` before ``scuff``, as in `fast.failures.apply_failure_set`."""
        o = self.options
        if fn <= 0 and (o.check_liftoff or o.friction_limit is not None):
            return "stance_liftoff" if o.check_liftoff else "slip"  # |Ft/Fn| = ∞ without lift-off checks
        if o.friction_limit is not None and abs(ft) > o.friction_limit * fn:
            return "slip"
        if o.scuff_tolerance is not None and scuff is not None and not scuff <= o.scuff_tolerance:
            return "scuff"
        return None

    def _run(self, x0, steps, policy, terrain, progress=None) -> WalkLog:
        x0 = check_state(x0)
        self._terrain, self._policy, self._progress = terrain, policy, progress
        self._events.clear()
        self._log = WalkLog(record_trajectory=self.options.record_trajectory)
        self._acc = {}
        foot_rel = np.asarray(self.dynamics.points(x0[:5])["swing_foot"])
        prior = Mode(step=-1, foot=(-foot_rel[0], -foot_rel[1]), steps_left=steps + 1,
                     stance_leg="b")
        self.context.SetTime(0.0)
        x_plus, mode, self._first_impact = self.hybrid.next_step(x0, prior, 0.0)
        self.hybrid.set_initial(self.hybrid_context, x_plus, mode)
        if self.visualizer is not None:
            self.meshcat.DeleteRecording()
            self.visualizer.StartRecording()
        if not mode.done:
            self._advance()
        self._finish()
        if self.visualizer is not None:
            from .playback import draw_walk_ground
            self.visualizer.StopRecording()
            draw_walk_ground(self.meshcat, self._log, terrain)
            self.visualizer.PublishRecording()
        return self._log

    def _advance(self):
        self.simulator.Initialize()
        if self.hybrid.mode(self.hybrid_context).done:
            return  # the monitor's first sample (the post-impact state) already failed a check
        horizon = (self.hybrid.mode(self.hybrid_context).steps_left + 1) * self.options.max_step_time
        try:
            self.simulator.AdvanceTo(horizon)
        except (RuntimeError, np.linalg.LinAlgError) as err:
            self._fail_now(f"integrator_error: {str(err).splitlines()[0][:120]}")

    def _fail_now(self, cause):
        m = self.hybrid.mode(self.hybrid_context)
        self.hybrid_context.get_mutable_abstract_state(self.hybrid.mode_index).set_value(
            dataclasses.replace(m, failure=cause, done=True))

    def _monitor(self, root_context):
        ctx = self.hybrid_context
        m, x = self.hybrid.mode(ctx), self.hybrid.x(ctx)
        if not np.all(np.isfinite(x)):
            self._fail_now("non_finite")
            return EventStatus.ReachedTermination(self.hybrid, "non-finite state")
        u = self.controller.GetOutputPort("torque").Eval(self.controller_context)
        qdd = self.dynamics.accelerations(x[:5], x[5:], u)
        F = self.dynamics.ground_reaction(x[:5], x[5:], qdd)
        t, n = m.ground.frame(m.foot[0])
        ft, fn = float(F @ t), float(F @ n)
        scuff = None if m.armed else -m.trailing_clearance(self.hybrid.points(x[:5])["swing_foot"])
        t = root_context.get_time()
        if m.step not in self._acc:
            self._acc[m.step] = _Accumulator()
            if t > m.t_start:  # the step's first sample is its post-impact state
                self._acc[m.step].add_power(m.t_start, self._post_impact_power(m))
        self._acc[m.step].add(u, ft, fn, scuff)
        self._acc[m.step].add_power(t, _power(u, x))
        if self.options.record_trajectory:
            self._log.add_sample(root_context.get_time(), x, m, u)
        o = self.options
        if (o.friction_limit is not None or o.check_liftoff or o.scuff_tolerance is not None) and not m.done:
            cause = self._swing_failure(ft, fn, scuff)
            if cause:
                self._fail_now(cause)
                return EventStatus.ReachedTermination(self.hybrid, cause)
        return EventStatus.Succeeded()

    def _post_impact_power(self, m) -> float:
        impact = self._first_impact if m.step == 0 else next(
            (ev.impact for ev in reversed(self._events) if ev.step == m.step - 1), None)
        if impact is None or not np.all(np.isfinite(impact.x_plus)):
            return math.nan
        return _power(self.controller.torque(impact.x_plus, m.controller, m.phase), impact.x_plus)

    def _finish(self):
        """Turn touchdown events, accumulators and the final mode into step records."""
        impacts = {0: self._first_impact}
        for ev in self._events:
            impacts[ev.step + 1] = ev.impact
        for ev in self._events:
            self._log.records.append(self._record(ev.mode, impacts.get(ev.mode.step), ev.x_minus, ev.time, None))
        final = self.hybrid.mode(self.hybrid_context)
        if final.failure:
            x = self.hybrid.x(self.hybrid_context)
            self._log.records.append(self._record(final, impacts.get(final.step), x, self.context.get_time(),
                                                  final.failure))
            self._log.failure = final.failure

    def _record(self, mode, impact, x_end, t_end, failure) -> StepRecord:
        acc = self._acc.get(mode.step, _Accumulator())
        tan, n = mode.ground.frame(mode.foot[0])
        impulse_ratio = _ratio(impact.impulse, tan, n) if impact is not None else math.nan
        liftoff = float(impact.trailing_foot_velocity @ n) if impact is not None else math.nan
        length = float(self.dynamics.points(x_end[:5])["swing_foot"][0])
        diag = StepDiagnostics(duration=t_end - mode.t_start, length=length,
                               peak_torque=acc.peak.copy(), max_friction_ratio=acc.max_ratio,
                               min_normal_force=acc.min_fn, impulse_ratio=impulse_ratio,
                               liftoff_velocity=liftoff, scuff_depth=max(acc.scuff, 0.0),
                               cost_of_transport=(acc.work / (self.dynamics.total_mass * self.dynamics.g * length)
                                                  if length > 0 else math.nan))
        return StepRecord(index=mode.step, controller=mode.controller, slope_deg=mode.ground.slope_deg,
                          x_pre=None if failure else np.asarray(x_end), failure=failure,
                          x_end=np.asarray(x_end), t_end=t_end, foot=mode.foot, diagnostics=diag)


def _power(u, x) -> float:
    """Σ|u_i q̇_i| (W): the actuators' absolute power, u on the relative joints q1..q4."""
    return float(np.abs(np.asarray(u) * np.asarray(x)[5:9]).sum())


def _ratio(F, t, n) -> float:
    fn = float(np.dot(F, n))
    return abs(float(np.dot(F, t))) / fn if fn > 0 else math.inf


class _Accumulator:
    def __init__(self):
        self.peak = np.zeros(4)
        self.max_ratio, self.min_fn, self.scuff = 0.0, math.inf, 0.0
        self.work, self._t, self._p = 0.0, None, 0.0  # J, by the trapezoid rule; the last sample

    def add_power(self, t, p):
        if self._t is not None and t > self._t:
            self.work += 0.5 * (p + self._p) * (t - self._t)
        self._t, self._p = t, p

    def add(self, u, ft, fn, scuff):
        self.peak = np.maximum(self.peak, np.abs(u))
        self.max_ratio = max(self.max_ratio, abs(ft) / fn if fn > 0 else math.inf)
        self.min_fn = min(self.min_fn, fn)
        if scuff is not None:
            self.scuff = max(self.scuff, scuff)


class _SingleRamp(Terrain):
    """The step map's ground: a ramp of one slope through the stance foot."""

    def __init__(self, slope_deg):
        self.slope_deg = slope_deg

    def ground_for_step(self, step, stance_foot):
        return ramp(self.slope_deg, stance_foot)


class _Delegate(Terrain):
    """Forwards to the walker's current terrain (the diagram is built once, terrains vary)."""

    def __init__(self, owner, attr):
        self.owner, self.attr = owner, attr

    def ground_for_step(self, step, stance_foot):
        return getattr(self.owner, self.attr).ground_for_step(step, stance_foot)
