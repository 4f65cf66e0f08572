"""The closed loop of eqs. 2, 4–10: ẋ of the walker under the computed-torque sliding-mode law.

The computed torque makes q̈c = v exactly (`control_law`), so q̈2..q̈5 = v and q̈1 comes from
the unactuated (q5) row of D q̈ + H = B u, which is the angular-momentum balance about the
stance pin: q̈1 = -(H_5 + Σ_{k≥2} D_5k v_k) / D_51. The torque (diagnostics) is then
u = (D q̈ + H)[:4] — algebraically the same u as (S D⁻¹ B)⁻¹ (v + S D⁻¹ H).

The same row in momentum form drives the multirate integrator (`zero_dynamics`): the
angular momentum about the stance pin L = ∂T/∂q̇5 = Σ_j m_j φ̇_j, m_j = Σ_i M_ij (T does not
depend on q5), obeys L̇ = -∂V/∂q5 = g Σ_j b_j sin φ_j, a function of q alone, so

    q̇1 = (L - Σ_j m_j φ̇'_j) / (m_0 + m_1),   L̇ = g Σ_j b_j sin φ_j,

with φ̇' = φ̇ at q̇1 = 0 (only φ_0 and φ_1 contain q1). Given qc(t), q̇c(t) this is a smooth
2-dimensional ODE in (q1, L): v does not enter it.

Actuator saturation (`closed_loop_sat`, the controller's torque_limit): u is the computed
torque above, clipped to [-limit, limit] per joint, and the robot moves under the clipped u:
D q̈ + H = B u_c, i.e. q̈ = q̈_ct + D⁻¹ B (u_c - u) with q̈_ct the computed-torque accelerations
(B = [I4; 0]: u acts on q1..q4, q5 is unactuated). While no torque is clipped this is
`closed_loop` itself, bit for bit; once one is, q̈c ≠ v and the outputs no longer decouple.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .control_law import sliding_acceleration, torque_limit
from .dynamics import K_A, K_B, K_G, K_MTOT, link_omega, link_trig


@njit(cache=True, inline="always")
def _unactuated_qdd1(K, s, c, w2, pk):
    """q̈1 from the unactuated row Σ_i (M φ̈ + h + G)_i = 0 with φ̈ = pk + q̈1 [1, 1, 0, 0, 0]
    (pk: φ̈ at q̈1 = 0; uses a_ij = a_ji, cos symmetric, sin antisymmetric)."""
    g = K[K_G]
    rest = 0.0   # Σ_i (M φ̈_known + h + G)_i
    wsum0 = K[K_A] + K[K_A + 6]  # Σ_i (M[i,0] + M[i,1]) (diagonal parts)
    for i in range(5):
        rest += K[K_A + 6 * i] * pk[i] - g * K[K_B + i] * s[i]
        for j in range(i + 1, 5):
            a = K[K_A + 5 * i + j]
            cij = c[i] * c[j] + s[i] * s[j]
            sij = s[i] * c[j] - c[i] * s[j]
            rest += a * (cij * (pk[i] + pk[j]) + sij * (w2[j] - w2[i]))
            if i < 2:
                wsum0 += a * cij  # M[j,i] for i in {0, 1}
                if j < 2:
                    wsum0 += a * cij  # M[0,1] counted in both columns
            elif j < 2:
                wsum0 += a * cij
    return -rest / wsum0


@njit(cache=True, inline="always")
def _decoupled(x, s, c, K, cp, phase, xd):
    """ẋ under the computed torque (q̈c = v, q̈1 from the unactuated row) into xd, (s, c) the
    links' `link_trig(x)`; returns (w, w², φ̈) of the links for the torque and the ground
    reaction."""
    v0 = sliding_acceleration(x, cp, phase, 0)
    v1 = sliding_acceleration(x, cp, phase, 1)
    v2 = sliding_acceleration(x, cp, phase, 2)
    v3 = sliding_acceleration(x, cp, phase, 3)
    w = link_omega(x)
    # known part of φ̈ (with q̈1 = 0) and its q̈1 direction [1, 1, 0, 0, 0]
    pk = (v1 + v3, v3, v3, v0 + v3, v0 + v2 + v3)
    w2 = (w[0] * w[0], w[1] * w[1], w[2] * w[2], w[3] * w[3], w[4] * w[4])
    qdd1 = _unactuated_qdd1(K, s, c, w2, pk)
    for i in range(5):
        xd[i] = x[5 + i]
    xd[5] = qdd1
    xd[6] = v0
    xd[7] = v1
    xd[8] = v2
    xd[9] = v3
    return w, w2, (pk[0] + qdd1, pk[1] + qdd1, pk[2], pk[3], pk[4])


@njit(cache=True)
def closed_loop(x, K, cp, phase, xd, aux, want_aux):
    """ẋ of the closed loop (eqs. 2, 4–10) at x for the q4-reference phase, into xd (10).

    If want_aux: aux[0:4] = u (N m), aux[4:6] = ground reaction (Fx, Fz) on the stance foot (N).
    """
    s, c = link_trig(x)
    closed_loop_trig(x, s, c, K, cp, phase, xd, aux, want_aux)


@njit(cache=True)
def closed_loop_trig(x, s, c, K, cp, phase, xd, aux, want_aux):
    """`closed_loop` given (s, c) = `link_trig(x)` (a swing phase's cached terms, `state_trig`)."""
    w, w2, pdd = _decoupled(x, s, c, K, cp, phase, xd)
    if want_aux:
        _torque_and_reaction(K, s, c, w, w2, pdd, aux)


@njit(cache=True, inline="always")
def _m(K, s, c, i, j):
    """M_ij = a_ij cos(φ_i - φ_j) of the mass matrix in absolute angles."""
    return K[K_A + 5 * i + j] * (c[i] * c[j] + s[i] * s[j])


@njit(cache=True)
def _phi_mass_solve(K, s, c, b0, b1, b2, b3, b4):
    """M⁻¹ b (a 5-tuple) for the mass matrix M(φ) in absolute angles (symmetric positive
    definite), by an unrolled Cholesky factorisation (no allocation)."""
    l00 = math.sqrt(_m(K, s, c, 0, 0))
    l10 = _m(K, s, c, 1, 0) / l00
    l20 = _m(K, s, c, 2, 0) / l00
    l30 = _m(K, s, c, 3, 0) / l00
    l40 = _m(K, s, c, 4, 0) / l00
    l11 = math.sqrt(_m(K, s, c, 1, 1) - l10 * l10)
    l21 = (_m(K, s, c, 2, 1) - l20 * l10) / l11
    l31 = (_m(K, s, c, 3, 1) - l30 * l10) / l11
    l41 = (_m(K, s, c, 4, 1) - l40 * l10) / l11
    l22 = math.sqrt(_m(K, s, c, 2, 2) - l20 * l20 - l21 * l21)
    l32 = (_m(K, s, c, 3, 2) - l30 * l20 - l31 * l21) / l22
    l42 = (_m(K, s, c, 4, 2) - l40 * l20 - l41 * l21) / l22
    l33 = math.sqrt(_m(K, s, c, 3, 3) - l30 * l30 - l31 * l31 - l32 * l32)
    l43 = (_m(K, s, c, 4, 3) - l40 * l30 - l41 * l31 - l42 * l32) / l33
    l44 = math.sqrt(_m(K, s, c, 4, 4) - l40 * l40 - l41 * l41 - l42 * l42 - l43 * l43)
    y0 = b0 / l00
    y1 = (b1 - l10 * y0) / l11
    y2 = (b2 - l20 * y0 - l21 * y1) / l22
    y3 = (b3 - l30 * y0 - l31 * y1 - l32 * y2) / l33
    y4 = (b4 - l40 * y0 - l41 * y1 - l42 * y2 - l43 * y3) / l44
    z4 = y4 / l44
    z3 = (y3 - l43 * z4) / l33
    z2 = (y2 - l32 * z3 - l42 * z4) / l22
    z1 = (y1 - l21 * z2 - l31 * z3 - l41 * z4) / l11
    z0 = (y0 - l10 * z1 - l20 * z2 - l30 * z3 - l40 * z4) / l00
    return z0, z1, z2, z3, z4


@njit(cache=True)
def _reaction(K, s, c, w, pdd):
    """The stance foot's ground reaction (Fx, Fz) = m_tot (g e_z + r̈_com) (N) at φ̈ = pdd."""
    g = K[K_G]
    fx = 0.0
    fz = K[K_MTOT] * g
    for j in range(5):
        b = K[K_B + j]
        fx += b * (-c[j] * pdd[j] + s[j] * w[j] * w[j])
        fz += b * (-s[j] * pdd[j] - c[j] * w[j] * w[j])
    return fx, fz


@njit(cache=True, inline="always")
def _torque(K, s, c, w2, pdd):
    """u = (D q̈ + H)[:4] (N m, a 4-tuple) at φ̈ = pdd (rows 0, 1, 3, 4 of τ_φ; no allocation)."""
    g = K[K_G]
    t0 = t1 = t3 = t4 = 0.0
    for i in (0, 1, 3, 4):
        acc = -g * K[K_B + i] * s[i]
        for j in range(5):
            a = K[K_A + 5 * i + j]
            acc += a * ((c[i] * c[j] + s[i] * s[j]) * pdd[j] + (s[i] * c[j] - c[i] * s[j]) * w2[j])
        if i == 0:
            t0 = acc
        elif i == 1:
            t1 = acc
        elif i == 3:
            t3 = acc
        else:
            t4 = acc
    return t0 + t1, t3 + t4, t0, t4


@njit(cache=True)
def _torque_and_reaction(K, s, c, w, w2, pdd, aux):
    """aux[0:4] = u = (D q̈ + H)[:4] (N m) via τ_φ = M φ̈ + h + G (`_torque`), aux[4:6] = the
    stance foot's ground reaction (Fx, Fz) = m_tot (g e_z + r̈_com) (N, `_reaction`), at φ̈ = pdd."""
    aux[0], aux[1], aux[2], aux[3] = _torque(K, s, c, w2, pdd)
    aux[4], aux[5] = _reaction(K, s, c, w, pdd)


@njit(cache=True, inline="always")
def _clip(u, lim):
    """(u clipped to [-lim, lim], the change)."""
    if u > lim:
        return lim, lim - u
    if u < -lim:
        return -lim, -lim - u
    return u, 0.0


@njit(cache=True)
def closed_loop_sat(x, K, cp, phase, xd, aux, want_aux):
    """`closed_loop` with the torque saturated at the controller's torque_limit (module
    docstring): ẋ into xd, the applied (clipped) u into aux[0:4] and, if want_aux, the ground
    reaction under it into aux[4:6]. While no torque is clipped, xd is `closed_loop`'s bit for
    bit. A clipped torque moves q̈ by D⁻¹ B Δu, solved in absolute angles: Δφ̈ = M⁻¹ τ_φ with
    Aᵀ τ_φ = B Δu (A = `dynamics.ABS`)."""
    s, c = link_trig(x)
    w, w2, pdd = _decoupled(x, s, c, K, cp, phase, xd)
    u0, u1, u2, u3 = _torque(K, s, c, w2, pdd)
    lim = torque_limit(cp)
    aux[0], d0 = _clip(u0, lim)
    aux[1], d1 = _clip(u1, lim)
    aux[2], d2 = _clip(u2, lim)
    aux[3], d3 = _clip(u3, lim)
    if d0 != 0.0 or d1 != 0.0 or d2 != 0.0 or d3 != 0.0:
        # τ_φ with Aᵀ τ_φ = [Δu1..Δu4, 0]: q1 → φ0 + φ1, q2 → φ3 + φ4, q3 → φ0, q4 → φ4, q5 → all
        e0, e1, e2, e3, e4 = _phi_mass_solve(K, s, c, d2, d0 - d2, -(d0 + d1), d1 - d3, d3)
        # Δq̈ = A⁻¹ Δφ̈: q5 = φ2, q1 = φ1 - φ2, q3 = φ0 - φ1, q2 = φ3 - φ2, q4 = φ4 - φ3
        xd[5] += e1 - e2
        xd[6] += e3 - e2
        xd[7] += e0 - e1
        xd[8] += e4 - e3
        xd[9] += e2
        a1, a2, a3, a4, a5 = xd[5], xd[6], xd[7], xd[8], xd[9]
        pdd = (a5 + a1 + a3, a5 + a1, a5, a5 + a2, a5 + a2 + a4)
    if want_aux:
        aux[4], aux[5] = _reaction(K, s, c, w, pdd)


@njit(cache=True)
def closed_loop_sat_rhs(x, K, cp, phase):
    """Allocating ẋ of `closed_loop_sat` (for scipy references and tests)."""
    xd = np.empty(10)
    aux = np.empty(6)
    closed_loop_sat(x, K, cp, phase, xd, aux, False)
    return xd


@njit(cache=True)
def closed_loop_sat_aux(x, K, cp, phase):
    """(applied u (4), ground reaction (2)) at x under `closed_loop_sat`."""
    xd = np.empty(10)
    aux = np.empty(6)
    closed_loop_sat(x, K, cp, phase, xd, aux, True)
    return aux[:4].copy(), aux[4:6].copy()


@njit(cache=True)
def closed_loop_rhs(x, K, cp, phase):
    """Allocating ẋ (for scipy references and tests)."""
    xd = np.empty(10)
    aux = np.empty(6)
    closed_loop(x, K, cp, phase, xd, aux, False)
    return xd


@njit(cache=True)
def closed_loop_aux(x, K, cp, phase):
    """(u (4), ground reaction (2)) at x."""
    xd = np.empty(10)
    aux = np.empty(6)
    closed_loop(x, K, cp, phase, xd, aux, True)
    return aux[:4].copy(), aux[4:6].copy()


# --- zero dynamics in momentum form (module docstring) --------------------------------------------
@njit(cache=True, inline="always")
def _momentum_split(x, K, s, c):
    """(Σ_j m_j φ̇'_j, m_0 + m_1) at x: L = first + second · q̇1 (kg m²/s, kg m²)."""
    wp = (x[9] + x[7], x[9], x[9], x[9] + x[6], x[9] + x[6] + x[8])
    known = 0.0
    d1 = 0.0
    for j in range(5):
        cs = 0.0
        ss = 0.0
        for i in range(5):
            a = K[K_A + 5 * i + j]
            cs += a * c[i]
            ss += a * s[i]
        mj = c[j] * cs + s[j] * ss
        known += mj * wp[j]
        if j < 2:
            d1 += mj
    return known, d1


@njit(cache=True, inline="always")
def _gravity_torque(K, s):
    """L̇ = -∂V/∂q5 = g Σ_j b_j sin φ_j (N m), the gravity torque about the stance pin."""
    torque = 0.0
    for j in range(5):
        torque += K[K_B + j] * s[j]
    return K[K_G] * torque


@njit(cache=True)
def pin_momentum(x, K):
    """(L kg m²/s, L̇ N m) at state x: L = ∂T/∂q̇5, the angular momentum about the stance pin."""
    s, c = link_trig(x)
    known, d1 = _momentum_split(x, K, s, c)
    return known + d1 * x[5], _gravity_torque(K, s)


@njit(cache=True)
def zero_dynamics(x, L, K):
    """(q̇1 rad/s, L̇ N m) of the zero dynamics at q = x[:5], q̇c = x[6:10] and momentum L
    (x[5] is not read)."""
    s, c = link_trig(x)
    qd1, grav, _, _ = zero_dynamics_terms(x, L, K, s, c)
    return qd1, grav


@njit(cache=True, inline="always")
def zero_dynamics_terms(x, L, K, s, c):
    """`zero_dynamics` given (s, c) = `link_trig(x)`: (q̇1, L̇, Σ_j m_j φ̇'_j, m_0 + m_1), the last
    two those of `pin_momentum` at a state with these q, q̇c."""
    known, d1 = _momentum_split(x, K, s, c)
    return (L - known) / d1, _gravity_torque(K, s), known, d1


# --- a state's terms, carried from one call to the next within a swing phase (`fast.step`) ---------
NTERMS = 14  # [sin φ (5), cos φ (5), Σ_j m_j φ̇'_j, m_0 + m_1, L̇, valid (1.0) or not (0.0)]
_T_KNOWN, _T_D1, _T_GRAV, _T_VALID = 10, 11, 12, 13


@njit(cache=True, inline="always")
def store_terms(tc, s, c, known, d1, grav):
    """Record a state's `link_trig` and `pin_momentum` terms in tc (NTERMS), marked valid."""
    for j in range(5):
        tc[j] = s[j]
        tc[5 + j] = c[j]
    tc[_T_KNOWN] = known
    tc[_T_D1] = d1
    tc[_T_GRAV] = grav
    tc[_T_VALID] = 1.0


@njit(cache=True, inline="always")
def forget_terms(tc):
    """Mark tc as holding no state's terms."""
    tc[_T_VALID] = 0.0


@njit(cache=True, inline="always")
def no_terms():
    """A terms array (NTERMS) that holds no state's terms."""
    tc = np.empty(NTERMS)
    forget_terms(tc)
    return tc


@njit(cache=True, inline="always")
def state_trig(x, tc):
    """`link_trig(x)`, read from tc when it holds x's terms (the same numbers, not computed again)."""
    if tc[_T_VALID] == 1.0:
        return (tc[0], tc[1], tc[2], tc[3], tc[4]), (tc[5], tc[6], tc[7], tc[8], tc[9])
    return link_trig(x)


@njit(cache=True, inline="always")
def pin_momentum_terms(x, K, tc):
    """`pin_momentum(x, K)`, from tc's terms when it holds x's (`store_terms`)."""
    if tc[_T_VALID] == 1.0:
        return tc[_T_KNOWN] + tc[_T_D1] * x[5], tc[_T_GRAV]
    return pin_momentum(x, K)
