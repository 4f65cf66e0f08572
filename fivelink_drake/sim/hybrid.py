"""The walker's hybrid dynamics as one Drake `LeafSystem` that owns the swing-phase state.

Continuous state: x = [q; q̇] (10, paper coordinates, rad and rad/s, stance foot at the
origin of the step's frame). Derivatives: ``q̈ = D⁻¹ (B u - C q̇ - G)`` (eq. 2) from the pinned
MultibodyPlant. Abstract state: the `Mode` — step index, stance foot in the world, which
physical leg is in stance, the step's `Ground`, active controller, q4 reference phase (eq. 10),
whether touchdown is armed, and a failure cause once one happens.

Ports: input ``torque`` (4, N m); outputs ``state`` (10), ``mode`` ([controller, phase]),
``floating_positions`` (7, the floating plant's positions, for SceneGraph/meshcat).

Witness functions (each guarded by the mode, so an inactive guard is a constant 1):
  * ``arm``: swing foot passes the stance foot (x_sw - x_st: - → +); touchdown is armed only
    afterwards, so controller 1's early scuff below the ground is not an impact;
  * ``phase``: q2 - q1 (- → +) switches q4_ref1 → q4_ref2 (eq. 10), once per step; for a
    controller whose q4_switch is "swing_foot_passes" this witness is inactive and the switch
    is made by ``arm`` instead (the swing foot passing the stance foot). A step starts in
    phase 1 when its controller's rule already holds after the impact (`control.law.phase_of`).
    The rules are read from ``controllers`` ({id: ControllerParams}, required: the diagram's
    controller set);
  * ``touchdown``: swing-foot height over the ground (+ → -): records the pre-impact state, then
    either terminates (step target reached) or applies the impact and relabeling (eq. 3), moves
    the stance foot to the impact point, takes the next step's ground and asks the policy for
    the next controller;
  * failures (+ → -, terminate with a named cause): ``stance_knee``, ``swing_knee``, ``hip``,
    ``torso_top`` touching the ground; ``timeout``: a step longer than ``max_step_time`` (s).
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (BasicVector, EventStatus, LeafSystem, UnrestrictedUpdateEvent,
                                       WitnessFunctionDirection)

from ..control.law import phase_of
from ..model.coordinates import floating_positions
from ..model.dynamics import SwingDynamics
from ..model.impact import ImpactModel, ImpactResult
from ..model.spec import MAX_STEP_TIME_S
from ..model.terrain import Ground, Terrain

FAILURE_POINTS = ("stance_knee", "swing_knee", "hip", "torso_top")


@dataclasses.dataclass(frozen=True)
class Mode:
    step: int = 0
    t_start: float = 0.0
    foot: tuple = (0.0, 0.0)  # stance foot in the world (m)
    stance_leg: str = "a"
    ground: Ground = Ground(lambda x: 0.0, lambda x: 0.0)
    controller: int = 1
    phase: int = 0
    armed: bool = False
    tilt: float = 0.0  # tan_s - tan_p: this step's ground to the trailing foot's (`trailing_clearance`)
    failure: str | None = None
    done: bool = False
    steps_left: int = 1

    def local(self, p) -> tuple[float, float]:
        """World (x, z) of a point given relative to the stance foot."""
        return self.foot[0] + p[0], self.foot[1] + p[1]

    def clearance(self, p) -> float:
        """Height (m) of a point (relative to the stance foot) over this step's ground."""
        x, z = self.local(p)
        return z - self.ground.height(x)

    def trailing_clearance(self, p) -> float:
        """Height (m) of a point (relative to the stance foot) over the ground behind the stance
        foot, where the swing foot is until touchdown is armed (the scuff diagnostic's ground,
        `fast.guards.trailing_ground`): this step's ground tilted about the stance foot by `tilt`
        so that it passes through the trailing foot (the previous ramp on per-step ramps)."""
        return self.clearance(p) + self.tilt * p[0]


@dataclasses.dataclass
class ImpactEvent:
    """What a touchdown produced: the pre-impact state ending step `step`, and the impact."""

    step: int
    time: float
    x_minus: np.ndarray
    mode: Mode
    impact: ImpactResult | None = None


Policy = Callable[[np.ndarray, Ground, int], int]


class FiveLinkHybrid(LeafSystem):
    def __init__(self, terrain: Terrain, policy: Policy, dynamics: SwingDynamics | None = None,
                 impact: ImpactModel | None = None, max_step_time: float = MAX_STEP_TIME_S,
                 on_event: Callable[[ImpactEvent], None] | None = None,
                 impact_check: Callable[[ImpactResult, Ground, tuple], str | None] | None = None,
                 *, controllers):
        super().__init__()
        self.controllers = dict(controllers)  # {id: ControllerParams}: its q4-switch rules
        self.dynamics = dynamics if dynamics is not None else SwingDynamics()
        self.impact = impact if impact is not None else ImpactModel(self.dynamics)
        self.terrain, self.policy, self.max_step_time = terrain, policy, float(max_step_time)
        self.on_event = on_event or (lambda event: None)
        self.impact_check = impact_check or (lambda result, ground, foot: None)
        self.DeclareContinuousState(5, 5, 0)
        self.mode_index = self.DeclareAbstractState(AbstractValue.Make(Mode()))
        self.torque_port = self.DeclareVectorInputPort("torque", 4)
        deps = {self.xc_ticket(), self.abstract_state_ticket(self.mode_index)}
        self.DeclareVectorOutputPort("state", BasicVector(10), self._calc_state, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("mode", BasicVector(2), self._calc_mode, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("floating_positions", BasicVector(self.impact.plant.num_positions()),
                                     self._calc_floating, prerequisites_of_calc=deps)
        self._points_cache = (None, None)
        P, N = WitnessFunctionDirection.kPositiveThenNonPositive, WitnessFunctionDirection.kNegativeThenNonNegative
        self.witnesses = [
            self.MakeWitnessFunction("arm", N, self._w_arm, UnrestrictedUpdateEvent(self._on_arm)),
            self.MakeWitnessFunction("phase", N, self._w_phase, UnrestrictedUpdateEvent(self._on_phase)),
            self.MakeWitnessFunction("touchdown", P, self._w_touchdown, UnrestrictedUpdateEvent(self._on_touchdown)),
            self.MakeWitnessFunction("timeout", N, self._w_timeout,
                                     UnrestrictedUpdateEvent(self._failure_handler("timeout"))),
        ] + [self.MakeWitnessFunction(name, P, self._w_point(name), UnrestrictedUpdateEvent(self._failure_handler(name)))
             for name in FAILURE_POINTS]

    # --- state access -------------------------------------------------------------------------
    def mode(self, context) -> Mode:
        return context.get_abstract_state(self.mode_index).get_value()

    @staticmethod
    def x(context) -> np.ndarray:
        return context.get_continuous_state_vector().CopyToVector()

    def points(self, q) -> dict:
        key = q.tobytes()
        if self._points_cache[0] != key:
            self._points_cache = (key, self.dynamics.points(q))
        return self._points_cache[1]

    def set_initial(self, context, x_plus, mode: Mode):
        context.SetContinuousState(np.asarray(x_plus, float))
        context.get_mutable_abstract_state(self.mode_index).set_value(mode)

    # --- dynamics and outputs -------------------------------------------------------------------
    def DoCalcTimeDerivatives(self, context, derivatives):
        x = self.x(context)
        u = self.torque_port.Eval(context)
        qdd = self.dynamics.accelerations(x[:5], x[5:], u)
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([x[5:], qdd]))

    def DoGetWitnessFunctions(self, context):
        return self.witnesses

    def _calc_state(self, context, output):
        output.SetFromVector(self.x(context))

    def _calc_mode(self, context, output):
        m = self.mode(context)
        output.SetFromVector([m.controller, m.phase])

    def _calc_floating(self, context, output):
        m, q = self.mode(context), self.x(context)[:5]
        hip = m.local(self.points(q)["hip"])
        output.SetFromVector(floating_positions(self.impact.plant, q, hip, m.stance_leg))

    # --- witnesses --------------------------------------------------------------------------------
    def _foot_dx(self, q) -> float:
        return float(self.points(q)["swing_foot"][0])

    def _w_arm(self, context):
        return 1.0 if self.mode(context).armed else self._foot_dx(self.x(context)[:5])

    def _foot_switch(self, cid) -> bool:
        """Whether controller cid latches its q4 phase when the swing foot passes (with ``arm``)."""
        params = self.controllers.get(int(cid))
        return params is not None and params.q4_switch == "swing_foot_passes"

    def _w_phase(self, context):
        x, m = self.x(context), self.mode(context)
        return 1.0 if m.phase or self._foot_switch(m.controller) else float(x[1] - x[0])

    def _w_touchdown(self, context):
        m = self.mode(context)
        return m.clearance(self.points(self.x(context)[:5])["swing_foot"]) if m.armed else 1.0

    def _w_timeout(self, context):
        return context.get_time() - self.mode(context).t_start - self.max_step_time

    def _w_point(self, name):
        return lambda context: self.mode(context).clearance(self.points(self.x(context)[:5])[name])

    # --- events -----------------------------------------------------------------------------------
    def _set_mode(self, state, mode):
        state.get_mutable_abstract_state(self.mode_index).set_value(mode)

    def _on_arm(self, context, event, state):
        m = self.mode(context)
        phase = 1 if self._foot_switch(m.controller) else m.phase  # "swing_foot_passes": latched here
        self._set_mode(state, dataclasses.replace(m, armed=True, phase=phase))

    def _on_phase(self, context, event, state):
        self._set_mode(state, dataclasses.replace(self.mode(context), phase=1))

    def _failure_handler(self, cause):
        def handler(context, event, state):
            self._set_mode(state, dataclasses.replace(self.mode(context), failure=cause, done=True))
            return EventStatus.ReachedTermination(self, f"failure: {cause}")
        return handler

    def _on_touchdown(self, context, event, state):
        m, x = self.mode(context), self.x(context)
        record = ImpactEvent(m.step, context.get_time(), x.copy(), m)
        if m.steps_left <= 1:
            self.on_event(record)
            self._set_mode(state, dataclasses.replace(m, done=True, steps_left=0))
            return EventStatus.ReachedTermination(self, "step target reached")
        x_plus, mode, record.impact = self.next_step(x, m, context.get_time())
        self.on_event(record)
        state.get_mutable_continuous_state().SetFromVector(x_plus)
        self._set_mode(state, mode)
        if mode.failure:
            return EventStatus.ReachedTermination(self, f"failure: {mode.failure}")
        return EventStatus.Succeeded()

    def next_step(self, x_minus, m: Mode, t: float):
        """Impact + relabeling at pre-impact x_minus: (x⁺, the next step's mode, ImpactResult).

        The new stance foot is the impact point; the terrain gives the next step's ground and
        the policy the next controller. A failed impact check or a non-finite x⁺ is recorded
        as the new mode's failure.
        """
        result = self.impact(x_minus)
        foot = m.local(self.points(np.asarray(x_minus[:5]))["swing_foot"])
        step = m.step + 1
        ground = self.terrain.ground_for_step(step, foot)
        controller = int(self.policy(np.asarray(x_minus), ground, step))
        q = result.x_plus[:5]
        failure = self.impact_check(result, ground, foot)
        if not np.all(np.isfinite(result.x_plus)):
            failure = "non_finite"
        phase, armed = int(q[1] >= q[0]), False
        if failure is None:
            dx = self._foot_dx(q)
            phase, armed = phase_of(q, self.controllers.get(controller), dx), dx > 0
        mode = Mode(step=step, t_start=t, foot=foot, stance_leg="b" if m.stance_leg == "a" else "a",
                    ground=ground, tilt=_tilt(m.foot, foot, ground),
                    controller=controller, phase=phase,
                    armed=bool(armed), steps_left=m.steps_left - 1,
                    failure=failure, done=failure is not None)
        return result.x_plus, mode, result


def _tilt(old_foot, new_foot, ground) -> float:
    """-c / x of the trailing foot (world old_foot) relative to the new stance foot, c its clearance
    over the new step's ground: the tilt `Mode.tilt` (0 if the foot did not move forward)."""
    x = old_foot[0] - new_foot[0]
    if not x < -1e-9:
        return 0.0
    return -(old_foot[1] - ground.height(old_foot[0])) / x
