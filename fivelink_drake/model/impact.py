"""Rigid inelastic impact of the swing tip and the relabeling of eq. 3 (Section II-C).

On the 7-DOF extended model (floating plant: hip x, z, torso angle and the four joints),
with De its mass matrix and E the 2×7 Jacobian of the impacting (swing) foot (Hurmuzlu and
Marghitu; Westervelt et al. ch. 3)::

    De q̇e⁺ - De q̇e⁻ = Eᵀ F,     E q̇e⁺ = 0

solved as one linear system for (q̇e⁺, F), F the impulse on the robot (N s, world x and z).
Positions do not change; the legs are then relabeled, ``q⁺ = R q⁻, q̇⁺ = R q̇⁻`` with R the
swap of eq. 3, so the former swing foot becomes the stance pin.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from .coordinates import RELABEL, floating_positions, floating_velocities, paper_from_floating
from .dynamics import SwingDynamics
from .urdf import make_floating_plant


@dataclasses.dataclass(frozen=True)
class ImpactResult:
    """x_plus: relabeled post-impact state (10,). impulse: (Fx, Fz) on the robot (N s).
    trailing_foot_velocity: (ẋ, ż) of the former stance foot just after impact (m/s)."""

    x_plus: np.ndarray
    impulse: np.ndarray
    trailing_foot_velocity: np.ndarray


class ImpactModel:
    """The impact map Δ on the floating plant, fed by the pinned model's kinematics.

    swing, plant: the pinned dynamics and the floating plant; each defaults to the one of
    `model` (a `model.spec.ModelSpec`; None: models/rabbit.urdf, the literal reading)."""

    def __init__(self, swing: SwingDynamics | None = None, plant=None, model=None):
        self.swing = swing if swing is not None else SwingDynamics(model=model)
        self.plant = plant if plant is not None else make_floating_plant(model=model)
        self.context = self.plant.CreateDefaultContext()
        self.world = self.plant.world_frame()
        self.feet = {leg: self.plant.GetFrameByName(f"foot_{leg}") for leg in "ab"}

    def set_extended_state(self, x):
        """Load pre-impact x (stance foot at the origin, stance = leg a) into the floating plant."""
        q, qd = np.asarray(x[:5], float), np.asarray(x[5:], float)
        hip = self.swing.points(q)["hip"]
        hip_v = self.swing.point_jacobian(q, "hip") @ qd
        self.plant.SetPositions(self.context, floating_positions(self.plant, q, hip, "a"))
        self.plant.SetVelocities(self.context, floating_velocities(self.plant, qd, hip_v, "a"))

    def foot_jacobian(self, leg: str) -> np.ndarray:
        J = self.plant.CalcJacobianTranslationalVelocity(
            self.context, JacobianWrtVariable.kV, self.feet[leg], np.zeros(3), self.world, self.world)
        return J[[0, 2]]

    def __call__(self, x_minus) -> ImpactResult:
        self.set_extended_state(x_minus)
        De = self.plant.CalcMassMatrix(self.context)
        E = self.foot_jacobian("b")
        n = De.shape[0]
        K = np.block([[De, -E.T], [E, np.zeros((2, 2))]])
        rhs = np.concatenate([De @ self.plant.GetVelocities(self.context), np.zeros(2)])
        sol = np.linalg.solve(K, rhs)
        v_plus, impulse = sol[:n], sol[n:]
        qd_plus = paper_from_floating(self.plant, v_plus, "a")
        x_plus = np.concatenate([RELABEL @ np.asarray(x_minus[:5], float), RELABEL @ qd_plus])
        return ImpactResult(x_plus, impulse, self.foot_jacobian("a") @ v_plus)
