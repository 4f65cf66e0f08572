"""`ContactWalker`: the walker on Drake's compliant contact, no impact map (``--engine contact``).

The rigid engines (`sim.walker`, `fast.walker`) pin the stance foot and resolve touchdown as an
instantaneous plastic impact with relabeling (eqs. 3, 5–9). Here nothing is pinned and nothing
is instantaneous: the same URDF (`model.urdf.add_planar_walker`: a ``PlanarJoint`` world → torso,
hip x, z in m and torso angle ψ in rad, plus the four hip and knee joints) is one discrete
`MultibodyPlant` whose point feet are spheres of radius r (``[contact] foot_radius_m``) touching
the ground with compliant point contact:

    Fn = k x (1 + d ẋ)            (Hunt–Crossley; x the penetration in m, ẋ its rate in m/s)
    |Ft| ≤ µk Fn                   (Coulomb; regularized by Drake's stiction tolerance, 1e-4 m/s)

k = ``stiffness_N_m`` (N/m), d = ``dissipation_s_m`` (s/m), µk = ``mu_k`` (default Table I's µs;
Drake's discrete solvers use the kinetic coefficient only). Both geometries of a pair carry
2k and d, so the pair's combined stiffness is k and its dissipation d.

Solver: ``discrete_contact_approximation = "similar"``, i.e. Drake's SAP solver (a convex
approximation, solved to convergence every step, stable for any stiffness, including the
near-rigid regime) with the Hunt–Crossley dissipation above — "sap" itself would replace d by a
relaxation time, and TAMSI (the other Hunt–Crossley solver, not convex) fails to converge at the
touchdown of the nominal gait for k ≥ 1e6 N/m at h = 1 or 2 ms. Time step h = ``time_step_s``
(default 2 ms: within 0.9 °/s of 1 ms on the nominal step; 5 ms is 2.5× faster but off by
10 °/s at k = 1e7 N/m): the controller's torques are held over each period.

Ground: one rigid box per step's ramp (the other engines' per-step ground: the ramp of the
step's slope through the stance foot, `model.terrain`), its top face r below the ramp line so a
touching sphere's centre — the point foot — lies on the ramp. Two boxes live on two ground
bodies with locked planar joints: the current step's box starts a few cm behind its stance
foot and runs 20 m ahead; at touchdown the previous box is slid along itself to end a few cm
past the new stance foot, and the other body takes the next step's ramp.

Roles and steps: the stance and swing roles (`sim.contact_roles.StanceRoles`) swap when the
swing foot's contact force first rises after the swing foot has passed the stance foot (the
rigid engines' touchdown arming). That touchdown ends the step; the step's pre-impact state is
the last sample before the force rose, advanced to the crossing of the ramp line (positions
extrapolated with the sample's rates), in the paper's coordinates with the ending step's
labels, exactly as the rigid engines report x_pre; the new stance foot (the next ramp's anchor)
is the swing foot's point at that crossing. The walk's first step starts at x0 with the roles
swapped at t = 0 (the impact at x0), the trailing foot on a ramp through both feet. The
controller is `control.smc.SlidingModeController` unchanged (its gains, references and eq. 10
switch), fed the paper state of the current roles.

Failures, checked after every plant step: ``non_finite``; a knee, the hip or the torso top below
the step's ramp (``stance_knee``, ``swing_knee``, ``hip``, ``torso_top``); ``slip``: the stance
foot's slip speed (from the plant's `ContactResults`) integrated over the step exceeds
``slip_distance_m`` (default 1 cm); ``timeout``: a step longer than the model's timeout_s. The
rigid engines' other optional failures (impact_slip, scuff, lift-off) are physics here, not
checks.

Diagnostics per step (`sim.log.StepDiagnostics`, from the contact results): peak |u|; the
largest |Ft/Fn| and smallest Fn of the stance foot after double support ends; the cost of
transport ∫Σ|u_i q̇_i| dt / (m g length) (rectangle rule on the plant's samples); impulse_ratio =
|∫Ft| / ∫Fn of the new stance foot over double support (while the trailing foot still carries
load, at most the first 50 ms); scuff_depth: the swing foot's deepest point below the ramp before arming;
liftoff_velocity is NaN.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.geometry import (AddContactMaterial, Box, CollisionFilterDeclaration, GeometrySet,
                              ProximityProperties, Sphere)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import FixedOffsetFrame, PlanarJoint, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus

from ..errors import UserError
from ..control.law import phase_of
from ..control.sets import as_params
from ..control.smc import SlidingModeController
from ..model.coordinates import floating_positions, floating_velocities, relabel
from ..model.dynamics import SwingDynamics
from ..model.spec import ContactParams, load_model
from ..model.terrain import Level, Ramps, Terrain, check_slope, ramp
from ..model.urdf import add_planar_walker, make_floating_plant
from ..policy import make_policy
from ..records import StepDiagnostics, StepRecord, WalkLog, check_state
from .contact_roles import Roles, StanceRoles

SOLVER = "similar"  # SAP with Hunt–Crossley dissipation (module docstring)
BOX_LENGTH, BOX_DEPTH, BOX_WIDTH = 20.0, 1.0, 1.0  # m
BOX_MARGIN = 0.03  # m: how far a box reaches past its end foot
SLIDE_ONSET = 1e-3  # m: a stance foot that slid this far has started to slip (`ContactWalker.slides`)
DOUBLE_SUPPORT_MAX = 0.05  # s: double support (the trailing foot still loaded) counts as the impact this long at most
POINTS = {"stance_knee": "tip_{L}", "swing_knee": "tip_{S}", "hip": "torso", "torso_top": "torso_top"}


@dataclasses.dataclass
class ContactEvent:
    """What `ContactWalker.walk` passes to `progress` at each touchdown."""

    step: int
    time: float
    x_minus: np.ndarray


@dataclasses.dataclass
class _Step:
    """The step being walked and what it has accumulated (SI units)."""

    index: int
    stance_leg: str
    foot: tuple
    ground: object
    controller: int
    phase: int
    t_start: float
    steps_left: int
    body: int  # which ground body carries this step's ramp
    armed: bool = False
    double_support: bool = True
    peak: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(4))
    max_ratio: float = 0.0
    min_fn: float = math.inf
    impulse: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    slide: float = 0.0
    slide_onset: float = math.nan  # s after the step's start when the slide first exceeded SLIDE_ONSET
    scuff: float = 0.0
    work: float = 0.0  # J: ∫ Σ|u_i q̇_i| dt


class ContactWalker:
    """The compliant-contact walker (module docstring).

    controllers: a `ControllerSet` or {id: ControllerParams} (default: the model's own);
    model: a model file's name, path or `ModelSpec` (None: the literal model, whose Table I µs =
    0.7 is then felt); contact: `model.spec.ContactParams` overriding the model's ``[contact]``;
    meshcat: a `Meshcat` to record the walk into (playback). After a walk, ``slides`` lists per
    step (index, the stance foot's slide in m, the time in s after the step's start when it first
    exceeded `SLIDE_ONSET`, NaN if never).
    """

    def __init__(self, controllers=None, model=None, contact: ContactParams | None = None, meshcat=None):
        self.model = load_model(model)
        self.controllers = as_params(controllers, self.model)
        self.contact = contact if contact is not None else self.model.contact
        self.mu_s = float(self.model.mu_s)
        self.mu_k = self.contact.kinetic(self.mu_s)
        if not self.mu_k <= self.mu_s:
            raise UserError(f"contact mu_k = {self.mu_k} exceeds mu_s = {self.mu_s}")
        self.h = float(self.contact.time_step_s)
        self.max_step_time = float(self.model.failures.timeout_s)
        self.dynamics = SwingDynamics(model=self.model)
        p = self.model.parameters()
        self._weight = p.total_mass * p.g  # N
        self._build(meshcat)

    # --- the diagram ----------------------------------------------------------------------------
    def _build(self, meshcat):
        c = self.contact
        builder = DiagramBuilder()
        config = MultibodyPlantConfig(time_step=self.h, discrete_contact_approximation=SOLVER, contact_model="point")
        plant, scene_graph = AddMultibodyPlant(config, builder)
        add_planar_walker(plant, self.model)
        props = ProximityProperties()
        AddContactMaterial(c.dissipation_s_m, 2.0 * c.stiffness_N_m, CoulombFriction(self.mu_s, self.mu_k), props)
        self._foot_geometry = {}
        for leg in "ab":
            gid = plant.RegisterCollisionGeometry(plant.GetBodyByName(f"foot_{leg}"), RigidTransform(),
                                                  Sphere(c.foot_radius_m), f"foot_{leg}_contact", props)
            self._foot_geometry[gid] = leg
        R = RotationMatrix.MakeXRotation(np.pi / 2)  # its x-y plane is the world x-z plane
        plane = plant.AddFrame(FixedOffsetFrame("ground_plane", plant.world_frame(), RigidTransform(R, np.zeros(3))))
        ground_instance = plant.AddModelInstance("ground")
        self._ground_joints, ground_geometry = [], []
        box_pose = RigidTransform([BOX_LENGTH / 2 - BOX_MARGIN, -BOX_DEPTH / 2 - c.foot_radius_m, 0.0])
        for i in range(2):
            body = plant.AddRigidBody(f"ground_{i}", ground_instance,
                                      SpatialInertia.SolidBoxWithMass(1.0, 1.0, 1.0, 1.0))
            self._ground_joints.append(plant.AddJoint(PlanarJoint(f"ground_{i}_planar", plane, body.body_frame())))
            ground_geometry.append(plant.RegisterCollisionGeometry(
                body, box_pose, Box(BOX_LENGTH, BOX_DEPTH, BOX_WIDTH), f"ground_{i}_box", props))
        plant.Finalize()
        scene_graph.collision_filter_manager().Apply(CollisionFilterDeclaration()
                                                     .ExcludeWithin(GeometrySet(ground_geometry))
                                                     .ExcludeWithin(GeometrySet(list(self._foot_geometry))))
        self.plant = plant
        self.roles = builder.AddSystem(StanceRoles(plant, make_floating_plant(model=self.model)))
        self.controller = builder.AddSystem(SlidingModeController(self.controllers, SwingDynamics(model=self.model)))
        builder.Connect(plant.get_state_output_port(), self.roles.plant_state_port)
        builder.Connect(self.roles.GetOutputPort("state"), self.controller.state_port)
        builder.Connect(self.roles.GetOutputPort("mode"), self.controller.mode_port)
        builder.Connect(self.controller.GetOutputPort("torque"), self.roles.torque_port)
        builder.Connect(self.roles.GetOutputPort("generalized_force"), plant.get_applied_generalized_force_input_port())
        self.meshcat, self.visualizer = meshcat, None
        if meshcat is not None:
            from .playback import add_visualization
            self.visualizer = add_visualization(builder, self.roles, meshcat, model=self.model)
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.simulator.set_monitor(self._monitor)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.roles_context = self.roles.GetMyMutableContextFromRoot(self.context)
        self.torque_context = self.controller.GetMyContextFromRoot(self.context)
        self._state_port, self._torque_port = self.roles.GetOutputPort("state"), self.controller.GetOutputPort("torque")
        for joint in self._ground_joints:
            joint.Lock(self.plant_context)
        self._bodies = {leg: {name: plant.GetBodyByName(b.format(L=leg, S=_other(leg))) for name, b in
                              {**POINTS, "stance_foot": "foot_{L}", "swing_foot": "foot_{S}"}.items()}
                        for leg in "ab"}

    # --- public API -------------------------------------------------------------------------------
    def step(self, x_pre, controller: int, slope_deg: float) -> StepRecord:
        """One step from pre-impact x_pre on a ramp of slope_deg through the impacting foot."""
        self._check_controller(controller)
        check_slope(slope_deg)
        return self._run(x_pre, 1, make_policy(controller, self.controllers), Ramps([slope_deg])).records[0]

    def walk(self, x0, steps: int, controller=1, terrain: Terrain | None = None, seed: int = 0,
             progress=None) -> WalkLog:
        """Walk up to `steps` steps from pre-impact x0 (as `sim.walker.Walker.walk`; terrains whose
        grounds are ramps, and `Level`); progress is called with a `ContactEvent` per touchdown."""
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise UserError(f"steps must be a positive integer, got {steps!r}")
        policy = make_policy(controller, self.controllers, seed)
        return self._run(x0, int(steps), policy, terrain if terrain is not None else Level(), progress)

    # --- a walk ---------------------------------------------------------------------------------------
    def _check_controller(self, cid):
        if isinstance(cid, bool) or cid not in self.controllers:
            raise UserError(f"unknown controller {cid!r}: choose one of {sorted(self.controllers)}")

    def _run(self, x0, steps, policy, terrain, progress=None) -> WalkLog:
        x0 = check_state(x0)
        self._terrain, self._policy, self._progress = terrain, policy, progress
        self._log, self.slides = WalkLog(), []
        rel = np.asarray(self.dynamics.points(x0[:5])["swing_foot"], float)
        old_foot = (-rel[0], -rel[1])  # the impacting (swing) foot of x0 is at the world origin
        hip = np.add(old_foot, self.dynamics.points(x0[:5])["hip"])
        hip_v = self.dynamics.point_jacobian(x0[:5], "hip") @ x0[5:]
        self.context.SetTime(0.0)
        q = floating_positions(self.plant, x0[:5], hip, "a")
        v = floating_velocities(self.plant, x0[5:], hip_v, "a")
        self.plant.SetPositionsAndVelocities(self.plant_context, np.concatenate([q, v]))
        slope_old = math.degrees(math.atan2(-old_foot[1], -old_foot[0]))
        self._cur = _Step(index=-1, stance_leg="a", foot=old_foot, ground=ramp(slope_old, old_foot), controller=0,
                          phase=0, t_start=0.0, steps_left=steps + 1, body=1)
        self._begin_step(x0, (0.0, 0.0), 0.0)
        if self.visualizer is not None:
            self.meshcat.DeleteRecording()
            self.visualizer.StartRecording()
        self._prev, self._event = None, None
        self.simulator.Initialize()
        while self._log.failure is None and self._cur.steps_left > 0:
            self._event = None
            try:
                self.simulator.AdvanceTo(self._cur.t_start + self.max_step_time + 2 * self.h)
            except RuntimeError as err:
                self._fail(f"integrator_error: {str(err).splitlines()[0][:120]}", self._x_now())
                break
            self._handle(self._event)
        if self.visualizer is not None:
            from .playback import draw_walk_ground
            self.visualizer.StopRecording()
            draw_walk_ground(self.meshcat, self._log, terrain)
            self.visualizer.PublishRecording()
        return self._log

    def _begin_step(self, x_pre, foot, t):
        """Roles swapped at touchdown `foot` (world, m) at time t: the next step's ground, box,
        controller and phase; the finished step's box now ends at `foot`."""
        prev = self._cur
        self._place_box(prev.body, prev.ground, foot, ending=True)
        index = prev.index + 1
        ground = self._terrain.ground_for_step(index, foot)
        if not ground.is_ramp:
            if not isinstance(self._terrain, Level):
                raise UserError(f"the contact engine walks per-step ramps and level ground, not "
                                 f"{type(self._terrain).__name__}: use engine='drake'")
            ground = ramp(0.0, foot)
        cid = int(self._policy(np.asarray(x_pre), ground, index))
        leg = _other(prev.stance_leg)
        x_now = relabel(x_pre)
        dx = float(self.dynamics.points(x_now[:5])["swing_foot"][0])
        self._cur = _Step(index=index, stance_leg=leg, foot=(float(foot[0]), float(foot[1])), ground=ground,
                          controller=cid, phase=phase_of(x_now[:5], self.controllers.get(cid), dx), t_start=t,
                          steps_left=prev.steps_left - 1, body=1 - prev.body)
        self._place_box(self._cur.body, ground, foot)
        self.roles.set_roles(self.roles_context, Roles(leg, cid, self._cur.phase))

    def _place_box(self, i, ground, foot, ending=False):
        """Ground body i on `ground`'s ramp: its box starting `BOX_MARGIN` behind `foot`, or
        (ending) ending `BOX_MARGIN` past it."""
        s = math.radians(ground.slope_deg)
        z = ground.height(foot[0])
        shift = -(BOX_LENGTH - 2 * BOX_MARGIN) if ending else 0.0
        joint = self._ground_joints[i]
        joint.set_translation(self.plant_context, [foot[0] + shift * math.cos(s), z + shift * math.sin(s)])
        joint.set_rotation(self.plant_context, s)

    # --- sampling -----------------------------------------------------------------------------------
    def _x_now(self):
        return self.roles.paper_state(self.plant.GetPositionsAndVelocities(self.plant_context), self._cur.stance_leg)

    def _foot_forces(self):
        """{leg: (world x, z) contact force on that foot (N)}, {leg: slip speed (m/s)}."""
        res = self.plant.get_contact_results_output_port().Eval(self.plant_context)
        F, slip = {"a": np.zeros(2), "b": np.zeros(2)}, {"a": 0.0, "b": 0.0}
        for i in range(res.num_point_pair_contacts()):
            info = res.point_pair_contact_info(i)
            pair = info.point_pair()
            leg, sign = self._foot_geometry.get(pair.id_B), 1.0  # the force acts on body B
            if leg is None:
                leg, sign = self._foot_geometry.get(pair.id_A), -1.0
            f = info.contact_force()
            F[leg] += sign * np.array([f[0], f[2]])
            slip[leg] = max(slip[leg], info.slip_speed())
        return F, slip

    def _monitor(self, root_context):
        s, t = self._cur, root_context.get_time()
        if s.steps_left <= 0 or self._event is not None:
            return EventStatus.Succeeded()
        x = self._state_port.Eval(self.roles_context)  # cached: the controller's input reads it below
        if not np.isfinite(x).all():
            return self._stop(("fail", "non_finite", x))
        u = self._torque_port.Eval(self.torque_context)
        pos = {name: self.plant.EvalBodyPoseInWorld(self.plant_context, body).translation()[[0, 2]]
               for name, body in self._bodies[s.stance_leg].items()}
        F, slip = self._foot_forces()
        tan, n = s.ground.frame(s.foot[0])
        L, S = s.stance_leg, _other(s.stance_leg)
        ft, fn, fsw = float(F[L] @ tan), float(F[L] @ n), float(F[S] @ n)
        s.peak = np.maximum(s.peak, np.abs(u))
        s.work += float(np.abs(u * x[5:9]).sum()) * self.h
        landing = s.armed and fsw > 0 and not s.double_support and self._prev is not None
        if landing:  # this sample's forces are the next step's impact
            pass
        elif s.double_support:
            s.impulse += (ft * self.h, fn * self.h)
            s.double_support = (fsw > 0 or not fn > 0) and t - s.t_start < DOUBLE_SUPPORT_MAX
        else:
            s.max_ratio = max(s.max_ratio, abs(ft) / fn if fn > 0 else math.inf)
            s.min_fn = min(s.min_fn, fn)
        if fn > 0:
            s.slide += slip[L] * self.h
            if s.slide > SLIDE_ONSET and math.isnan(s.slide_onset):
                s.slide_onset = t - s.t_start
        clear = {name: pos[name][1] - s.ground.height(pos[name][0]) for name in pos}
        if not s.armed:
            s.scuff = max(s.scuff, -clear["swing_foot"])
            s.armed = bool(pos["swing_foot"][0] > pos["stance_foot"][0])
        event = None
        for name in POINTS:
            if clear[name] < 0:
                event = ("fail", name, x)
                break
        if event is None and s.slide > self.contact.slip_distance_m:
            event = ("fail", "slip", x)
        if event is None and t - s.t_start > self.max_step_time:
            event = ("fail", "timeout", x)
        if event is None and landing:
            impulse = (float(F[S] @ tan) * self.h, fsw * self.h)
            event = ("touchdown", self._prev, (x, clear["swing_foot"], pos["swing_foot"], t), impulse)
        if event is None and not s.phase and self._phase_rule(x, pos):
            event = ("phase",)
        self._prev = (x, clear["swing_foot"], pos["swing_foot"], t)
        return self._stop(event) if event is not None else EventStatus.Succeeded()

    def _phase_rule(self, x, pos) -> bool:
        params = self.controllers.get(self._cur.controller)
        dx = float(pos["swing_foot"][0] - pos["stance_foot"][0])
        return bool(phase_of(x[:5], params, dx))

    def _stop(self, event):
        self._event = event
        return EventStatus.ReachedTermination(self.diagram, event[0])

    # --- events ----------------------------------------------------------------------------------------
    def _handle(self, event):
        if event is None:
            self._fail("timeout", self._x_now())
        elif event[0] == "phase":
            self._cur.phase = 1
            self.roles.set_roles(self.roles_context, Roles(self._cur.stance_leg, self._cur.controller, 1))
        elif event[0] == "fail":
            self._fail(event[1], event[2])
        else:
            self._touchdown(*event[1:])

    def _touchdown(self, before, after, impulse):
        """The step ends at the crossing of the ramp line between samples `before` and `after`."""
        (x0, c0, p0, t0), (_, c1, p1, _) = before, after
        frac = min(max(c0 / (c0 - c1), 0.0), 1.0) if c0 > c1 else 0.0
        dt = frac * self.h
        x_pre = np.concatenate([x0[:5] + dt * x0[5:], x0[5:]])
        foot_x = float(p0[0] + frac * (p1[0] - p0[0]))
        foot = (foot_x, self._cur.ground.height(foot_x))
        self._log.records.append(self._record(x_pre, t0 + dt, None))
        if self._progress is not None:
            self._progress(ContactEvent(self._cur.index, t0 + dt, x_pre))
        if self._cur.steps_left > 1:
            self._begin_step(x_pre, foot, t0 + dt)
            self._cur.impulse += impulse
        else:
            self._cur.steps_left = 0

    def _fail(self, cause, x):
        self._log.records.append(self._record(x, self.context.get_time(), cause))
        self._log.failure = cause

    def _record(self, x_end, t_end, failure) -> StepRecord:
        s = self._cur
        self.slides.append((s.index, s.slide, s.slide_onset))
        jn = s.impulse[1]
        length = float(self.dynamics.points(x_end[:5])["swing_foot"][0])
        diag = StepDiagnostics(duration=t_end - s.t_start, length=length, peak_torque=s.peak.copy(), max_friction_ratio=s.max_ratio, min_normal_force=s.min_fn,
                               impulse_ratio=abs(s.impulse[0]) / jn if jn > 0 else math.nan,
                               liftoff_velocity=math.nan, scuff_depth=max(s.scuff, 0.0),
                               cost_of_transport=s.work / (self._weight * length) if length > 0 else math.nan)
        return StepRecord(index=s.index, controller=s.controller, slope_deg=s.ground.slope_deg,
                          x_pre=None if failure else np.asarray(x_end), failure=failure, x_end=np.asarray(x_end),
                          t_end=t_end, foot=s.foot, diagnostics=diag)


def _other(leg: str) -> str:
    return "b" if leg == "a" else "a"
