"""The sliding-mode law of eqs. 7–10 for the controlled outputs qc = [q2, q3, q4, q5].

For output i (0..3 ↔ q2..q5) with reference r_i (rad), time constant τ_i (s), gain k_i and
exponent α_i:

    e_i = q_{i+2} - r_i,   σ_i = ė_i + e_i / τ_i,   v_i = -k_i |σ_i|^(2α_i - 1) sign σ_i,

and the computed torque makes q̈c = v exactly (`closed_loop`). The references are piecewise
constant: r_2 (q4) is q4_ref1 in phase 0 (q2 < q1) and q4_ref2 in phase 1 (eq. 10). So each
output is an independent planar ODE in (e, σ):

    ė = σ - e/τ,   σ̇ = v(σ) + ė/τ = -k φ(σ) + (σ - e/τ)/τ,   φ(σ) = |σ|^p sign σ, p = 2α - 1,

stiff near σ = 0 (∂v/∂σ = -k p |σ|^(p-1) → -∞ for p < 1), cheap, and free of the robot's
dynamics. `implicit_stage` solves the implicit-Euler-type stage of that ODE in closed form
(used by the multirate integrator, `fast.integrate`).

Layout cp (NCP = 17): `ControllerParams.as_array()` = [q_ref(4), q4_ref2, tau(4), k(4), alpha(4)].
"""
from __future__ import annotations

import math

from numba import njit

NCP = 17
CP_REF, CP_REF2, CP_TAU, CP_K, CP_ALPHA = 0, 4, 5, 9, 13


@njit(cache=True, inline="always")
def signed_power(sig, p):
    """φ(σ) = |σ|^p sign σ (0 at σ = 0), with the p = 0.5 and p = 1 cases exact."""
    a = abs(sig)
    if p == 0.5:
        r = math.sqrt(a)
    elif p == 1.0:
        r = a
    else:
        r = a ** p
    if sig > 0:
        return r
    if sig < 0:
        return -r
    return 0.0


@njit(cache=True, inline="always")
def reference(cp, phase, i):
    """r_i (rad) of output i in the given q4-reference phase (eq. 10)."""
    return cp[CP_REF2] if (i == 2 and phase == 1) else cp[CP_REF + i]


@njit(cache=True, inline="always")
def law_exponent(cp, i):
    """p_i = 2 α_i - 1 of output i."""
    return 2.0 * cp[CP_ALPHA + i] - 1.0


@njit(cache=True, inline="always")
def sliding_acceleration(x, cp, phase, i):
    """v_i = -k_i φ(σ_i) (rad/s²) of output i at state x (eq. 9)."""
    tau = cp[CP_TAU + i]
    e = x[1 + i] - reference(cp, phase, i)
    sig = x[6 + i] + e / tau
    return -cp[CP_K + i] * signed_power(sig, law_exponent(cp, i))
