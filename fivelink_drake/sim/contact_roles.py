"""`StanceRoles`: the compliant plant's state in the paper's coordinates, and the torques back.

The compliant-contact engine (`sim.contact`) simulates the walker on a planar floating base
(``torso_planar``: hip x, z in m, torso angle in rad) with both feet free. Which leg is the
stance leg is not a property of the plant but of the step; this system holds it, with the
step's controller and q4 reference phase (eq. 10), as an abstract *parameter* `Roles` that the
walker sets between simulator advances (so every cache depending on it is invalidated).

Input ports:
  ``plant_state`` ([q; v] of the whole `MultibodyPlant`, rad, m, rad/s, m/s);
  ``torque`` (4): u = [u1..u4] (N m) of the sliding-mode controller on q1..q4.
Output ports:
  ``state`` (10): x = [q; q̇] in the paper's coordinates for the current stance leg L and
  swing leg S: ``q = [hip_L + π, hip_S + π, knee_L, knee_S, ψ]`` (ψ the torso angle; the inverse
  of `model.coordinates.floating_positions`), the rates alike without the offsets;
  ``mode`` (2): [controller id, phase] for `control.smc.SlidingModeController`;
  ``generalized_force`` (nv, N m): u on the hip and knee velocities of L and S (q1 = hip_L + π
  has the same rate as hip_L, so u_i is the generalized force of that joint unchanged);
  ``floating_positions`` (7): the positions of `model.urdf.make_floating_plant` for playback.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..model.coordinates import floating_positions


@dataclasses.dataclass(frozen=True)
class Roles:
    """stance_leg: "a" | "b"; controller: its id; phase: 0 (q4_ref1) | 1 (q4_ref2)."""

    stance_leg: str = "a"
    controller: int = 1
    phase: int = 0


class StanceRoles(LeafSystem):
    def __init__(self, plant, visual_plant):
        super().__init__()
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        self._visual = visual_plant
        self._pos, self._vel = {}, {}
        for leg, swing in (("a", "b"), ("b", "a")):
            joints = [plant.GetJointByName(n) for n in (f"hip_{leg}", f"hip_{swing}", f"knee_{leg}", f"knee_{swing}")]
            planar = plant.GetJointByName("torso_planar")
            self._pos[leg] = np.array([j.position_start() for j in joints] + [planar.position_start() + 2])
            self._vel[leg] = np.array([j.velocity_start() for j in joints] + [planar.velocity_start() + 2])
        self._hip = plant.GetJointByName("torso_planar").position_start()
        self.roles_index = self.DeclareNumericParameter(BasicVector([0.0, 1.0, 0.0]))
        self.plant_state_port = self.DeclareVectorInputPort("plant_state", self.nq + self.nv)
        self.torque_port = self.DeclareVectorInputPort("torque", 4)
        params = self.all_parameters_ticket()
        on_state = {self.input_port_ticket(self.plant_state_port.get_index()), params}
        on_torque = {self.input_port_ticket(self.torque_port.get_index()), params}
        self.DeclareVectorOutputPort("state", BasicVector(10), self._calc_state, prerequisites_of_calc=on_state)
        self.DeclareVectorOutputPort("mode", BasicVector(2), self._calc_mode, prerequisites_of_calc={params})
        self.DeclareVectorOutputPort("generalized_force", BasicVector(self.nv), self._calc_force,
                                     prerequisites_of_calc=on_torque)
        self.DeclareVectorOutputPort("floating_positions", BasicVector(visual_plant.num_positions()),
                                     self._calc_floating, prerequisites_of_calc=on_state)

    def roles(self, context) -> Roles:
        leg, cid, phase = context.get_numeric_parameter(self.roles_index).value()
        return Roles("ab"[int(leg)], int(cid), int(phase))

    def set_roles(self, context, roles: Roles):
        context.get_mutable_numeric_parameter(self.roles_index).SetFromVector(
            ["ab".index(roles.stance_leg), roles.controller, roles.phase])

    def paper_state(self, plant_x, stance_leg: str) -> np.ndarray:
        """x = [q; q̇] (rad, rad/s) of the plant state [q; v] with `stance_leg` in stance."""
        q = plant_x[self._pos[stance_leg]] + np.array([np.pi, np.pi, 0.0, 0.0, 0.0])
        return np.concatenate([q, plant_x[self.nq + self._vel[stance_leg]]])

    def _calc_state(self, context, output):
        output.SetFromVector(self.paper_state(self.plant_state_port.Eval(context), self.roles(context).stance_leg))

    def _calc_mode(self, context, output):
        output.SetFromVector(context.get_numeric_parameter(self.roles_index).value()[1:])

    def _calc_force(self, context, output):
        tau = np.zeros(self.nv)
        tau[self._vel[self.roles(context).stance_leg][:4]] = self.torque_port.Eval(context)
        output.SetFromVector(tau)

    def _calc_floating(self, context, output):
        plant_x, leg = self.plant_state_port.Eval(context), self.roles(context).stance_leg
        hip = plant_x[self._hip:self._hip + 2]
        output.SetFromVector(floating_positions(self._visual, self.paper_state(plant_x, leg)[:5], hip, leg))
