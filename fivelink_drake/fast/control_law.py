"""The sliding-mode law of eqs. 7–10 for the controlled outputs qc = [q2, q3, q4, q5].

For output i (0..3 ↔ q2..q5) with reference r_i (rad), time constant τ_i (s), gain k_i and
exponent α_i:

    e_i = q_{i+2} - r_i,   σ_i = ė_i + e_i / τ_i,   v_i = -k_i |σ_i|^(2α_i - 1) sign σ_i,

and the computed torque makes q̈c = v exactly (`closed_loop`). The references are piecewise
constant: r_2 (q4) is q4_ref1 in phase 0 and q4_ref2 in phase 1 (eq. 10; the latch rule is the
controller's q4_switch, `q4_switch`: q2 ≥ q1 by default, or the swing foot passing the stance
foot). While no torque is clipped (`torque_limit`; always without a limit) each output is an
independent planar ODE in (e, σ):

    ė = σ - e/τ,   σ̇ = v(σ) + ė/τ = -k φ(σ) + (σ - e/τ)/τ,   φ(σ) = |σ|^p sign σ, p = 2α - 1,

stiff near σ = 0 (∂v/∂σ = -k p |σ|^(p-1) → -∞ for p < 1), cheap, and free of the robot's
dynamics. `implicit_stage` solves the implicit-Euler-type stage of that ODE in closed form
(used by the multirate integrator, `fast.integrate`).

Layout cp (NCP = 19): `ControllerParams.as_array()` = [q_ref(4), q4_ref2, tau(4), k(4), alpha(4),
q4_switch code, torque_limit]: entry CP_SWITCH (17) is `SWITCH_Q2_LT_Q1` (0, the default) or
`SWITCH_FOOT_PASSES` (1, `ControllerParams.Q4_SWITCHES`), entry CP_TLIM (18) the actuator
limit in N m (inf: none; `fast.closed_loop.closed_loop_sat`, `fast.step`). The first
NCP_BASE = 17 entries are the layout from before the options existed (what the provenance
digests hash for controllers with default options); a shorter cp (17 entries) reads as the
default options.
"""
from __future__ import annotations

import math

from numba import njit

NCP = 19
NCP_BASE = 17
CP_REF, CP_REF2, CP_TAU, CP_K, CP_ALPHA, CP_SWITCH, CP_TLIM = 0, 4, 5, 9, 13, 17, 18
SWITCH_Q2_LT_Q1, SWITCH_FOOT_PASSES = 0, 1


@njit(cache=True, inline="always")
def q4_switch(cp):
    """The q4-reference latch rule of cp: `SWITCH_Q2_LT_Q1` or `SWITCH_FOOT_PASSES`."""
    if cp.shape[0] > CP_SWITCH and cp[CP_SWITCH] == 1.0:
        return SWITCH_FOOT_PASSES
    return SWITCH_Q2_LT_Q1


@njit(cache=True, inline="always")
def torque_limit(cp):
    """The actuator limit of cp (N m; inf: none)."""
    return cp[CP_TLIM] if cp.shape[0] > CP_TLIM else math.inf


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
