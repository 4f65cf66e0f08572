"""The paper's coordinates q and the Drake plants' joint coordinates (an affine map).

Paper coordinates (docs/conventions.md, RABBIT convention, radians):
``q = [q1, q2, q3, q4, q5]``: stance hip, swing hip (femur relative to torso; π = femur along
the torso's axis, hanging), stance knee, swing knee (0 = straight), torso absolute angle from
vertical (counterclockwise, walking towards +x; negative = leaning forward).
Absolute link angles φ (the direction of the link vector, counterclockwise from straight up):
torso ``q5``; stance femur ``q5+q1``; stance tip ``q5+q1+q3``; swing femur ``q5+q2``; swing tip
``q5+q2+q4``. Leg vectors point hip→knee→foot, the torso vector hip→head; a link vector of
angle φ has direction ``e(φ) = (-sin φ, cos φ)`` in the world x-z plane.

Drake link frames (models/rabbit.urdf) have a frame angle ψ about -y with ψ = φ - π for the
legs (a leg hangs along its frame's -z) and ψ = φ for the torso, so:

* pinned plant ``θ = A q + b`` with θ = [stance_ankle, stance_knee_rev, stance_hip_rev,
  hip_b, knee_b] = [q1+q3+q5-π, -q3, π-q1, q2-π, q4], listed here by joint name and placed at
  each joint's position index;
* floating plant: torso_planar = (hip x, hip z, q5); hip_<stance> = q1-π, knee_<stance> = q3,
  hip_<swing> = q2-π, knee_<swing> = q4.

Velocities map with the same A (θ̇ = A q̇), so D = Aᵀ M A and C q̇ + G = Aᵀ (C_θ θ̇ - τ_g).

The physical range of a state (`STATE_LOW`, `STATE_HIGH`, checked by `state_range_error`): hips
q1, q2 in [0, 2π] (0 would put the femur through the torso), knees q3, q4 and the torso q5 in
[-π, π], every rate within ±`MAX_RATE` = 50 rad/s (≈ 2,900 °/s, eight turns a second: walking
states stay below ~10 rad/s). A state outside it is a unit mistake (degrees given as radians)
or a typo, never a walking state.
"""
from __future__ import annotations

import numpy as np

MAX_RATE = 50.0  # rad/s
STATE_LOW = np.array([0.0, 0.0, -np.pi, -np.pi, -np.pi] + [-MAX_RATE] * 5)
STATE_HIGH = np.array([2 * np.pi, 2 * np.pi, np.pi, np.pi, np.pi] + [MAX_RATE] * 5)
STATE_NAMES = ("q1", "q2", "q3", "q4", "q5", "qd1", "qd2", "qd3", "qd4", "qd5")


def state_range_error(x) -> str | None:
    """None if the finite 10-vector x (rad, rad/s) lies in the physical range, else a message
    naming the first entry outside it, its value and the range in degrees."""
    x = np.asarray(x, dtype=float)
    bad = np.flatnonzero((x < STATE_LOW) | (x > STATE_HIGH))
    if len(bad) == 0:
        return None
    i = int(bad[0])
    unit = "deg" if i < 5 else "deg/s"
    return (f"{STATE_NAMES[i]} = {np.degrees(x[i]):.6g} {unit} is outside its physical range "
            f"[{np.degrees(STATE_LOW[i]):g}, {np.degrees(STATE_HIGH[i]):g}] {unit} "
            "(states are in rad and rad/s in Python, deg and deg/s in files and at the CLI)")


# Pinned plant: joint name -> (row of A over q1..q5, offset in rad).
PINNED_MAP = {
    "stance_ankle": ((1, 0, 1, 0, 1), -np.pi),
    "stance_knee_rev": ((0, 0, -1, 0, 0), 0.0),
    "stance_hip_rev": ((-1, 0, 0, 0, 0), np.pi),
    "hip_b": ((0, 1, 0, 0, 0), -np.pi),
    "knee_b": ((0, 0, 0, 1, 0), 0.0),
}
# Relabeling of eq. 3: q+ = R q-, the same matrix for the velocities.
RELABEL = np.array([[0, 1, 0, 0, 0],
                    [1, 0, 0, 0, 0],
                    [0, 0, 0, 1, 0],
                    [0, 0, 1, 0, 0],
                    [0, 0, 0, 0, 1]], dtype=float)
# Absolute link angles φ = ABS q, rows: stance tip, stance femur, torso, swing femur, swing tip.
ABS = np.array([[1, 0, 1, 0, 1],
                [1, 0, 0, 0, 1],
                [0, 0, 0, 0, 1],
                [0, 1, 0, 0, 1],
                [0, 1, 0, 1, 1]], dtype=float)


def relabel(x: np.ndarray) -> np.ndarray:
    """Eq. 3 applied to a 10-vector [q; q̇]: swap the legs' hips and knees."""
    x = np.asarray(x, dtype=float)
    return np.concatenate([RELABEL @ x[:5], RELABEL @ x[5:]])


def pinned_affine(plant) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) with θ = A q + b in the pinned plant's position order."""
    A = np.zeros((plant.num_positions(), 5))
    b = np.zeros(plant.num_positions())
    for name, (row, offset) in PINNED_MAP.items():
        i = plant.GetJointByName(name).position_start()
        A[i] = row
        b[i] = offset
    return A, b


def floating_positions(plant, q, hip_xz, stance_leg: str = "a") -> np.ndarray:
    """Floating-plant positions for paper q, hip position (m) and the physical stance leg."""
    swing = "b" if stance_leg == "a" else "a"
    out = np.zeros(plant.num_positions())
    i = plant.GetJointByName("torso_planar").position_start()
    out[i:i + 3] = (hip_xz[0], hip_xz[1], q[4])
    for joint, value in ((f"hip_{stance_leg}", q[0] - np.pi), (f"knee_{stance_leg}", q[2]),
                         (f"hip_{swing}", q[1] - np.pi), (f"knee_{swing}", q[3])):
        out[plant.GetJointByName(joint).position_start()] = value
    return out


def floating_velocities(plant, qd, hip_vel_xz, stance_leg: str = "a") -> np.ndarray:
    """Floating-plant velocities (same layout as `floating_positions`, no offsets)."""
    v = floating_positions(plant, qd, hip_vel_xz, stance_leg)
    for joint in ("hip_a", "hip_b"):
        v[plant.GetJointByName(joint).position_start()] += np.pi
    return v


def paper_from_floating(plant, v, stance_leg: str = "a") -> np.ndarray:
    """Paper-coordinate rates q̇ from floating-plant velocities (the inverse, rates only)."""
    swing = "b" if stance_leg == "a" else "a"
    idx = [plant.GetJointByName(n).velocity_start() for n in
           (f"hip_{stance_leg}", f"hip_{swing}", f"knee_{stance_leg}", f"knee_{swing}")]
    i = plant.GetJointByName("torso_planar").velocity_start()
    return np.array([v[idx[0]], v[idx[1]], v[idx[2]], v[idx[3]], v[i + 2]])
