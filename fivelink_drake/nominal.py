"""Nominal pre-impact states: where each controller settles on level ground.

`reference_guess` builds a pre-impact state from a controller's references alone: qc at its
phase-1 reference (q2_ref, q3_ref, q4_ref2, q5_ref), q1 closing the level-ground geometry of
straight-kneed legs (both feet on the ground: q1 + q2 = 2π - 2 q5), q̇c = 0 and a typical
stance-leg rate q̇1 = -2.2 rad/s (≈ -126 °/s, the middle of Fig. 4's range).
`nominal_state` iterates a step map on level ground from that guess until it settles; `settle`
does the same and reports how (steps, convergence, or the step and failure of a fall).
"""
from __future__ import annotations

import dataclasses

import numpy as np

GUESS_QD1 = -2.2  # rad/s


def reference_guess(params) -> np.ndarray:
    ref = params.reference(1)
    q2, q3, q4, q5 = ref
    q = np.array([2 * np.pi - 2 * q5 - q2, q2, q3, q4, q5])
    return np.concatenate([q, [GUESS_QD1, 0.0, 0.0, 0.0, 0.0]])


@dataclasses.dataclass(frozen=True)
class Settling:
    """How a controller settled on level ground (`settle`).

    x: the last pre-impact state reached (rad, rad/s; the guess if the first step fell);
    steps: steps taken (the fall's step, 1-based, when failure is set); converged: whether the
    last two pre-impact states differed by less than tol (max norm); residual: that difference;
    failure: the failure name of the fall, None if it walked every step.
    """

    x: np.ndarray
    steps: int
    converged: bool
    residual: float
    failure: str | None = None


def settle(controller: int, step, controllers, steps: int = 15, tol: float = 1e-6) -> Settling:
    """Iterate ``step(x, controller, 0.0) -> StepRecord`` from the reference guess of
    ``controllers[controller]`` ({id: ControllerParams}, the ones `step` walks with) for at most
    `steps` steps, stopping once successive pre-impact states differ by less than tol; never
    raises on a fall."""
    x = reference_guess(controllers[controller])
    residual = np.inf
    for k in range(1, steps + 1):
        rec = step(x, controller, 0.0)
        if rec.failure:
            return Settling(x, k, False, residual, rec.failure)
        residual = float(np.max(np.abs(rec.x_pre - x)))
        x = rec.x_pre
        if residual < tol:
            return Settling(x, k, True, residual)
    return Settling(x, steps, False, residual)


def nominal_state(controller: int, step, controllers, steps: int = 15, tol: float = 1e-6) -> np.ndarray:
    """Iterate ``step(x, controller, 0.0) -> StepRecord`` from the reference guess.

    Stops after `steps` steps or when successive pre-impact states differ by less than tol
    (max norm, rad and rad/s); raises RuntimeError if the walker falls (`settle` says when).
    """
    s = settle(controller, step, controllers, steps, tol)
    if s.failure:
        raise RuntimeError(f"controller {controller} fell ({s.failure}) while settling on level ground")
    return s.x
