"""One step of the Poincaré map (impact, relabeling, one swing phase) and the parallel batch.

`step_one` applies the impact (`impact`) at the pre-impact state, then integrates the swing
phase with the chosen method (`integrate`) at fixed step h, checking every guard (`guards`)
after each step; the earliest crossing is located on the discrete solution (`integrate.locate`),
the step is cut there, the event applied and the integration restarted (so the q4-reference
jump of eq. 10 and the arming never sit inside a step). The swing phase ends at touchdown
(code OK), at a failure guard, at `MAX_STEP_TIME` (TIMEOUT) or when the state blows up.

Controller options (`ControllerParams`, read from cp by `control_law.q4_switch` and
`control_law.torque_limit`):

* q4_switch "swing_foot_passes": the phase starts at 1 if the swing foot is already at or ahead
  of the stance foot after the impact, else it latches at the arming event (G_ARM), whose
  crossing is located as every event's; G_PHASE is then ignored. The integrators are
  unchanged (the reference is still piecewise constant): against `stepmap.reference_step`
  with the same rule, 40 walk rows, outcomes agreed, max |Δq| 6.9e-6 rad, |Δq̇| 8.6e-5 rad/s.
* torque_limit (finite): the computed torque is clipped to ±limit and the robot moves under
  the clipped torque (`closed_loop.closed_loop_sat`). That breaks the exact decoupling q̈c = v
  the MULTIRATE integrator rests on, but only while a torque is clipped, so `step_one` takes
  every step unsaturated first (the row's method and h: exact for a step that never needs
  more than the limit) and re-runs, from the same pre-impact state, the steps whose sampled
  peak torque exceeds (1 - `SAT_MARGIN`) × limit, or is not finite, with `integrate.RK4_SAT`
  (classical RK4 on the saturated closed loop, events located on its discrete solution) at
  step `SAT_H` = `settings.DEFAULT_STEPS["rk4"]` (5e-4 s; RK4 rows: their own h). The outputs
  and diagnostics are the re-run's (peak torques are of the applied, clipped torque, so never
  above the limit); rhs counts hold both runs. The choice lives here, in the per-row kernel,
  so `FastStepMap.step_batch`, `FastWalker` and every other caller of `step_one` agree.
  The 5 % margin covers the diagnostics' sampling: on 2000 walk rows a joint's peak sampled
  by MULTIRATE (h = 6e-3) was at most 3.7 % (99th percentile 1.6 %) under the one sampled by
  RK4 at h = 1e-4, so a step whose torque grazes the limit between samples is re-run too.
  Accuracy of the re-run against `stepmap.reference_step` with the same limit (DOP853, 1e-12,
  the saturated closed loop throughout), limit 150 N m, 24 walk rows (slopes N(0, 3°), both
  controllers, 7 of them swing-knee failures under the limit): outcomes agreed, max
  |Δq| 2.5e-5 rad (1.4e-3°), max |Δq̇| 1.3e-4 rad/s (7.6e-3 °/s), inside the map's 2e-3°,
  2e-2 °/s targets (the old RK4 default's accuracy, `stepmap` docstring). Cost of a
  re-run row: its unsaturated run plus RK4's ~5,300 evaluations; 2000 walk rows at 150 N m
  (99.5 % of them re-run) ran at ~290 steps/s against ~1,550 without a limit (2 busy cores),
  i.e. RK4's own speed. A saturated integrator cheaper than RK4 would need the clipped
  torque's coupling of the outputs handled in the multirate scheme; not done.

Layout diag (NDIAG): duration (s), length (m), peak_torque(4) (N m), max_friction_ratio,
min_normal_force (N), impulse_ratio, liftoff_velocity (m/s), scuff_depth (m), cost_of_transport.

Cost of transport (mechanical, dimensionless): CoT = ∫ Σ_i |u_i q̇_i| dt / (m g d) over the swing
phase, u_i the applied torque on the actuated relative joint q_i (i = 1..4, B = [I4; 0]), m the
total mass, g gravity, d the step's length (swing foot x at the step's end; NaN unless d > 0).
The integral is the trapezoid rule on the diagnostics' samples (every integrator step's start,
the samples before a phase switch or arming, the step's end), accumulated in `swing_step`.
Failure codes: see `FAILURE_NAMES`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..records import DIAG_FIELDS, DIAG_INDEX, DIAG_NAMES, MAP_FAILURES, NDIAG  # noqa: F401 - re-exported
from ..model.spec import MAX_STEP_TIME_S
from .dynamics import K_G, K_MTOT
from .closed_loop import NTERMS, closed_loop_sat, closed_loop_trig, no_terms, state_trig
from .control_law import SWITCH_FOOT_PASSES, q4_switch, torque_limit
from .guards import G_ARM, G_PHASE, NG, ground_slope, swing_foot_x, trailing_ground
from .impact import impact
from .integrate import MULTIRATE, NWORK, RK4_SAT, advance_terms, guards_at, locate
from .settings import DEFAULT_STEPS

# failure codes (0 = ok) and the diag layout: `records` (one table, the Drake walker's names)
OK, STANCE_KNEE, SWING_KNEE, HIP, TORSO_TOP, TIMEOUT, NON_FINITE, INVALID_STATE = range(len(MAP_FAILURES))
FAILURE_NAMES = MAP_FAILURES
D_DUR, D_LEN, D_PEAK, D_RATIO, D_MINFN, D_IMPR, D_LIFT, D_SCUFF, D_COT = (DIAG_INDEX[f] for f in DIAG_FIELDS)
MAX_STEP_TIME = MAX_STEP_TIME_S  # s, `model.spec`'s (a failure set's timeout_s ≤ it)
SAT_H = DEFAULT_STEPS["rk4"]  # s, RK4_SAT's step for a saturated multirate row (module docstring)
SAT_MARGIN = 0.05  # a row is re-run saturated once a sampled peak torque exceeds (1 - this) limit
_EVENT_CODES = (-1, -1, OK, STANCE_KNEE, SWING_KNEE, HIP, TORSO_TOP)  # by guard index


@njit(cache=True)
def _all_finite(x):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True)
def _sample(x, K, cp, phase, armed, clr, tn, nn, diag, xd, aux, method, tc):
    """ẋ into xd and the diagnostics' sample at x (tn, nn: the ground's tangent and normal; tc:
    x's terms, `advance_terms`); for RK4_SAT of the saturated closed loop (the applied, clipped
    torque). Returns the actuators' absolute power Σ|u_i q̇_i| (W) at x."""
    if method == RK4_SAT:
        closed_loop_sat(x, K, cp, phase, xd, aux, True)
    else:
        s, c = state_trig(x, tc)
        closed_loop_trig(x, s, c, K, cp, phase, xd, aux, True)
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
    p = 0.0
    for i in range(4):
        p += abs(aux[i] * x[5 + i])
    return p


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

    With a finite torque limit in cp the step is taken unsaturated first and, if its sampled
    peak torque exceeds (1 - `SAT_MARGIN`) times the limit (or is not finite), taken again
    with `RK4_SAT` (the saturated closed loop) at step `SAT_H` (MULTIRATE) or h (RK4); see the
    module docstring. Outputs and diagnostics are then the second run's, counts hold both.

    Ground (`guards`): slope_deg, gx = the stance foot's world x, gc0 = the stance foot's height
    over the ramp part of the ground, ST (K, 2) the sine terms (a_j m, w_j rad/m). The ground
    frame of the diagnostics is the local one at the stance foot (`ground_slope`).

    x_next: next pre-impact state (NaN on failure); x_end: the state where the step ended;
    diag (NDIAG) as in the module docstring; counts[0] += evaluations of the robot's terms
    (`closed_loop`, or the zero dynamics' for MULTIRATE), counts[1] += events located.
    """
    code = swing_step(x_pre, K, cp, slope_deg, gx, gc0, ST, h, method, x_next, x_end, diag, counts)
    lim = torque_limit(cp)
    if lim < math.inf and code != INVALID_STATE and method != RK4_SAT:
        within = True
        for i in range(4):
            if not diag[D_PEAK + i] <= (1.0 - SAT_MARGIN) * lim:  # NaN too
                within = False
        if not within:
            hs = SAT_H if method == MULTIRATE else h
            code = swing_step(x_pre, K, cp, slope_deg, gx, gc0, ST, hs, RK4_SAT, x_next, x_end, diag, counts)
    return code


@njit(cache=True)
def swing_step(x_pre, K, cp, slope_deg, gx, gc0, ST, h, method, x_next, x_end, diag, counts):
    """`step_one` without the saturation logic: one run of `method` (`RK4`, `MULTIRATE` or
    `RK4_SAT`) at step h, the q4 reference latched by cp's q4_switch rule."""
    x = np.empty(10)
    tn = np.empty(2)
    nn = np.empty(2)
    code = _start(x_pre, K, slope_deg, gx, gc0, ST, x, tn, nn, diag, x_next, x_end)
    if code >= 0:
        return code
    tan_s = math.tan(slope_deg * math.pi / 180.0)
    switch = q4_switch(cp)
    if switch == SWITCH_FOOT_PASSES:  # phase latched with the arming (G_PHASE unused)
        phase = 1 if swing_foot_x(x, K) >= 0.0 else 0
    else:
        phase = 1 if x[1] >= x[0] else 0
    armed = swing_foot_x(x, K) > 0.0
    ws = np.empty((NWORK, 10)); aux = np.empty(6); xn = np.empty(10); xs = np.empty(10)
    gv = np.empty(NG); gn = np.empty(NG); gs = np.empty(NG)
    # the terms (sines, cosines, momentum) of x, xn and xs, each recorded by the advance that made
    # the state and read by every later evaluation at it (`closed_loop.store_terms`)
    tcx = no_terms(); tcn = np.empty(NTERMS); tcs = np.empty(NTERMS)
    clr = guards_at(x, tcx, K, tan_s, gx, gc0, ST, phase, armed, gv)
    dtan = trailing_ground(x, K, clr)
    t = 0.0
    nrhs = 0
    nev = 0
    work = 0.0  # J, ∫ Σ|u_i q̇_i| dt by the trapezoid rule on the samples (t_w, p_w: the last one)
    t_w = 0.0
    p_w = 0.0
    while code < 0:
        # ẋ at the step's start (RK4's k1) doubles as the diagnostics' sample
        p = _sample(x, K, cp, phase, armed, clr - dtan * gv[G_ARM], tn, nn, diag, ws[0], aux, method, tcx)
        work += 0.5 * (p + p_w) * (t - t_w)
        t_w, p_w = t, p
        nrhs += 1
        hs = h
        timeout = False
        if t + hs >= MAX_STEP_TIME:
            hs = MAX_STEP_TIME - t
            timeout = True
        nrhs += advance_terms(method, x, hs, K, cp, phase, xn, ws, aux, tcx, tcn)
        if not _all_finite(xn):
            x[:] = xn
            t += hs
            code = NON_FINITE
            break
        clr = guards_at(xn, tcn, K, tan_s, gx, gc0, ST, phase, armed, gn)
        # earliest guard crossing in this step
        best = 2.0
        which = -1
        for gi in range(NG):
            if gi == G_PHASE and switch == SWITCH_FOOT_PASSES:
                continue
            if gv[gi] > 0.0 and gn[gi] <= 0.0:
                th, n = locate(gi, method, x, xn, hs, gv[gi], gn[gi], best, K, cp, tan_s, gx, gc0, ST, phase,
                               armed, xs, gs, ws, aux, tcx, tcs)
                nrhs += n
                if th < best:
                    best = th
                    which = gi
        if which < 0:
            x[:] = xn
            tcx[:] = tcn
            t += hs
            gv[:] = gn
            if timeout:
                code = TIMEOUT
            continue
        # cut the step at the event
        nev += 1
        if best < 1.0:
            nrhs += advance_terms(method, x, best * hs, K, cp, phase, xs, ws, aux, tcx, tcs)
            x[:] = xs
            tcx[:] = tcs
        else:
            x[:] = xn
            tcx[:] = tcn
        t += best * hs
        if which == G_ARM or which == G_PHASE:  # sample the law's last values before it switches
            clr = guards_at(x, tcx, K, tan_s, gx, gc0, ST, phase, armed, gs)
            p = _sample(x, K, cp, phase, armed, clr - dtan * gs[G_ARM], tn, nn, diag, ws[0], aux, method, tcx)
            work += 0.5 * (p + p_w) * (t - t_w)
            t_w, p_w = t, p
            nrhs += 1
        if which == G_ARM:
            armed = True
            if switch == SWITCH_FOOT_PASSES:
                phase = 1
        elif which == G_PHASE:
            phase = 1
        else:
            code = _EVENT_CODES[which]
        clr = guards_at(x, tcx, K, tan_s, gx, gc0, ST, phase, armed, gv)
    if code != NON_FINITE:
        p = _sample(x, K, cp, phase, armed, clr - dtan * gv[G_ARM], tn, nn, diag, ws[0], aux, method, tcx)  # the step's end
        work += 0.5 * (p + p_w) * (t - t_w)
        nrhs += 1
    x_end[:] = x
    if code == OK:
        x_next[:] = x
    diag[D_DUR] = t
    diag[D_LEN] = swing_foot_x(x, K) if _all_finite(x) else math.nan
    diag[D_COT] = work / (K[K_MTOT] * K[K_G] * diag[D_LEN]) if diag[D_LEN] > 0.0 else math.nan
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
