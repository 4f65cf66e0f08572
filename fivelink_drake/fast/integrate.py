"""Integrators of the swing phase and the location of events on their discrete solutions.

Two methods advance a state x (10: q, q̇ in rad, rad/s) by a step h at fixed phase:

* `RK4` (method 0): classical RK4 on the full closed loop ẋ = f(x) (`closed_loop`), 4
  evaluations per step (k1 supplied by the caller, who samples the diagnostics there). The
  |σ|^(2α-1) law is stiff near σ = 0 (∂v/∂σ = -k p |σ|^(p-1)), beyond RK4's stability bound,
  so RK4 chatters on the sliding surfaces and its error falls erratically, roughly as h².
* `MULTIRATE` (method 1): the four controlled outputs and the zero dynamics apart, using
  that the computed torque decouples them exactly (`control_law`, `closed_loop`):
  - each output's planar (e, σ) ODE, ė = σ - e/τ, σ̇ = -k φ(σ) + ė/τ, by `MR_SUBSTEPS` (2)
    sub-steps of the 2-stage, L-stable, stiffly accurate SDIRK method (γ = 1 - 1/√2;
    Y1 = y0 + γh f(Y1), y1 = Y2 = y0 + (1-γ)h f(Y1) + γh f(Y2)), each stage solved in
    closed form (`stage_solve`): no chattering, two square roots per output and sub-step;
  - the zero dynamics (q1, L) of `closed_loop.zero_dynamics` (L the angular momentum about
    the stance pin; q̇1 = (L - Σ m_j φ̇'_j)/(m_0 + m_1), L̇ = g Σ b_j sin φ_j) by classical
    RK4 with the step h, reading qc, q̇c at t, t + h/2 and t + h from the outputs' sub-steps
    (v does not enter it, so it is smooth); q̇1 at the step's end from L.
  5 evaluations of the robot's terms per step (L, L̇ at the start, 3 RK4 stages, q̇1 at the
  end), each cheaper than one of `closed_loop`.

Events: a guard (`guards`) that goes from > 0 to <= 0 over a step is located by the Illinois
method on the re-integrated step of size θh, bracket ≤ `EVENT_TOL` s, so the event sits on
the discrete solution of the chosen method; for MULTIRATE the first two trial points are the
root of the guard along the cubic Hermite interpolant of q between the step's ends, ±0.4
`EVENT_TOL`, which usually closes the bracket at once.
"""
from __future__ import annotations

import math

from numba import njit

from .closed_loop import closed_loop, pin_momentum, zero_dynamics
from .control_law import CP_K, CP_TAU, law_exponent, reference
from .guards import guards_h

RK4, MULTIRATE = 0, 1
METHODS = ("rk4", "multirate")
MR_SUBSTEPS = 2  # SDIRK sub-steps of the controlled outputs per zero-dynamics RK4 step (even)
SDIRK_GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
EVENT_TOL = 1e-10  # s, width of the bracket an event is located in
NWORK = 6  # rows (10 each) of the work array `ws` of `advance`


# --- classical RK4 on the full closed loop --------------------------------------------------------
@njit(cache=True)
def rk4(x, h, K, cp, phase, out, k1, k2, k3, k4, tmp, aux):
    """One classical RK4 step of size h from x into out, k1 = ẋ(x) given (3 evaluations;
    k2..k4, tmp: work arrays)."""
    for i in range(10):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    closed_loop(tmp, K, cp, phase, k2, aux, False)
    for i in range(10):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    closed_loop(tmp, K, cp, phase, k3, aux, False)
    for i in range(10):
        tmp[i] = x[i] + h * k3[i]
    closed_loop(tmp, K, cp, phase, k4, aux, False)
    for i in range(10):
        out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


# --- multirate: the controlled outputs --------------------------------------------------------------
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
    """The y with y + β φ(y) = r, φ(y) = |y|^p sign y, β ≥ 0, p ∈ [0, 1) (unique: the left
    side increases in y). Closed form for p = 0.5 (a quadratic in √|y|), 0 and 1; else
    `_power_root` on u = |y|."""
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
def output_stage(re, rs, hg, k, tau, p):
    """(E, S) with (E, S) = (re, rs) + hg f(E, S) for the output ODE ė = σ - e/τ,
    σ̇ = -k φ(σ) + ė/τ: E = (re + hg S)/d, d = 1 + hg/τ, eliminates to
    S + d hg k φ(S) = d rs - hg re/τ² (`stage_solve`)."""
    d = 1.0 + hg / tau
    S = stage_solve(d * rs - hg * re / (tau * tau), d * hg * k, p)
    return (re + hg * S) / d, S


@njit(cache=True, inline="always")
def sdirk_substep(e, s, h, k, tau, p):
    """One step of size h of the L-stable 2-stage SDIRK method on an output's (e, σ); the first
    stage's slope is read back from its stage equation, f(Y1) = (Y1 - y0)/(γh)."""
    hg = SDIRK_GAMMA * h
    e1, s1 = output_stage(e, s, hg, k, tau, p)
    c = (1.0 - SDIRK_GAMMA) / SDIRK_GAMMA
    return output_stage(e + c * (e1 - e), s + c * (s1 - s), hg, k, tau, p)


@njit(cache=True)
def advance_outputs(x, h, cp, phase, mid, out):
    """qc, q̇c of the four outputs after h/2 (into mid[1:5], mid[6:10]) and h (into out) from x,
    `MR_SUBSTEPS` SDIRK sub-steps of h/MR_SUBSTEPS each."""
    hs = h / MR_SUBSTEPS
    for i in range(4):
        tau, k, p = cp[CP_TAU + i], cp[CP_K + i], law_exponent(cp, i)
        ref = reference(cp, phase, i)
        e = x[1 + i] - ref
        s = x[6 + i] + e / tau
        for j in range(MR_SUBSTEPS):
            e, s = sdirk_substep(e, s, hs, k, tau, p)
            if 2 * (j + 1) == MR_SUBSTEPS:
                mid[1 + i] = ref + e
                mid[6 + i] = s - e / tau
        out[1 + i] = ref + e
        out[6 + i] = s - e / tau


# --- multirate: the zero dynamics -----------------------------------------------------------------
@njit(cache=True)
def multirate(x, h, K, cp, phase, out, mid):
    """One MULTIRATE step of size h from x into out (module docstring); mid: work (10)."""
    advance_outputs(x, h, cp, phase, mid, out)
    q0 = x[0]
    L0, b1 = pin_momentum(x, K)
    a1 = x[5]
    mid[0] = q0 + 0.5 * h * a1
    a2, b2 = zero_dynamics(mid, L0 + 0.5 * h * b1, K)
    mid[0] = q0 + 0.5 * h * a2
    a3, b3 = zero_dynamics(mid, L0 + 0.5 * h * b2, K)
    out[0] = q0 + h * a3
    a4, b4 = zero_dynamics(out, L0 + h * b3, K)
    out[0] = q0 + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    L1 = L0 + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    out[5] = zero_dynamics(out, L1, K)[0]


# --- dispatch ---------------------------------------------------------------------------------------
@njit(cache=True)
def advance(method, x, h, K, cp, phase, out, ws, aux):
    """One step of `method` of size h from x into out; ws (NWORK, 10) work rows, ws[0] = ẋ(x)
    given (RK4's k1). Returns the evaluations of the robot's terms it made."""
    if method == RK4:
        rk4(x, h, K, cp, phase, out, ws[0], ws[1], ws[2], ws[3], ws[4], aux)
        return 3
    multirate(x, h, K, cp, phase, out, ws[5])
    return 5


# --- event location -------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _regula_falsi(lo, hi, glo, ghi, minw):
    """The Illinois trial θ in (lo, hi), kept ≥ minw from both ends."""
    th = (lo * ghi - hi * glo) / (ghi - glo)
    if not (th > lo and th < hi):
        th = 0.5 * (lo + hi)
    if th - lo < minw:
        th = lo + minw
    if hi - th < minw:
        th = hi - minw
    return th


@njit(cache=True, inline="always")
def _illinois_update(th, gth, lo, hi, glo, ghi, side):
    """The bracket (lo, hi, glo, ghi, side) after g(θ) = gth: g(lo) > 0 ≥ g(hi); the end kept
    twice in a row has its value halved (Illinois)."""
    if gth > 0.0:
        lo = th; glo = gth
        if side == -1:
            ghi *= 0.5
        side = -1
    else:
        hi = th; ghi = gth
        if side == 1:
            glo *= 0.5
        side = 1
    return lo, hi, glo, ghi, side


@njit(cache=True)
def hermite_positions(x0, x1, h, th, out):
    """q at θ h along the cubic Hermite interpolant of (q, q̇) at x0 (θ = 0) and x1 (θ = 1),
    into out[:5] (rad)."""
    t2 = th * th
    t3 = t2 * th
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = t3 - 2.0 * t2 + th
    h01 = 3.0 * t2 - 2.0 * t3
    h11 = t3 - t2
    for i in range(5):
        out[i] = h00 * x0[i] + h10 * h * x0[5 + i] + h01 * x1[i] + h11 * h * x1[5 + i]


@njit(cache=True)
def interpolated_root(gi, x0, x1, h, g0, g1, K, tan_s, gx, gc0, ST, phase, armed, xs, gs):
    """θ of guard gi's crossing along `hermite_positions` (g0 > 0 at θ = 0, g1 <= 0 at 1),
    to 1e-3 `EVENT_TOL` s by the Illinois method (guard evaluations only)."""
    lo = 0.0; hi = 1.0; glo = g0; ghi = g1
    side = 0
    minw = 5e-4 * EVENT_TOL / h
    for _ in range(100):
        if (hi - lo) * h <= 1e-3 * EVENT_TOL:
            break
        th = _regula_falsi(lo, hi, glo, ghi, minw)
        hermite_positions(x0, x1, h, th, xs)
        guards_h(xs, K, tan_s, gx, gc0, ST, phase, armed, gs)
        lo, hi, glo, ghi, side = _illinois_update(th, gs[gi], lo, hi, glo, ghi, side)
    return hi


@njit(cache=True)
def locate(gi, method, x, xn, hs, g0, g1, best, K, cp, tan_s, gx, gc0, ST, phase, armed, xs, gs, ws, aux):
    """(θ, evaluations): guard gi's crossing in the step x → xn of size hs on the discrete solution
    (module docstring), θ the bracket's end with g <= 0; θ ≥ best is not refined (a later
    root than one found already). xs (10), gs (NG): work."""
    lo = 0.0; hi = 1.0; glo = g0; ghi = g1
    side = 0
    nrhs = 0
    minw = 0.5 * EVENT_TOL / hs
    hint = -1.0
    trials = 0
    if method == MULTIRATE:
        hint = interpolated_root(gi, x, xn, hs, g0, g1, K, tan_s, gx, gc0, ST, phase, armed, ws[4], gs)
        if (hint - best) * hs > 1e-6:
            return 2.0, 0
    it = 0
    while (hi - lo) * hs > EVENT_TOL and it < 100:
        it += 1
        wid = hi - lo
        hinted = trials < 2 and hint >= 0.0
        if hinted:
            th = hint + (0.4 if trials else -0.4) * EVENT_TOL / hs
            trials += 1
            if not (th > lo and th < hi):
                continue
        else:
            th = _regula_falsi(lo, hi, glo, ghi, minw)
        if lo >= best:  # this root is later than one already found
            break
        nrhs += advance(method, x, th * hs, K, cp, phase, xs, ws, aux)
        guards_h(xs, K, tan_s, gx, gc0, ST, phase, armed, gs)
        if hinted:  # no Illinois halving after the hint's trials
            lo, hi, glo, ghi, side = _illinois_update(th, gs[gi], lo, hi, glo, ghi, 0)
            side = 0
        else:
            lo, hi, glo, ghi, side = _illinois_update(th, gs[gi], lo, hi, glo, ghi, side)
        if wid <= 0.0:
            break
    return hi, nrhs
