"""The angle convention as a picture: the robot in one pose with q1..q5 marked (docs/conventions.md).

`convention_figure(path, q_deg)` draws the pinned robot from the model's own kinematics
(`model.dynamics.SwingDynamics.points`, Table I lengths) in the x-z plane, stance leg blue,
swing leg red, torso grey, with an arc and a label for each angle, measured counterclockwise
from its reference: q5 from the vertical, q1 and q2 from the torso's axis (upwards), q3 and q4
from the femur's direction. ``python -m fivelink_drake.plots.convention docs/robot_angles.png``
writes the picture of the README.
"""
from __future__ import annotations

import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Arc  # noqa: E402

from .figures import _save  # noqa: E402

# A mid-swing pose (deg) in which every angle is visible.
POSE_DEG = (195.0, 234.0, -12.0, -40.0, -30.0)
STANCE, SWING, TORSO = "tab:blue", "tab:red", "0.45"


def convention_figure(path, q_deg=POSE_DEG, dynamics=None):
    """Write the labelled picture of the robot in pose q_deg (deg) to `path`; returns the path."""
    from ..model.dynamics import SwingDynamics
    q = np.radians(np.asarray(q_deg, dtype=float))
    p = (dynamics or SwingDynamics()).points(q)
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    for a, b, colour in (("stance_foot", "stance_knee", STANCE), ("stance_knee", "hip", STANCE),
                         ("hip", "swing_knee", SWING), ("swing_knee", "swing_foot", SWING),
                         ("hip", "torso_top", TORSO)):
        ax.plot(*np.c_[p[a], p[b]], color=colour, lw=5, solid_capstyle="round")
    phi = {"torso": q[4], "stance_femur": q[4] + q[0], "swing_femur": q[4] + q[1]}
    _angle(ax, p["hip"], 0.0, q[4], 0.30, "q5", vertical=True)
    _angle(ax, p["hip"], phi["torso"], q[0], 0.12, "q1", reference=True)
    _angle(ax, p["hip"], phi["torso"], q[1], 0.20, "q2")
    _angle(ax, p["stance_knee"], phi["stance_femur"], q[2], 0.12, "q3", reference=True)
    _angle(ax, p["swing_knee"], phi["swing_femur"], q[3], 0.12, "q4", reference=True)
    ax.axhline(0.0, color="saddlebrown", lw=1)
    ax.annotate("walking direction +x", xy=(0.55, -0.06), xytext=(0.05, -0.06),
                arrowprops={"arrowstyle": "->"}, va="center")
    values = "  ".join(f"q{i + 1} = {v:g}°" for i, v in enumerate(q_deg))
    ax.set(aspect="equal", xlabel="x (m)", ylabel="z (m)", xlim=(-0.45, 0.95),
           title=f"Angles, counterclockwise: stance leg blue, swing leg red\n{values}")
    fig.tight_layout()
    return _save(fig, path)


def _direction(phi) -> np.ndarray:
    """Unit vector of a link of absolute angle phi (rad): (-sin phi, cos phi)."""
    return np.array([-math.sin(phi), math.cos(phi)])


def _angle(ax, centre, phi_ref, angle, radius, label, vertical=False, reference=False):
    """An arc at `centre` from the reference direction phi_ref to phi_ref + angle (rad), its label,
    and a dashed line along the reference direction when asked (`vertical` or `reference`)."""
    if vertical or reference:
        ax.plot(*np.c_[centre, centre + 2.2 * radius * _direction(phi_ref)], "k--", lw=0.8)
    start, end = sorted((math.degrees(phi_ref) + 90, math.degrees(phi_ref + angle) + 90))
    ax.add_patch(Arc(centre, 2 * radius, 2 * radius, theta1=start, theta2=end, color="k", lw=1))
    mid = phi_ref + angle / 2
    ax.text(*(centre + 1.35 * radius * _direction(mid)), label, ha="center", va="center", fontsize=11,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})


if __name__ == "__main__":
    print(convention_figure(sys.argv[1] if len(sys.argv) > 1 else "robot_angles.png"))
