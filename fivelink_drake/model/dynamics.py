"""Swing-phase dynamics in the paper's coordinates, evaluated by the pinned MultibodyPlant.

Eq. 1: ``D(q) q̈ + C(q, q̇) q̇ + G(q) = B u`` with x = [q; q̇] (rad, rad/s), u = [u1..u4] (N m)
the torques of the stance hip, swing hip, stance knee and swing knee, so ``B = [I4; 0]``
(virtual work u·δq[:4]: the torso angle q5 is unactuated, the stance pin is passive).
With the pinned plant's θ = A q + b (see `coordinates`): ``D = Aᵀ M(θ) A`` and
``H := C q̇ + G = Aᵀ (C_θ(θ, θ̇) θ̇ - τ_g(θ))``.

Points (x, z in m, stance foot at the origin): ``stance_foot, stance_knee, hip, torso_top,
swing_knee, swing_foot``. `ground_reaction` is the force of the ground on the stance foot,
``F = m_total (a_com - g⃗)`` (N).
"""
from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from .coordinates import pinned_affine
from .urdf import make_pinned_plant

B = np.vstack([np.eye(4), np.zeros((1, 4))])
POINTS = {  # name -> (frame, offset in that frame)
    "stance_foot": "foot_a",
    "stance_knee": "tip_a",
    "hip": "torso",
    "torso_top": "torso_top",
    "swing_knee": "tip_b",
    "swing_foot": "foot_b",
}
XZ = [0, 2]


class SwingDynamics:
    """D, C q̇ + G, B, kinematics and energy of the pinned model, in paper coordinates.

    plant: a pinned plant (`model.urdf.make_pinned_plant`); default: the pinned plant of
    `model` (a `model.spec.ModelSpec`; None: models/rabbit.urdf, the literal reading)."""

    def __init__(self, plant=None, model=None):
        self.plant = plant if plant is not None else make_pinned_plant(model)
        self.context = self.plant.CreateDefaultContext()
        self.A, self.b = pinned_affine(self.plant)
        self.frames = {k: self.plant.GetFrameByName(f) for k, f in POINTS.items()}
        self.world = self.plant.world_frame()
        self.total_mass = self.plant.CalcTotalMass(self.context)
        self.g = float(-self.plant.gravity_field().gravity_vector()[2])
        self.B = B

    def set_state(self, q, qd=None):
        q = np.asarray(q, dtype=float)
        self.plant.SetPositions(self.context, self.A @ q + self.b)
        if qd is not None:
            self.plant.SetVelocities(self.context, self.A @ np.asarray(qd, dtype=float))

    def mass_matrix(self, q) -> np.ndarray:
        self.set_state(q)
        return self.A.T @ self.plant.CalcMassMatrix(self.context) @ self.A

    def bias(self, q, qd) -> np.ndarray:
        """H = C(q, q̇) q̇ + G(q) (N m)."""
        self.set_state(q, qd)
        Cv = self.plant.CalcBiasTerm(self.context)
        tau_g = self.plant.CalcGravityGeneralizedForces(self.context)
        return self.A.T @ (Cv - tau_g)

    def mass_matrix_and_bias(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """(D(q), H = C q̇ + G) with the state set once (the controller's per-sample call)."""
        self.set_state(q, qd)
        M = self.plant.CalcMassMatrix(self.context)
        Cv = self.plant.CalcBiasTerm(self.context)
        tau_g = self.plant.CalcGravityGeneralizedForces(self.context)
        return self.A.T @ M @ self.A, self.A.T @ (Cv - tau_g)

    def accelerations(self, q, qd, u) -> np.ndarray:
        """q̈ = D⁻¹ (B u - H) (rad/s²)."""
        return np.linalg.solve(self.mass_matrix(q), self.B @ np.asarray(u, float) - self.bias(q, qd))

    def points(self, q) -> dict[str, np.ndarray]:
        self.set_state(q)
        return {k: self.plant.CalcPointsPositions(self.context, f, np.zeros(3), self.world)[XZ, 0]
                for k, f in self.frames.items()}

    def point_jacobian(self, q, name) -> np.ndarray:
        """2×5 Jacobian of a named point's (x, z) with respect to q̇."""
        self.set_state(q)
        J = self.plant.CalcJacobianTranslationalVelocity(
            self.context, JacobianWrtVariable.kV, self.frames[name], np.zeros(3), self.world, self.world)
        return J[XZ] @ self.A

    def energy(self, q, qd) -> tuple[float, float]:
        """(kinetic, potential) energy in J, potential zero at the stance foot's height."""
        self.set_state(q, qd)
        return self.plant.CalcKineticEnergy(self.context), self.plant.CalcPotentialEnergy(self.context)

    def ground_reaction(self, q, qd, qdd) -> np.ndarray:
        """Force of the ground on the stance foot (Fx, Fz) in N for accelerations q̈."""
        self.set_state(q, qd)
        J = self.plant.CalcJacobianCenterOfMassTranslationalVelocity(
            self.context, JacobianWrtVariable.kV, self.world, self.world)
        bias = self.plant.CalcBiasCenterOfMassTranslationalAcceleration(
            self.context, JacobianWrtVariable.kV, self.world, self.world)
        a_com = J @ (self.A @ np.asarray(qdd, float)) + bias
        return self.total_mass * (a_com[XZ] + np.array([0.0, self.g]))
