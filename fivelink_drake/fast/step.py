"""One step of the Poincaré map (impact, relabeling, one swing phase) and the parallel batch.

`step_one` applies the impact (`impact`) at the pre-impact state, then integrates the swing
phase with the chosen method (`integrate`) at fixed step h, checking every guard (`guards`)
after each step; the earliest crossing is located on the discrete solution (`integrate.locate`),
the step is cut there, the event applied and the integration restarted (so the q4-reference
jump of eq. 10 and the arming never sit inside a step). The swing phase ends at touchdown
(code OK), at a failure guard, at `MAX_STEP_TIME` (TIMEOUT) or when the state blows up.

Layout diag (NDIAG): duration (s), length (m), peak_torque(4) (N m), max_friction_ratio,
min_normal_force (N), impulse_ratio, liftoff_velocity (m/s), scuff_depth (m).
Failure codes: see `FAILURE_NAMES`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .closed_loop import closed_loop
from .guards import G_ARM, G_PHASE, NG, ground_slope, guards_h, swing_foot_x
from .impact import impact
from .integrate import NWORK, advance, locate

# failure codes (0 = ok); names match the Drake walker's causes
OK, STANCE_KNEE, SWING_KNEE, HIP, TORSO_TOP, TIMEOUT, NON_FINITE, INVALID_STATE = range(8)
FAILURE_NAMES = ("ok", "stance_knee", "swing_knee", "hip", "torso_top", "timeout", "non_finite",
                 "invalid_state")

DIAG_NAMES = ("duration", "length", "peak_torque_1", "peak_torque_2", "peak_torque_3", "peak_torque_4",
              "max_friction_ratio", "min_normal_force", "impulse_ratio", "liftoff_velocity", "scuff_depth")
NDIAG = len(DIAG_NAMES)
D_DUR, D_LEN, D_PEAK, D_RATIO, D_MINFN, D_IMPR, D_LIFT, D_SCUFF = 0, 1, 2, 6, 7, 8, 9, 10
MAX_STEP_TIME = 3.0  # s
_EVENT_CODES = (-1, -1, OK, STANCE_KNEE, SWING_KNEE, HIP, TORSO_TOP)  # by guard index


@njit(cache=True)
def _all_finite(x):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True)
def _sample(x, K, cp, phase, armed, clr, tn, nn, diag, xd, aux):
    """ẋ into xd and the diagnostics' sample at x (tn, nn: the ground's tangent and normal)."""
    closed_loop(x, K, cp, phase, xd, aux, True)
    for i in range(4):
        a = abs(aux[i])
        if a > diag[D_PEAK + i]:
            diag[D_PEAK + i] = a
    ft = aux[4] * tn[0] + aux[5] * tn[1]
    fn = aux[4] * nn[0] + aux[5] * nn[1]
    r = abs(ft) / fn if fn > 0 else math.inf
    if r > diag[D_RATIO]:
        diag[D_RATIO] = r
    if fn < diag[D_MINFN]:
        diag[D_MINFN] = fn
    if not armed and -clr > diag[D_SCUFF]:
        diag[D_SCUFF] = -clr


@njit(cache=True)
def _start(x_pre, K, slope_deg, gx, gc0, ST, x, tn, nn, diag, x_next, x_end):
    """Reset the outputs, check the inputs and apply the impact at x_pre into x; writes the ground
    frame at the stance foot (tn, nn) and the impact's diagnostics. Returns a failure code, or -1
    to go on with the swing phase."""
    for i in range(NDIAG):
        diag[i] = 0.0
    diag[D_MINFN] = math.inf
    for i in range(10):
        x_next[i] = math.nan
        x_end[i] = math.nan
    if not _all_finite(x_pre) or not math.isfinite(slope_deg) or not math.isfinite(gx) or not math.isfinite(gc0):
        for i in range(NDIAG):
            diag[i] = math.nan
        return INVALID_STATE
    ls = ground_slope(math.tan(slope_deg * math.pi / 180.0), gx, ST)  # == tan_s without sine terms
    hyp = math.sqrt(1.0 + ls * ls)
    tn[0] = 1.0 / hyp; tn[1] = ls / hyp
    nn[0] = -ls / hyp; nn[1] = 1.0 / hyp
    F = np.empty(2)
    vt = np.empty(2)
    impact(K, x_pre, x, F, vt)
    fn = F[0] * nn[0] + F[1] * nn[1]
    ft = F[0] * tn[0] + F[1] * tn[1]
    diag[D_IMPR] = abs(ft) / fn if fn > 0 else math.inf
    diag[D_LIFT] = vt[0] * nn[0] + vt[1] * nn[1]
    if not _all_finite(x):
        for i in range(10):
            x_end[i] = x[i]
        return NON_FINITE
    return -1


@njit(cache=True)
def step_one(x_pre, K, cp, slope_deg, gx, gc0, ST, h, method, x_next, x_end, diag, counts):
    """One step of the Poincaré map with integrator `method` (`integrate.RK4` or `MULTIRATE`)
    at step h (s). Returns the failure code (0 = ok).

    Ground (`guards`): slope_deg, gx = the stance foot's world x, gc0 = the stance foot's height
    over the ramp part of the ground, ST (K, 2) the sine terms (a_j m, w_j rad/m). The ground
    frame of the diagnostics is the local one at the stance foot (`ground_slope`).

    x_next: next pre-impact state (NaN on failure); x_end: the state where the step ended;
    diag (NDIAG) as in the module docstring; counts[0] += evaluations of the robot's terms
    (`closed_loop`, or the zero dynamics' for MULTIRATE), counts[1] += events located.
    """
    x = np.empty(10)
    tn = np.empty(2)
    nn = np.empty(2)
    code = _start(x_pre, K, slope_deg, gx, gc0, ST, x, tn, nn, diag, x_next, x_end)
    if code >= 0:
        return code
    tan_s = math.tan(slope_deg * math.pi / 180.0)
    phase = 1 if x[1] >= x[0] else 0
    armed = swing_foot_x(x, K) > 0.0
    ws = np.empty((NWORK, 10)); aux = np.empty(6); xn = np.empty(10); xs = np.empty(10)
    gv = np.empty(NG); gn = np.empty(NG); gs = np.empty(NG)
    clr = guards_h(x, K, tan_s, gx, gc0, ST, phase, armed, gv)
    t = 0.0
    nrhs = 0
    nev = 0
    while code < 0:
        # ẋ at the step's start (RK4's k1) doubles as the diagnostics' sample
        _sample(x, K, cp, phase, armed, clr, tn, nn, diag, ws[0], aux)
        nrhs += 1
        hs = h
        timeout = False
        if t + hs >= MAX_STEP_TIME:
            hs = MAX_STEP_TIME - t
            timeout = True
        nrhs += advance(method, x, hs, K, cp, phase, xn, ws, aux)
        if not _all_finite(xn):
            x[:] = xn
            t += hs
            code = NON_FINITE
            break
        clr = guards_h(xn, K, tan_s, gx, gc0, ST, phase, armed, gn)
        # earliest guard crossing in this step
        best = 2.0
        which = -1
        for gi in range(NG):
            if gv[gi] > 0.0 and gn[gi] <= 0.0:
                th, n = locate(gi, method, x, xn, hs, gv[gi], gn[gi], best, K, cp, tan_s, gx, gc0, ST, phase,
                               armed, xs, gs, ws, aux)
                nrhs += n
                if th < best:
                    best = th
                    which = gi
        if which < 0:
            x[:] = xn
            t += hs
            gv[:] = gn
            if timeout:
                code = TIMEOUT
            continue
        # cut the step at the event
        nev += 1
        if best < 1.0:
            nrhs += advance(method, x, best * hs, K, cp, phase, xs, ws, aux)
            x[:] = xs
        else:
            x[:] = xn
        t += best * hs
        if which == G_ARM or which == G_PHASE:  # sample the law's last values before it switches
            clr = guards_h(x, K, tan_s, gx, gc0, ST, phase, armed, gs)
            _sample(x, K, cp, phase, armed, clr, tn, nn, diag, ws[0], aux)
            nrhs += 1
        if which == G_ARM:
            armed = True
        elif which == G_PHASE:
            phase = 1
        else:
            code = _EVENT_CODES[which]
        clr = guards_h(x, K, tan_s, gx, gc0, ST, phase, armed, gv)
    if code != NON_FINITE:
        _sample(x, K, cp, phase, armed, clr, tn, nn, diag, ws[0], aux)  # the step's end
        nrhs += 1
    x_end[:] = x
    if code == OK:
        x_next[:] = x
    diag[D_DUR] = t
    diag[D_LEN] = swing_foot_x(x, K) if _all_finite(x) else math.nan
    counts[0] += nrhs
    counts[1] += nev
    return code


@njit(cache=True, parallel=True)
def step_batch(X, K, CP, cidx, slopes_deg, GX, GC, ST, h, method, x_next, x_end, diag, codes, counts):
    """Batch driver: row r uses controller row CP[cidx[r]] and step size h[cidx[r]], the ground
    of (slopes_deg[r], GX[r], GC[r]) and the shared sine terms ST (K, 2), integrator `method`
    (see `step_one`).

    counts (N, 2): evaluations of the robot's terms and events per row.
    """
    n = X.shape[0]
    for r in prange(n):
        codes[r] = step_one(X[r], K, CP[cidx[r]], slopes_deg[r], GX[r], GC[r], ST, h[cidx[r]], method,
                            x_next[r], x_end[r], diag[r], counts[r])
