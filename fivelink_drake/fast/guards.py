"""Ground and guards of a swing phase (stance foot at the origin, radians, metres).

Ground of a step (world x, z; stance foot at (x_f, z_f))::

  h(x) = z_r + tan(s) (x - x_f) + Σ_j a_j sin(w_j x)

(a ramp of slope s through (x_f, z_r) plus eq. 11's kind of sum of sines, shared terms
ST = [(a_j, w_j)]). Kernels see it relative to the stance foot: a point p (relative to the
foot) has clearance z_f + p_z - h(x_f + p_x) = p_z - tan(s) p_x + gc0 - Σ_j a_j sin(w_j (gx + p_x))
with gx = x_f and gc0 = z_f - z_r. A plain ramp through the stance foot is gc0 = 0 with no
terms, and then the sums are skipped (the ramp-only arithmetic, bit for bit).

Guards (index G_*, NG of them) all fire when their value goes from > 0 to <= 0: arming (the
swing foot passes the stance foot, -x_swing_foot), the q4-reference phase of eq. 10 (q1 - q2),
touchdown (the swing foot's clearance, once armed), and the failures: the clearances of the
stance knee, the swing knee, the hip and the torso top.

Scuffing (the diagnostic scuff_depth and the failure ``scuff``) is the swing foot's depth before
touchdown is armed, i.e. while it is behind the stance foot, over the ground it is above: on a
height field the field itself; on per-step ramps the previous step's ramp, the line through both
feet at the impact (`trailing_ground`: this step's ground tilted about the stance foot through the
trailing foot, which is either). A step's own ramp would put the trailing foot L sin(Δs)
below it whenever the slope decreases (about 0.9 cm a degree for a 0.5 m step): a scuff of the
terrain model, not of the gait. G_PHASE is the default q4_switch rule
("q2_lt_q1"); for a controller with "swing_foot_passes" `fast.step` ignores it and latches the
phase at the G_ARM crossing instead (the same condition).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .dynamics import K_LF, K_LT, K_LTIP, link_trig

G_ARM, G_PHASE, G_TOUCH, G_SKNEE, G_WKNEE, G_HIP, G_TOP = range(7)
NG = 7


# --- guards ---------------------------------------------------------------------------------------
@njit(cache=True)
def ground_offset(px, gx, gc0, ST):
    """The height-field part of a clearance: gc0 - Σ_j a_j sin(w_j (gx + px)) (ST rows (a_j, w_j))."""
    off = gc0
    for j in range(ST.shape[0]):
        off -= ST[j, 0] * math.sin(ST[j, 1] * (gx + px))
    return off


@njit(cache=True)
def ground_slope(tan_s, gx, ST):
    """dh/dx of the step's ground at the stance foot: tan_s + Σ_j a_j w_j cos(w_j gx)."""
    s = tan_s
    for j in range(ST.shape[0]):
        s += ST[j, 0] * ST[j, 1] * math.cos(ST[j, 1] * gx)
    return s




@njit(cache=True)
def guards_h(x, K, tan_s, gx, gc0, ST, phase, armed, gv):
    """Guard values (fire on > 0 → ≤ 0); inactive guards are +1. Returns the swing foot's
    clearance (for the scuff diagnostic).

    Ground (module docstring): the clearance of a point p (relative to the stance foot) is
    p_z - tan_s p_x + ground_offset(p_x, gx, gc0, ST); the offset is skipped when it is
    identically zero (ramp rows: gc0 = 0 and no sine terms), so ramp rows are bit-identical
    to the ramp-only kernel."""
    s, c = link_trig(x)
    return guards_trig(x, s, c, K, tan_s, gx, gc0, ST, phase, armed, gv)


@njit(cache=True)
def guards_trig(x, s, c, K, tan_s, gx, gc0, ST, phase, armed, gv):
    """`guards_h` given (s, c) = `link_trig(x)` (a swing phase's cached terms, `state_trig`)."""
    lT, lf, lt = K[K_LT], K[K_LF], K[K_LTIP]
    # e(φ) = (-sin, cos); knee = -lt e0, hip = knee - lf e1, ...
    kx = lt * s[0]; kz = -lt * c[0]
    hx = kx + lf * s[1]; hz = kz - lf * c[1]
    tx = hx - lT * s[2]; tz = hz + lT * c[2]
    wx = hx - lf * s[3]; wz = hz + lf * c[3]
    fx = wx - lt * s[4]; fz = wz + lt * c[4]
    clr = fz - tan_s * fx
    ck = kz - tan_s * kx
    cw = wz - tan_s * wx
    ch = hz - tan_s * hx
    ct = tz - tan_s * tx
    if gc0 != 0.0 or ST.shape[0] > 0:
        clr += ground_offset(fx, gx, gc0, ST)
        ck += ground_offset(kx, gx, gc0, ST)
        cw += ground_offset(wx, gx, gc0, ST)
        ch += ground_offset(hx, gx, gc0, ST)
        ct += ground_offset(tx, gx, gc0, ST)
    gv[G_ARM] = 1.0 if armed else -fx
    gv[G_PHASE] = 1.0 if phase == 1 else -(x[1] - x[0])
    gv[G_TOUCH] = clr if armed else 1.0
    gv[G_SKNEE] = ck
    gv[G_WKNEE] = cw
    gv[G_HIP] = ch
    gv[G_TOP] = ct
    return clr


@njit(cache=True)
def guards(x, K, tan_s, phase, armed, gv):
    """`guards_h` on the ramp of slope atan(tan_s) through the stance foot (no height field)."""
    return guards_h(x, K, tan_s, 0.0, 0.0, np.zeros((0, 2)), phase, armed, gv)


@njit(cache=True)
def trailing_ground(x, K, clr):
    """d = tan_s - tan_p, the tilt about the stance foot that takes this step's ground to the ground
    under the trailing foot (the scuff diagnostic's ground, module docstring), at the post-impact
    state x whose swing-foot clearance over this step's ground is clr: the tilted ground passes
    through the trailing foot, which stood on it at the impact. On per-step ramps it is the previous
    step's ramp (the line through both feet); on a height field whose ramp part did not change the
    foot is on the ground (clr = 0) and d = 0. The scuff clearance before arming is then
    clr + d x_f = clr - d g_arm (x_f the swing foot's x relative to the stance foot)."""
    fx = swing_foot_x(x, K)
    if not fx < -1e-9:
        return 0.0
    return -clr / fx


@njit(cache=True)
def swing_foot_x(x, K):
    lf, lt = K[K_LF], K[K_LTIP]
    q1, q2, q3, q4, q5 = x[0], x[1], x[2], x[3], x[4]
    return (lt * math.sin(q5 + q1 + q3) + lf * math.sin(q5 + q1) - lf * math.sin(q5 + q2)
            - lt * math.sin(q5 + q2 + q4))



@njit(cache=True)
def swing_foot_x_rows(X, K):
    """`swing_foot_x` of each row of X (n, 10): at a pre-impact state, the step's length (m)."""
    out = np.empty(X.shape[0])
    for i in range(X.shape[0]):
        out[i] = swing_foot_x(X[i], K)
    return out
