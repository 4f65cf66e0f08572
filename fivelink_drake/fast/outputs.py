"""Integrator of one controlled output's planar ODE (`control_law`), used by the multirate scheme.

In e = q - r, σ = ė + e/τ (rad, rad/s), with φ(σ) = |σ|^p sign σ:

    ė = σ - e/τ,   σ̇ = -k φ(σ) + ė/τ.

Two features set the method:

* stiffness near σ = 0 (∂σ̇/∂σ = -k p |σ|^(p-1)): steps are taken with the 5-stage, order-4,
  L-stable, stiffly accurate SDIRK method of Hairer & Wanner (γ = 1/4; `_A`, `_C`), whose
  stage equations Y = r + γΔ m f(Y) reduce to one scalar equation S + β φ(S) = ρ solved in
  closed form (`output_stage`, `stage_solve`: one square root for p = 1/2);
* a transversal zero of σ at t0 (σ ≈ σ̇0 (t - t0)) makes v = -k φ(σ) ∝ |t - t0|^p, a branch
  point that caps any method in t at O(h^(1+p)) per step near it. In u with t = t0 ± u² the
  solution is smooth again (σ ≈ ±σ̇0 u², so φ(σ) ∝ u for p = 1/2) and d/du = 2u d/dt, so the
  sub-step holding a zero is taken in u on both sides of it, and the one before a zero predicted
  within `LOOKAHEAD` sub-steps in u toward it (`sqrt_segment`, stage scaling m = 2|u|; the zero
  located by `time_to_zero`'s prediction and the secant method on the computed σ(t0), `locate_zero`).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .control_law import signed_power

# Hairer & Wanner's SDIRK4 (Solving ODEs II, Table IV.6.5): order 4, L-stable, stiffly accurate
_A = np.array([[1 / 4, 0.0, 0.0, 0.0, 0.0],
               [1 / 2, 1 / 4, 0.0, 0.0, 0.0],
               [17 / 50, -1 / 25, 1 / 4, 0.0, 0.0],
               [371 / 1360, -137 / 2720, 15 / 544, 1 / 4, 0.0],
               [25 / 24, -49 / 48, 125 / 16, -85 / 12, 1 / 4]])
_C = np.array([1 / 4, 3 / 4, 11 / 20, 1 / 2, 1.0])
_GAMMA = 1 / 4
SQRT_STEPS = 3  # SDIRK steps in u per sub-step near a zero of σ
LOOKAHEAD = 3.0  # sub-steps: a zero predicted this close ahead is approached in u
NW4 = 13  # rows of `sdirk_step4`'s work array (`outputs_substep` uses two more)
ZERO_ITERS = 12  # at most, iterations locating a zero of σ (`locate_zero`)
# s: a last correction of a zero's time this small is applied to first order (e += ė Δt), not
# integrated again: σ's branch term there, ~k |σ̇|^(1/2) Δt^(3/2), is below 1e-12 rad/s
ZERO_TOL = 1e-10


@njit(cache=True)
def _power_root(r, beta, p):
    """u ≥ 0 with u + β u^p = r (r ≥ 0, β ≥ 0, 0 < p < 1): Newton safeguarded by bisection in
    [0, min(r, (r/β)^(1/p))]."""
    lo = 0.0
    hi = r if beta == 0.0 else min(r, (r / beta) ** (1.0 / p))
    u = hi
    for _ in range(100):
        up = u ** p
        g = u + beta * up - r
        if g > 0.0:
            hi = u
        else:
            lo = u
        if hi - lo <= 1e-15 * (1.0 + r) or g == 0.0:
            break
        un = u - g / (1.0 + beta * p * up / u) if u > 0.0 else 0.5 * (lo + hi)
        u = un if lo < un < hi else 0.5 * (lo + hi)
    return u


@njit(cache=True, inline="always")
def stage_solve(r, beta, p):
    """The y with y + β φ(y) = r, β ≥ 0, p ∈ [0, 1) (unique: the left side increases in y).
    Closed form for p = 0.5 (a quadratic in √|y|), 0 and 1; else `_power_root` on u = |y|."""
    ar = abs(r)
    if p == 0.5:
        w = 2.0 * ar / (beta + math.sqrt(beta * beta + 4.0 * ar)) if ar > 0.0 else 0.0
        u = w * w
    elif p == 0.0:
        u = max(ar - beta, 0.0)
    elif p == 1.0:
        u = ar / (1.0 + beta)
    else:
        u = _power_root(ar, beta, p)
    return u if r >= 0.0 else -u


@njit(cache=True, inline="always")
def stage_constants(hg, k, tau):
    """(hg, 1/d, hg/τ², β) of a stage Y = r + hg f(Y): d = 1 + hg/τ, β = d hg k (`output_stage`)."""
    d = 1.0 + hg / tau
    return hg, 1.0 / d, hg / (tau * tau), d * hg * k


@njit(cache=True, inline="always")
def output_stage(re, rs, sc, p):
    """(E, S) = (re, rs) + hg f(E, S) with sc = `stage_constants`: E = (re + hg S)/d eliminates to
    S + β φ(S) = d rs - hg re/τ² (`stage_solve`)."""
    hg, inv_d, c2, beta = sc
    S = stage_solve(rs / inv_d - c2 * re, beta, p)
    return (re + hg * S) * inv_d, S


@njit(cache=True, inline="always")
def _stage(re, rs, i, dl, u0, sc, k, tau, p):
    """Stage i of `sdirk_step` from its explicit part (re, rs): (E, S) and the increments
    Δ g(Y) = (Y - r)/γ; sc: the stage constants in t, recomputed in u (scaling 2|u|)."""
    if u0 >= 0.0:
        sc = stage_constants(_GAMMA * abs(dl) * 2.0 * abs(u0 + _C[i] * dl), k, tau)
    E, S = output_stage(re, rs, sc, p)
    return E, S, (E - re) * (1.0 / _GAMMA), (S - rs) * (1.0 / _GAMMA)


@njit(cache=True)
def sdirk_step(e, s, dl, u0, k, tau, p):
    """One SDIRK4 step of length dl in t (u0 < 0) or in u (u0 ≥ 0: from u = u0, stage scaling
    dt/du = ±2u, used as 2|u| |dl|). Stage slopes are read back from the stage equations,
    Δ g(Y_i) = (Y_i - r_i)/γ; the last stage is the step's result."""
    A = _A
    # in u (u0 ≥ 0) every stage has its own constants (`_stage`)
    sc = stage_constants(_GAMMA * dl, k, tau) if u0 < 0.0 else (0.0, 1.0, 0.0, 0.0)
    _, _, a1, b1 = _stage(e, s, 0, dl, u0, sc, k, tau, p)
    _, _, a2, b2 = _stage(e + A[1, 0] * a1, s + A[1, 0] * b1, 1, dl, u0, sc, k, tau, p)
    _, _, a3, b3 = _stage(e + A[2, 0] * a1 + A[2, 1] * a2, s + A[2, 0] * b1 + A[2, 1] * b2, 2, dl, u0, sc, k,
                          tau, p)
    _, _, a4, b4 = _stage(e + A[3, 0] * a1 + A[3, 1] * a2 + A[3, 2] * a3,
                          s + A[3, 0] * b1 + A[3, 1] * b2 + A[3, 2] * b3, 3, dl, u0, sc, k, tau, p)
    E, S, _, _ = _stage(e + A[4, 0] * a1 + A[4, 1] * a2 + A[4, 2] * a3 + A[4, 3] * a4,
                        s + A[4, 0] * b1 + A[4, 1] * b2 + A[4, 2] * b3 + A[4, 3] * b4, 4, dl, u0, sc, k, tau, p)
    return E, S


@njit(cache=True)
def sqrt_segment(e, s, ua, ub, k, tau, p):
    """(e, σ) carried from u = ua to u = ub ≥ 0 in `SQRT_STEPS` SDIRK4 steps in u, where t = t0 + u²
    (after a zero t0, ub > ua) or t = t0 - u² (before it, ub < ua)."""
    du = (ub - ua) / SQRT_STEPS
    for j in range(SQRT_STEPS):
        e, s = sdirk_step(e, s, du, ua + j * du, k, tau, p)
    return e, s


@njit(cache=True, inline="always")
def sigma_rate(e, s, k, tau, p):
    """σ̇ = -k φ(σ) + (σ - e/τ)/τ (rad/s²)."""
    return -k * signed_power(s, p) + (s - e / tau) / tau


@njit(cache=True, inline="always")
def _x_log1p(x):
    """x + log(1 - x) for x < 1, without the cancellation at small |x| (series below 1e-2)."""
    if abs(x) < 1e-2:
        return -x * x * (0.5 + x * (1.0 / 3.0 + x * (0.25 + x * (0.2 + x / 6.0))))
    return x + math.log1p(-x)


@njit(cache=True, inline="always")
def time_to_zero(e, s, k, tau):
    """Δt (s) from the state (e, σ) to σ's zero under σ̇ = -k φ(σ) + c with p = 1/2 and
    c = ė/τ = (σ - e/τ)/τ frozen: signed (> 0: ahead, < 0: behind), NaN when that model has no
    zero. In w = √|σ| (σ's sign taken as +, a = c sign σ / k): dt = 2w dw / (c - k w), so
    Δt = (2/k) a (x + ln(1 - x)), x = w/a, for a < 0 (ahead) or a > w (behind; 2w/k at a = 0);
    exact for constant c, so Newton's iterates on it converge fast both where σ reaches zero in
    finite time (|σ| ∝ (t0 - t)², c → 0) and where it crosses it (σ ∝ c (t - t0))."""
    g = 1.0 if s > 0.0 else -1.0
    w = math.sqrt(abs(s))
    a = g * (s - e / tau) / (tau * k)
    if a == 0.0:
        return 2.0 * w / k
    x = w / a
    if x >= 1.0:  # 0 < a <= w: σ settles at (c/k)² on its side, no zero
        return math.nan
    return 2.0 * a * _x_log1p(x) / k


@njit(cache=True, inline="always")
def _zero_step(e, s, k, tau, p):
    """The Newton-type correction (s) toward σ's zero from (e, σ): `time_to_zero` for p = 1/2 where
    it has a zero, else Newton's -σ/σ̇ (NaN if σ̇ = 0)."""
    if p == 0.5:
        dt = time_to_zero(e, s, k, tau)
        if math.isfinite(dt):
            return dt
    rate = sigma_rate(e, s, k, tau, p)
    return -s / rate if rate != 0.0 else math.nan


@njit(cache=True)
def locate_zero(e, s, lo, hi, t0, k, tau, p):
    """(t0, e(t0)) of the zero of σ in (lo, hi) (s, from the state (e, σ); σ keeps its sign at lo
    and has the opposite one at hi): from t0, or `time_to_zero`'s prediction from the start when
    that lies in the bracket, by one `_zero_step` at σ(t0) and then the secant method on the
    computed σ(t0) (whose slope differs from σ̇'s by a few % at this sub-step size, which would cap
    Newton's convergence at that ratio per iteration), each σ(t0) reached in u toward t0
    (`sqrt_segment`), kept in the bracket (bisection otherwise)."""
    guess = _zero_step(e, s, k, tau, p) if p == 0.5 else math.nan  # (e, σ) is at time 0
    if lo < guess < hi:
        t0 = guess
    ez = e
    tp = sp = math.nan
    for _ in range(ZERO_ITERS):
        ez, sz = sqrt_segment(e, s, math.sqrt(t0), 0.0, k, tau, p)
        if (sz > 0.0) == (s > 0.0):
            lo = t0
        else:
            hi = t0
        slope = (sz - sp) / (t0 - tp)  # the secant of the computed σ(t0): NaN on the first trial
        if sz == 0.0:
            tn = t0
        elif slope * s < 0.0:  # σ(t0) falls toward the zero along the secant
            tn = t0 - sz / slope
        else:
            tn = t0 + _zero_step(ez, sz, k, tau, p)
        tp, sp = t0, sz
        if not (lo < tn < hi):
            tn = 0.5 * (lo + hi)
        if abs(tn - t0) <= 1e-13 * hi or sz == 0.0:
            break
        if abs(tn - t0) <= ZERO_TOL:  # applied to first order, not integrated again (ZERO_TOL)
            return tn, ez + (tn - t0) * (sz - ez / tau)
        t0 = tn
    return t0, ez


@njit(cache=True)
def _zero_ahead(e, s, h, en, sn, k, tau, p):
    """The time (s, from the sub-step's start) of a zero of σ within `LOOKAHEAD` sub-steps after a
    plain sub-step of size h that ended at (en, sn) with σ's sign unchanged, or -1 if none: a zero
    predicted by σ/σ̇ is bracketed by a probe in u at 1.5 times the prediction, then located."""
    rate = sigma_rate(en, sn, k, tau, p)
    if sn * rate >= 0.0 or -sn / rate > LOOKAHEAD * h:
        return -1.0
    probe = h - 1.5 * sn / rate
    _, sp = sqrt_segment(e, s, math.sqrt(probe), 0.0, k, tau, p)
    if (sp > 0.0) == (s > 0.0):
        return -1.0
    t0, _ = locate_zero(e, s, h, probe, h - sn / rate, k, tau, p)
    return t0


@njit(cache=True)
def output_substep(e, s, en, sn, h, k, tau, p):
    """(e, σ) after a sub-step of size h given its plain SDIRK4 result (en, sn): in u through a
    zero of σ inside it, or toward one just ahead, else (en, sn)."""
    if s == 0.0:
        return en, sn
    if (sn > 0.0) != (s > 0.0):
        t0, ez = locate_zero(e, s, 0.0, h, h * s / (s - sn), k, tau, p)
        return sqrt_segment(ez, 0.0, 0.0, math.sqrt(h - t0), k, tau, p)
    t0 = _zero_ahead(e, s, h, en, sn, k, tau, p)
    if t0 > h:
        return sqrt_segment(e, s, math.sqrt(t0), math.sqrt(t0 - h), k, tau, p)
    return en, sn


@njit(cache=True)
def outputs_substep(e, s, h, k, tau, p, W):
    """All four outputs (arrays (4): e, σ, k, τ, p) over a sub-step of size h, in place: the plain
    SDIRK4 steps together (`sdirk_step4` when every p = 1/2), then `output_substep`."""
    E = W[NW4]
    S = W[NW4 + 1]
    if p[0] == 0.5 and p[1] == 0.5 and p[2] == 0.5 and p[3] == 0.5:
        sdirk_step4(e, s, h, k, tau, E, S, W)
    else:
        for i in range(4):
            E[i], S[i] = sdirk_step(e[i], s[i], h, -1.0, k[i], tau[i], p[i])
    for i in range(4):
        e[i], s[i] = output_substep(e[i], s[i], E[i], S[i], h, k[i], tau[i], p[i])


@njit(cache=True, inline="always")
def _root_half(rho, beta):
    """`stage_solve` for p = 1/2 without branches (β > 0): y = sign(ρ) w², w = 2|ρ|/(β + √(β² + 4|ρ|))."""
    ar = abs(rho)
    w = 2.0 * ar / (beta + math.sqrt(beta * beta + 4.0 * ar))
    return math.copysign(w * w, rho)


@njit(cache=True)
def sdirk_step4(e, s, dl, k, tau, E, S, W):
    """`sdirk_step` in t for the four outputs at once, all with p = 1/2 and branch-free, so the
    four independent stage chains overlap: e, s, k, tau (4) in, E, S (4) out; W (NW4, 4) work
    (rows: 1/d, hg/τ², β, then the stages' increments Δ g = (Y - r)/γ of e and of σ)."""
    hg = _GAMMA * dl
    for i in range(4):
        d = 1.0 + hg / tau[i]
        W[0, i] = 1.0 / d
        W[1, i] = hg / (tau[i] * tau[i])
        W[2, i] = d * hg * k[i]
    for st in range(5):
        for i in range(4):
            re = e[i]
            rs = s[i]
            for j in range(st):
                re += _A[st, j] * W[3 + j, i]
                rs += _A[st, j] * W[8 + j, i]
            Si = _root_half(rs / W[0, i] - W[1, i] * re, W[2, i])
            Ei = (re + hg * Si) * W[0, i]
            W[3 + st, i] = (Ei - re) * (1.0 / _GAMMA)
            W[8 + st, i] = (Si - rs) * (1.0 / _GAMMA)
            E[i] = Ei
            S[i] = Si
