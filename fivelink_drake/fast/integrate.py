"""Integrators of the swing phase and the location of events on their discrete solutions.

Two methods (and an internal third, `RK4_SAT`) advance a state x (10: q, q̇ in rad, rad/s) by a
step h at fixed phase:

* `RK4` (method 0): classical RK4 on the full closed loop ẋ = f(x) (`closed_loop`), 4
  evaluations per step (k1 supplied by the caller, who samples the diagnostics there). The
  |σ|^(2α-1) law is stiff near σ = 0 (∂v/∂σ = -k p |σ|^(p-1)), beyond RK4's stability bound,
  so RK4 chatters on the sliding surfaces and its error falls erratically, roughly as h².
* `MULTIRATE` (method 1): the four controlled outputs and the zero dynamics apart, using
  that the computed torque decouples them exactly (`control_law`, `closed_loop`):

  - each output's planar (e, σ) ODE, ė = σ - e/τ, σ̇ = -k φ(σ) + ė/τ, by `MR_SUBSTEPS` (2)
    sub-steps of `outputs.outputs_substep`: an L-stable SDIRK4 with every stage solved in closed
    form (no chattering), and steps in √time around each zero of σ, where v = -k φ(σ) has a
    |t - t0|^(1/2) branch point;
  - the zero dynamics (q1, L) of `closed_loop.zero_dynamics` (L the angular momentum about
    the stance pin; q̇1 = (L - Σ m_j φ̇'_j)/(m_0 + m_1), L̇ = g Σ b_j sin φ_j) by classical
    RK4 with the step h, reading qc, q̇c at t, t + h/2 and t + h from the outputs' sub-steps
    (v does not enter it, so it is smooth); q̇1 at the step's end from L.

  5 evaluations of the robot's terms per step (L, L̇ at the start, 3 RK4 stages, q̇1 at the
  end), each cheaper than one of `closed_loop`. The sines and cosines and the momentum terms of
  the step's end are recorded (`multirate_terms`, `advance_terms`) and read by the swing
  phase's next evaluations at that state (the guards, the diagnostics' sample, the next step's
  L): 14 sine-cosine pairs a step instead of 35, the same numbers (`fast.step`), 10–15% more
  rows a second on this machine (docs/step-map.md).
* `RK4_SAT` (method 2, internal: not in `METHODS`): `RK4` on the closed loop with the torque
  saturated at the controller's torque_limit (`closed_loop.closed_loop_sat`), for the steps
  whose torque exceeds the limit (`fast.step`), where the decoupling MULTIRATE relies on fails.

Events: a guard (`guards`) that goes from > 0 to <= 0 over a step is located by the Illinois
method on the re-integrated step of size θh, bracket ≤ `EVENT_TOL` s, so the event sits on
the discrete solution of the chosen method; for MULTIRATE the first trial points come from the
root of the guard along the cubic Hermite interpolant of q between the step's ends (`locate`),
which usually close the bracket in three re-integrations.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .closed_loop import (NTERMS, closed_loop, closed_loop_sat, forget_terms, no_terms, pin_momentum_terms,
                          state_trig, store_terms, zero_dynamics_terms)
from .control_law import CP_K, CP_TAU, law_exponent, reference
from .dynamics import link_trig, link_trig_q1
from .guards import guards_h, guards_trig
from .outputs import NW4, outputs_substep

RK4, MULTIRATE, RK4_SAT = 0, 1, 2
METHODS = ("rk4", "multirate")  # the user-facing methods (RK4_SAT is chosen by `fast.step`)
MR_SUBSTEPS = 2  # sub-steps of the controlled outputs per zero-dynamics RK4 step (even)
EVENT_TOL = 1e-10  # s, width of the bracket an event is located in
NWORK = 6  # rows (10 each) of the work array `ws` of `advance`


# --- classical RK4 on the full closed loop --------------------------------------------------------
@njit(cache=True)
def _rk4(x, h, K, cp, phase, out, k1, k2, k3, k4, tmp, aux, saturated):
    for i in range(10):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    _closed_loop(tmp, K, cp, phase, k2, aux, saturated)
    for i in range(10):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    _closed_loop(tmp, K, cp, phase, k3, aux, saturated)
    for i in range(10):
        tmp[i] = x[i] + h * k3[i]
    _closed_loop(tmp, K, cp, phase, k4, aux, saturated)
    for i in range(10):
        out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, inline="always")
def _closed_loop(x, K, cp, phase, xd, aux, saturated):
    if saturated:
        closed_loop_sat(x, K, cp, phase, xd, aux, False)
    else:
        closed_loop(x, K, cp, phase, xd, aux, False)


@njit(cache=True)
def rk4(x, h, K, cp, phase, out, k1, k2, k3, k4, tmp, aux):
    """One classical RK4 step of size h from x into out, k1 = ẋ(x) given (3 evaluations;
    k2..k4, tmp: work arrays)."""
    _rk4(x, h, K, cp, phase, out, k1, k2, k3, k4, tmp, aux, False)


@njit(cache=True)
def rk4_sat(x, h, K, cp, phase, out, k1, k2, k3, k4, tmp, aux):
    """`rk4` on `closed_loop_sat` (the torque saturated at cp's torque_limit); k1 = ẋ(x) given,
    from `closed_loop_sat` too."""
    _rk4(x, h, K, cp, phase, out, k1, k2, k3, k4, tmp, aux, True)


# --- multirate: the controlled outputs --------------------------------------------------------------
@njit(cache=True)
def advance_outputs(x, h, cp, phase, mid, out):
    """qc, q̇c of the four outputs after h/2 (into mid[1:5], mid[6:10]) and h (into out) from x,
    in `MR_SUBSTEPS` sub-steps of `outputs.outputs_substep`."""
    W = np.empty((NW4 + 8, 4))
    e, s, k, tau, p, ref = W[NW4 + 2], W[NW4 + 3], W[NW4 + 4], W[NW4 + 5], W[NW4 + 6], W[NW4 + 7]
    for i in range(4):
        tau[i], k[i], p[i] = cp[CP_TAU + i], cp[CP_K + i], law_exponent(cp, i)
        ref[i] = reference(cp, phase, i)
        e[i] = x[1 + i] - ref[i]
        s[i] = x[6 + i] + e[i] / tau[i]
    for j in range(MR_SUBSTEPS):
        outputs_substep(e, s, h / MR_SUBSTEPS, k, tau, p, W)
        if 2 * (j + 1) == MR_SUBSTEPS or j + 1 == MR_SUBSTEPS:
            row = mid if 2 * (j + 1) == MR_SUBSTEPS else out
            for i in range(4):
                row[1 + i] = ref[i] + e[i]
                row[6 + i] = s[i] - e[i] / tau[i]


# --- multirate: the zero dynamics -----------------------------------------------------------------
@njit(cache=True)
def multirate(x, h, K, cp, phase, out, mid):
    """One MULTIRATE step of size h from x into out (module docstring); mid: work (10)."""
    multirate_terms(x, h, K, cp, phase, out, mid, no_terms(), np.empty(NTERMS))


@njit(cache=True)
def multirate_terms(x, h, K, cp, phase, out, mid, tci, tco):
    """`multirate`, reading x's terms from tci when it holds them and recording out's in tco
    (`closed_loop.store_terms`). The sines and cosines of a stage whose q2..q5 are the previous
    stage's (the second stage at h/2, the end) are recomputed for φ0, φ1 only
    (`link_trig_q1`): the same numbers as `link_trig`'s, fewer evaluations."""
    advance_outputs(x, h, cp, phase, mid, out)
    q0 = x[0]
    L0, b1 = pin_momentum_terms(x, K, tci)
    a1 = x[5]
    mid[0] = q0 + 0.5 * h * a1
    s, c = link_trig(mid)
    a2, b2, _, _ = zero_dynamics_terms(mid, L0 + 0.5 * h * b1, K, s, c)
    mid[0] = q0 + 0.5 * h * a2
    s, c = link_trig_q1(mid, s, c)
    a3, b3, _, _ = zero_dynamics_terms(mid, L0 + 0.5 * h * b2, K, s, c)
    out[0] = q0 + h * a3
    s, c = link_trig(out)
    a4, b4, _, _ = zero_dynamics_terms(out, L0 + h * b3, K, s, c)
    out[0] = q0 + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    L1 = L0 + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    s, c = link_trig_q1(out, s, c)
    out[5], grav, known, d1 = zero_dynamics_terms(out, L1, K, s, c)
    store_terms(tco, s, c, known, d1, grav)


# --- dispatch ---------------------------------------------------------------------------------------
@njit(cache=True)
def advance(method, x, h, K, cp, phase, out, ws, aux):
    """One step of `method` of size h from x into out; ws (NWORK, 10) work rows, ws[0] = ẋ(x)
    given (RK4's k1). Returns the evaluations of the robot's terms it made."""
    return advance_terms(method, x, h, K, cp, phase, out, ws, aux, no_terms(), np.empty(NTERMS))


@njit(cache=True)
def advance_terms(method, x, h, K, cp, phase, out, ws, aux, tci, tco):
    """`advance`, with x's terms in tci when valid and out's written to tco (MULTIRATE; the other
    methods mark tco invalid): see `closed_loop.store_terms`."""
    if method == RK4:
        rk4(x, h, K, cp, phase, out, ws[0], ws[1], ws[2], ws[3], ws[4], aux)
        forget_terms(tco)
        return 3
    if method == RK4_SAT:
        rk4_sat(x, h, K, cp, phase, out, ws[0], ws[1], ws[2], ws[3], ws[4], aux)
        forget_terms(tco)
        return 3
    multirate_terms(x, h, K, cp, phase, out, ws[5], tci, tco)
    return 5


# --- event location -------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def guards_at(x, tc, K, tan_s, gx, gc0, ST, phase, armed, gv):
    """`guards.guards_h` at x, its sines and cosines read from x's terms tc when it holds them
    (`advance_terms`)."""
    s, c = state_trig(x, tc)
    return guards_trig(x, s, c, K, tan_s, gx, gc0, ST, phase, armed, gv)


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
def _interpolated_guard(gi, x0, x1, h, th, K, tan_s, gx, gc0, ST, phase, armed, xs, gs):
    """Guard gi at θ along `hermite_positions`."""
    hermite_positions(x0, x1, h, th, xs)
    guards_h(xs, K, tan_s, gx, gc0, ST, phase, armed, gs)
    return gs[gi]


@njit(cache=True)
def interpolated_root(gi, x0, x1, h, g0, g1, K, tan_s, gx, gc0, ST, phase, armed, xs, gs):
    """(θ, dg/dθ) of guard gi's crossing along `hermite_positions` (g0 > 0 at θ = 0, g1 <= 0 at 1),
    θ to 1e-3 `EVENT_TOL` s by the Illinois method (guard evaluations only)."""
    lo = 0.0; hi = 1.0; glo = g0; ghi = g1
    side = 0
    minw = 5e-4 * EVENT_TOL / h
    for _ in range(100):
        if (hi - lo) * h <= 1e-3 * EVENT_TOL:
            break
        th = _regula_falsi(lo, hi, glo, ghi, minw)
        g = _interpolated_guard(gi, x0, x1, h, th, K, tan_s, gx, gc0, ST, phase, armed, xs, gs)
        lo, hi, glo, ghi, side = _illinois_update(th, g, lo, hi, glo, ghi, side)
    d = 1e-5
    gp = _interpolated_guard(gi, x0, x1, h, hi + d, K, tan_s, gx, gc0, ST, phase, armed, xs, gs)
    gm = _interpolated_guard(gi, x0, x1, h, hi - d, K, tan_s, gx, gc0, ST, phase, armed, xs, gs)
    return hi, (gp - gm) / (2.0 * d)


@njit(cache=True)
def locate(gi, method, x, xn, hs, g0, g1, best, K, cp, tan_s, gx, gc0, ST, phase, armed, xs, gs, ws, aux, tcx, tcs):
    """(θ, evaluations): guard gi's crossing in the step x → xn of size hs on the discrete solution
    (module docstring), θ the bracket's end with g <= 0; θ ≥ best is not refined (a later
    root than one found already). xs (10), gs (NG), tcs (NTERMS): work; tcx: x's terms
    (`advance_terms`).

    MULTIRATE's first trials: the interpolant's root θi, then θn ∓ 0.4 `EVENT_TOL`/hs around the
    Newton point θn = θi - g(θi)/g'_interpolant, which close the bracket when the interpolant's
    slope is right to a few digits; then (and for RK4 throughout) the Illinois method."""
    lo = 0.0; hi = 1.0; glo = g0; ghi = g1
    side = 0
    nrhs = 0
    minw = 0.5 * EVENT_TOL / hs
    trials = 3
    th = 0.0
    slope = 0.0
    if method == MULTIRATE:
        th, slope = interpolated_root(gi, x, xn, hs, g0, g1, K, tan_s, gx, gc0, ST, phase, armed, ws[4], gs)
        if (th - best) * hs > 1e-6:
            return 2.0, 0
        trials = 0
    newton = th
    it = 0
    while (hi - lo) * hs > EVENT_TOL and it < 100:
        it += 1
        wid = hi - lo
        hinted = trials < 3
        if hinted:
            if trials > 0:
                th = newton + (0.4 if trials == 2 else -0.4) * EVENT_TOL / hs
            trials += 1
            if not (th > lo and th < hi):
                continue
        else:
            th = _regula_falsi(lo, hi, glo, ghi, minw)
        if lo >= best:  # this root is later than one already found
            break
        nrhs += advance_terms(method, x, th * hs, K, cp, phase, xs, ws, aux, tcx, tcs)
        guards_at(xs, tcs, K, tan_s, gx, gc0, ST, phase, armed, gs)
        if trials == 1:
            newton = th - gs[gi] / slope if slope < 0.0 else th
        if hinted:  # no Illinois halving after the hint's trials
            lo, hi, glo, ghi, side = _illinois_update(th, gs[gi], lo, hi, glo, ghi, 0)
            side = 0
        else:
            lo, hi, glo, ghi, side = _illinois_update(th, gs[gi], lo, hi, glo, ghi, side)
        if wid <= 0.0:
            break
    return hi, nrhs
