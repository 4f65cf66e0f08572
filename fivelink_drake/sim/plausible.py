"""Is a state near any walking state? The check that catches radians typed where degrees belong.

The physical range of `model.coordinates.state_range_error` ([0°, 360°] for the hips) cannot
tell a state in radians from one in degrees: q1 = 3.713 "deg" is in range, and its step is
absurd (0.011 s, 0.13 mm, 645 N m) but not a failure. Every state a walking step ends in (each
point of every mesh, each pre-impact state of a walk) has two properties such a state lacks:

* its controlled outputs q2..q5 are near one controller's references (Table III; q4 near
  either of its two): `OUTPUT_TOLERANCE` = 90°, a quarter turn, where mesh points are within
  about 47° (q3; q2 within 18°, q5 within 1°);
* it stands on its stance leg: the hip is above the stance foot by at least `MIN_HIP_HEIGHT`
  = a quarter of the leg's length (mesh points: 0.65 of it or more, the stance leg within
  about 50° of vertical).

`walking_state_problem(x)` names what is wrong with a state (None when it is near a walking
state) and, when the numbers read as radians would be a walking state, says so. The rates are
not checked (a state at rest is physical; its step fails on its own), only mentioned in the
hint. `far_rows_warning` summarises the rows of a `fivelink step` file that fail the check.
Used by `fivelink step` (a warning per file naming the rows; the rows are still stepped) and
`fivelink montecarlo --start` (refused).
"""
from __future__ import annotations

import math

import numpy as np

DEG = 180.0 / math.pi
OUTPUT_TOLERANCE = math.pi / 2  # rad: a controlled output farther than this from every controller's reference
MIN_HIP_HEIGHT = 0.25  # of the leg's length (femur + tip): the hip at least this far above the stance foot


def _controllers_and_legs(model):
    from ..control.params import controllers_from_model
    from ..model.spec import load_model
    spec = load_model(model)
    p = spec.parameters()
    return controllers_from_model(spec), p.l_femur, p.l_tip


def output_distance(X, controllers) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For states X (N, 10) in rad: (the largest distance (rad) of a controlled output q2..q5
    from the nearest controller's references, that controller's id, the output index 1..4 of q).
    Plain differences, not modulo 2π: each angle has one range (the hips [0, 2π], the others
    [-π, π]; docs/conventions.md)."""
    X = np.atleast_2d(np.asarray(X, float))
    ids = sorted(controllers)
    dev = np.empty((len(X), len(ids), 4))
    for k, cid in enumerate(ids):
        c = controllers[cid]
        q2r, q3r, q4r1, q5r = c.q_ref
        dev[:, k, 0] = np.abs(X[:, 1] - q2r)
        dev[:, k, 1] = np.abs(X[:, 2] - q3r)
        dev[:, k, 2] = np.minimum(np.abs(X[:, 3] - q4r1), np.abs(X[:, 3] - c.q4_ref2))
        dev[:, k, 3] = np.abs(X[:, 4] - q5r)
    worst = dev.max(axis=2)
    best = worst.argmin(axis=1)
    rows = np.arange(len(X))
    return worst[rows, best], np.array(ids)[best], dev[rows, best].argmax(axis=1) + 1


def hip_height(X, l_femur: float, l_tip: float) -> np.ndarray:
    """Height (m) of the hip above the stance foot for states X (N, 10) in rad (negative: the
    foot is above the hip). Absolute angles: stance femur q5+q1, stance tip q5+q1+q3; a link of
    angle φ points along (-sin φ, cos φ) from hip to foot (docs/conventions.md)."""
    X = np.atleast_2d(np.asarray(X, float))
    femur = X[:, 4] + X[:, 0]
    return -(l_femur * np.cos(femur) + l_tip * np.cos(femur + X[:, 2]))


def far_from_walking(X, model=None) -> np.ndarray:
    """Boolean mask over states X (N, 10) (rad, rad/s): True where a state is far from every
    walking state (module docstring); rows with a non-finite entry are not flagged."""
    X = np.atleast_2d(np.asarray(X, float))
    controllers, lf, lt = _controllers_and_legs(model)
    finite = np.all(np.isfinite(X), axis=1)
    Xf = np.where(finite[:, None], X, 0.0)
    dist, _, _ = output_distance(Xf, controllers)
    far = (dist > OUTPUT_TOLERANCE) | (hip_height(Xf, lf, lt) < MIN_HIP_HEIGHT * (lf + lt))
    return far & finite


def walking_state_problem(x, model=None) -> str | None:
    """None when the state x (10,) (rad, rad/s; finite, in the physical range) is near a walking
    state, else one sentence in degrees saying why it is not, with a hint when the numbers look
    like radians (x was given in degrees at an edge: the command line or a rows file)."""
    x = np.asarray(x, float).reshape(10)
    controllers, lf, lt = _controllers_and_legs(model)
    dist, cid, j = (v[0] for v in output_distance(x, controllers))
    hip = float(hip_height(x, lf, lt)[0])
    reasons = []
    if dist > OUTPUT_TOLERANCE:
        c = controllers[int(cid)]
        ref = {1: c.q_ref[0], 2: c.q_ref[1], 3: c.q_ref[2], 4: c.q_ref[3]}[int(j)]
        if j == 3:
            ref = min((c.q_ref[2], c.q4_ref2), key=lambda r: abs(x[3] - r))
        reasons.append(f"q{j + 1} = {x[j] * DEG:.4g} deg is {dist * DEG:.0f} deg from the nearest controller's "
                       f"reference ({ref * DEG:g} deg, controller {cid}; walking states are within "
                       f"{OUTPUT_TOLERANCE * DEG:.0f} deg)")
    if hip < MIN_HIP_HEIGHT * (lf + lt):
        reasons.append(f"the stance foot is {-hip:.2f} m above the hip" if hip < 0 else
                       f"the hip is only {hip:.2f} m above the stance foot (walking states: at least "
                       f"{MIN_HIP_HEIGHT * (lf + lt):.2f} m)")
    if not reasons:
        return None
    return "not near any walking state: " + " and ".join(reasons) + "; " + _hint(x, model)


def _hint(x, model) -> str:
    """What the numbers look like: radians (read so, a walking state), or just not a walking state."""
    typed = x * DEG  # the numbers as they were typed (degrees, deg/s)
    as_radians = typed  # ... read as radians and rad/s
    q = ", ".join(f"{v:.4g}" for v in as_radians[:5] * DEG)
    qd = ", ".join(f"{v:.3g}" for v in as_radians[5:] * DEG)
    if np.all(np.abs(typed[:5]) <= 2 * math.pi + 1e-9):
        from ..model.coordinates import state_range_error
        walking = state_range_error(as_radians) is None and not far_from_walking(as_radians, model)[0]
        return ("the numbers look like radians" + (f": read as radians they are q1..q5 = {q} deg, qd1..qd5 = {qd} "
                                                    "deg/s, a walking state" if walking else
                                                    " (every |q| is below 2π)")
                + "; give q in degrees and the rates in deg/s (radians × 180/π)")
    return ("no walking step ends in such a state (q2..q5 near a controller's references, the hip above the "
            "stance foot: docs/conventions.md)")


def far_rows_warning(X, model=None, show: int = 5) -> str | None:
    """None when every row of X (N, 10) (rad, rad/s) is near a walking state, else one line:
    how many rows are not, which (0-based, as the results' `row` column; the first `show`),
    and the first one's problem (`walking_state_problem`)."""
    far = np.flatnonzero(far_from_walking(X, model))
    if len(far) == 0:
        return None
    rows = ", ".join(str(int(i)) for i in far[:show]) + (", …" if len(far) > show else "")
    return (f"{len(far)} of {len(X)} rows {'is' if len(far) == 1 else 'are'} far from every walking state "
            f"(row{'s' if len(far) > 1 else ''} {rows}; stepped anyway); row {int(far[0])}: "
            + walking_state_problem(X[far[0]], model))
