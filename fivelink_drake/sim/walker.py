"""`Walker`: the reference Drake diagram of the walker and its step-to-step map.

Diagram: `FiveLinkHybrid` (swing-phase state, witness-function events, impact and relabeling)
⇄ `SlidingModeController` (eqs. 4–10); optionally the floating MultibodyPlant's geometry in a
SceneGraph drawn by Drake's `MeshcatVisualizer` (`visualize=True`).

* ``walker.step(x_pre, controller, slope_deg)``: the Poincaré map of Section IV — impact at the
  pre-impact state x_pre, one swing phase on a ramp of the given slope through the new stance
  foot, stopped at the next touchdown: a `StepRecord` with the next pre-impact state or a
  failure cause, and the step's diagnostics.
* ``walker.walk(x0, steps, controller_or_policy, terrain, seed)``: many steps in one
  ``Simulator.AdvanceTo``; a `WalkLog`. The policy may be a `sim.policy.Chooser` (the analysis
  policies are), choosing each step's controller from the state and the step's slope.

Per-step diagnostics are sampled after every integrator step (peak |u| per joint in N m, the
largest |Ft/Fn| and the smallest Fn in N of the ground reaction at the stance foot, the deepest
penetration of the swing foot below the ground before touchdown is armed, in m) or computed at
the impact that starts the step (|Ft/Fn| of the impulse, lift-off velocity of the trailing foot
along the ground normal in m/s).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.systems.analysis import Simulator, ApplySimulatorConfig, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, EventStatus

from ..checks import check_accuracy, is_real
from ..control.params import CONTROLLERS
from ..control.smc import SlidingModeController
from ..model.dynamics import SwingDynamics
from ..model.impact import ImpactModel
from ..model.terrain import Level, Terrain, check_slope, ramp
from .hybrid import FiveLinkHybrid, ImpactEvent, Mode
from .log import StepDiagnostics, StepRecord, WalkLog, check_state
from .policy import make_policy


@dataclasses.dataclass(frozen=True)
class WalkerOptions:
    """Integration and feasibility options.

    integrator: a Drake integration scheme (`pydrake.systems.analysis.GetIntegrationSchemes`).
    accuracy: error-controlled integrator's accuracy (also sets witness isolation), within
    `checks.ACCURACY_RANGE` (finer takes hours per step, coarser is not a simulation).
    max_step_size: the integrator's largest step (s, > 0); max_step_time: a step longer than
    this (s, > 0) is the ``timeout`` failure.
    friction_limit: µ; when set, |Ft/Fn| > µ during the swing or at the impact is a failure
    (``slip``, ``impact_slip``).
    check_liftoff: when set, unilateral contact is enforced: a trailing foot that does not
    leave the ground after impact fails (``no_liftoff``), and so does a stance foot that would
    need a pulling normal force during the swing (``stance_liftoff``; also with friction_limit).
    """

    integrator: str = "runge_kutta3"
    accuracy: float = 1e-4
    max_step_size: float = 1e-2
    max_step_time: float = 3.0
    friction_limit: float | None = None
    check_liftoff: bool = False
    record_trajectory: bool = False

    def __post_init__(self):
        from pydrake.systems.analysis import GetIntegrationSchemes
        schemes = GetIntegrationSchemes()
        if self.integrator not in schemes:
            raise ValueError(f"integrator {self.integrator!r} is not a Drake scheme: choose one of {schemes}")
        check_accuracy(self.accuracy)
        for name in ("max_step_size", "max_step_time"):
            value = getattr(self, name)
            if not is_real(value) or value <= 0:
                raise ValueError(f"{name} must be a positive number of seconds, got {value!r}")
        if self.friction_limit is not None and (not is_real(self.friction_limit) or self.friction_limit <= 0):
            raise ValueError(f"friction_limit must be a positive number (Table I: 0.7) or None, "
                             f"got {self.friction_limit!r}")


class Walker:
    def __init__(self, controllers=None, options: WalkerOptions | None = None, meshcat=None):
        self.controllers = dict(CONTROLLERS if controllers is None else controllers)
        self.options = options or WalkerOptions()
        self.dynamics = SwingDynamics()
        self.impact = ImpactModel(self.dynamics)
        self._terrain, self._policy = Level(), make_policy(1, self.controllers)
        self._events: list[ImpactEvent] = []
        self._progress = None
        builder = DiagramBuilder()
        self.hybrid = builder.AddSystem(FiveLinkHybrid(
            _Delegate(self, "_terrain"), lambda *a: self._policy(*a), self.dynamics, self.impact,
            self.options.max_step_time, self._on_event, self._impact_failure))
        self.controller = builder.AddSystem(SlidingModeController(self.controllers, SwingDynamics()))
        builder.Connect(self.hybrid.GetOutputPort("state"), self.controller.state_port)
        builder.Connect(self.hybrid.GetOutputPort("mode"), self.controller.mode_port)
        builder.Connect(self.controller.GetOutputPort("torque"), self.hybrid.torque_port)
        self.meshcat, self.visualizer = meshcat, None
        if meshcat is not None:
            from .playback import add_visualization
            self.visualizer = add_visualization(builder, self.hybrid, meshcat)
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
        self._check_controller(controller)
        check_slope(slope_deg)
        log = self._run(x_pre, 1, make_policy(controller, self.controllers), _SingleRamp(slope_deg))
        return log.records[0]

    def walk(self, x0, steps: int, controller=1, terrain: Terrain | None = None, seed: int = 0,
             progress=None) -> WalkLog:
        """Walk up to `steps` steps from pre-impact x0.

        controller: an id (1, 2), ``"random"`` (uniform each step, seeded), a policy
        ``f(x_pre, ground, step) -> id``, or a `sim.policy.Chooser` such as the analysis
        policies (`analysis.policies`: Fixed, Random, SimpleSwitching, Optimal), called with
        ``chooser_rng(seed, step)``, the state and the step's slope. terrain: a `Terrain` (default level).
        progress: optional callable, called with each touchdown's `ImpactEvent`.
        """
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise ValueError(f"steps must be a positive integer, got {steps!r}")
        policy = make_policy(controller, self.controllers, seed)
        return self._run(x0, int(steps), policy, terrain if terrain is not None else Level(), progress)

    # --- internals ------------------------------------------------------------------------------------
    def _on_event(self, event: ImpactEvent):
        self._events.append(event)
        if self._progress is not None:
            self._progress(event)

    def _check_controller(self, cid):
        if isinstance(cid, bool) or cid not in self.controllers:
            raise ValueError(f"unknown controller {cid!r}: choose one of {sorted(self.controllers)}")

    def _impact_failure(self, result, ground, foot_world) -> str | None:
        """Failure cause of an impact under the feasibility options, or None."""
        o = self.options
        t, n = ground.frame(foot_world[0])
        ratio = _ratio(result.impulse, t, n)
        if o.friction_limit is not None and ratio > o.friction_limit:
            return "impact_slip"
        if o.check_liftoff and float(result.trailing_foot_velocity @ n) <= 0:
            return "no_liftoff"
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
        scuff = None if m.armed else -m.clearance(self.hybrid.points(x[:5])["swing_foot"])
        self._acc.setdefault(m.step, _Accumulator()).add(u, ft, fn, scuff)
        if self.options.record_trajectory:
            self._log.add_sample(root_context.get_time(), x, m, u)
        o = self.options
        if (o.friction_limit is not None or o.check_liftoff) and not m.done:
            cause = "stance_liftoff" if fn <= 0 else (
                "slip" if o.friction_limit is not None and abs(ft) > o.friction_limit * fn else None)
            if cause:
                self._fail_now(cause)
                return EventStatus.ReachedTermination(self.hybrid, cause)
        return EventStatus.Succeeded()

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
                               liftoff_velocity=liftoff, scuff_depth=max(acc.scuff, 0.0))
        return StepRecord(index=mode.step, controller=mode.controller, slope_deg=mode.ground.slope_deg,
                          x_pre=None if failure else np.asarray(x_end), failure=failure,
                          x_end=np.asarray(x_end), t_end=t_end, foot=mode.foot, diagnostics=diag)


def _ratio(F, t, n) -> float:
    fn = float(np.dot(F, n))
    return abs(float(np.dot(F, t))) / fn if fn > 0 else math.inf


class _Accumulator:
    def __init__(self):
        self.peak = np.zeros(4)
        self.max_ratio, self.min_fn, self.scuff = 0.0, math.inf, 0.0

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
