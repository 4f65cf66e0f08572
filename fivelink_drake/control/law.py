"""The control law of Section III in plain numpy (eqs. 4–9).

Computed torque (eq. 4): ``u = (S D⁻¹ B)⁻¹ (v + S D⁻¹ H)``, H = C q̇ + G, S = [0 I4] (eq. 5),
which gives ``q̈c = v`` (eq. 6) for qc = S q = [q2, q3, q4, q5].
Sliding mode (eqs. 7–9): ``e = qc - qc_ref``, ``σ = ė + e/τ``, ``v = -k |σ|^(2α-1) sign σ``.
Controller options (`ControllerParams`): the q4 switch rule of eq. 10 (`phase_of`) and the
actuator saturation (`saturate`, applied after eq. 4).
"""
from __future__ import annotations

import numpy as np

S = np.hstack([np.zeros((4, 1)), np.eye(4)])


def sliding_mode_v(params, phase: int, q, qd) -> np.ndarray:
    """v (rad/s²) of eq. 9 for state (q, q̇) and the q4 reference phase (eq. 10)."""
    e = S @ q - params.reference(phase)
    sigma = S @ qd + e / np.asarray(params.tau)
    return -np.asarray(params.k) * np.abs(sigma) ** (2 * np.asarray(params.alpha) - 1) * np.sign(sigma)


def computed_torque(D, H, B, v) -> np.ndarray:
    """u (N m) of eq. 4."""
    X = np.linalg.solve(D, np.column_stack([B, H]))  # [D⁻¹B, D⁻¹H] from one factorization of D
    return np.linalg.solve(S @ X[:, :-1], v + S @ X[:, -1])


def saturate(params, u) -> np.ndarray:
    """u (N m) clipped to [-torque_limit, torque_limit] per joint; u itself without a limit."""
    if params is None or params.torque_limit == np.inf:
        return u
    return np.clip(u, -params.torque_limit, params.torque_limit)


def phase_of(q, params=None, swing_foot_dx=None) -> int:
    """The phase of eq. 10 at a state where it is not latched, by the controller's q4_switch rule
    (default "q2_lt_q1": 0 while q2 < q1, else 1; "swing_foot_passes": 1 once the swing foot's
    x relative to the stance foot, swing_foot_dx (m), is ≥ 0)."""
    if params is not None and params.q4_switch == "swing_foot_passes":
        if swing_foot_dx is None:
            raise ValueError("phase_of: the swing_foot_passes rule needs swing_foot_dx")
        return 1 if swing_foot_dx >= 0 else 0
    return 0 if q[1] < q[0] else 1
