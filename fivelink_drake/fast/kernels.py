"""Numba kernels of the five-link walker's step map (no pydrake here).

Everything is written in the absolute link angles φ = ABS q (see `model.coordinates`), links
j = 0..4: stance tip, stance femur, torso, swing femur, swing tip (φ = q5+q1+q3, q5+q1, q5,
q5+q2, q5+q2+q4), link direction e(φ) = (-sin φ, cos φ), stance foot at the origin. Every point
of the chain (joints, COMs) is r = Σ_j c_j e(φ_j) with constant coefficients c_j, so

* kinetic energy T = ½ Σ_ij a_ij cos(φ_i - φ_j) φ̇_i φ̇_j, a_ij = Σ_bodies m c_i c_j + δ_ij I_j;
* Lagrange: M(φ) φ̈ + h + G = τ_φ with M_ij = a_ij cos(φ_i - φ_j),
  h_i = Σ_j a_ij sin(φ_i - φ_j) φ̇_j², G_i = -g b_i sin φ_i, b_j = Σ_bodies m c_j;
* in paper coordinates D = Aᵀ M A and H = C q̇ + G = Aᵀ (h + G), A = ABS (constant);
* a point's velocity is Σ_j c_j e'(φ_j) φ̇_j, e'(φ) = (-cos φ, -sin φ), and its acceleration
  adds J̇ q̇ = -Σ_j c_j e(φ_j) φ̇_j².

Closed loop (eqs. 4–9): the computed torque makes q̈c = v exactly, so q̈2..q̈5 = v and q̈1 comes
from the unactuated (q5) row of D q̈ + H = B u, which is the angular-momentum balance about the
stance pin: q̈1 = -(H_5 + Σ_{k≥2} D_5k v_k) / D_51. The torque (diagnostics) is then
u = (D q̈ + H)[:4] — algebraically the same u as (S D⁻¹ B)⁻¹ (v + S D⁻¹ H).

Impact: extended coordinates qe = [q, p] with p the stance foot position; points are
p + Σ c_j e(φ_j), so De = [[D, Jmᵀ], [Jm, m_tot I2]] with Jm = Σ_b m_b J_b = m_tot J_com, and
E = [J_swing_foot, I2]. [De -Eᵀ; E 0][q̇e⁺; F] = [De q̇e⁻; 0] with q̇e⁻ = [q̇⁻, 0]; ṗ⁺ is the
trailing (old stance) foot's velocity after the impact. Then the relabeling of eq. 3.

Integrator: fixed-step classical RK4 (see `fast.stepmap` for the measured choice), with every
guard checked after each step; a step in which guards change sign is re-integrated as one RK4
sub-step of size θh and θ is found by the Illinois method (bracket ≤ `EVENT_TOL` s); the step is
cut there, the event applied and the integration restarted (so the q4-reference jump of eq. 10
and the arming never sit inside an RK4 step).

Ground of a step (world x, z; stance foot at (x_f, z_f)):
  h(x) = z_r + tan(s) (x - x_f) + Σ_j a_j sin(w_j x)
(a ramp of slope s through (x_f, z_r) plus eq. 11's kind of sum of sines, shared terms
ST = [(a_j, w_j)]). Kernels see it relative to the stance foot: a point p (relative to the
foot) has clearance z_f + p_z - h(x_f + p_x) = p_z - tan(s) p_x + gc0 - Σ_j a_j sin(w_j (gx + p_x))
with gx = x_f and gc0 = z_f - z_r. A plain ramp through the stance foot is gc0 = 0 with no
terms, and then the sums are skipped (the ramp-only arithmetic, bit for bit).

Layouts (flat float arrays):
  P (13): `ModelParameters.as_array()` = [m_torso, m_femur, m_tip, I_torso, I_femur, I_tip,
          l_torso, l_femur, l_tip, p_torso, p_femur, p_tip, g];
  K (NK): `model_constants(P)`: a (25, row-major), b (5), m_tot, g, l_torso, l_femur, l_tip;
  cp (17): `ControllerParams.as_array()` = [q_ref(4), q4_ref2, tau(4), k(4), alpha(4)];
  diag (NDIAG): duration, length, peak_torque(4), max_friction_ratio, min_normal_force,
          impulse_ratio, liftoff_velocity, scuff_depth.
Failure codes: see `FAILURE_NAMES`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

NP = 13
NCP = 17
NK = 35
K_A, K_B, K_MTOT, K_G, K_LT, K_LF, K_LTIP = 0, 25, 30, 31, 32, 33, 34

# failure codes (0 = ok); names match the Drake walker's causes
OK, STANCE_KNEE, SWING_KNEE, HIP, TORSO_TOP, TIMEOUT, NON_FINITE, INVALID_STATE = range(8)
FAILURE_NAMES = ("ok", "stance_knee", "swing_knee", "hip", "torso_top", "timeout", "non_finite",
                 "invalid_state")

DIAG_NAMES = ("duration", "length", "peak_torque_1", "peak_torque_2", "peak_torque_3", "peak_torque_4",
              "max_friction_ratio", "min_normal_force", "impulse_ratio", "liftoff_velocity", "scuff_depth")
NDIAG = len(DIAG_NAMES)
D_DUR, D_LEN, D_PEAK, D_RATIO, D_MINFN, D_IMPR, D_LIFT, D_SCUFF = 0, 1, 2, 6, 7, 8, 9, 10

# guards, all of the kind "fires when the value goes from > 0 to <= 0"
G_ARM, G_PHASE, G_TOUCH, G_SKNEE, G_WKNEE, G_HIP, G_TOP = range(7)
NG = 7
EVENT_TOL = 1e-10  # s, width of the bracket an event is located in
MAX_STEP_TIME = 3.0  # s

# ABS: φ = A q (rows: links, columns: q1..q5)
ABS = np.array([[1, 0, 1, 0, 1],
                [1, 0, 0, 0, 1],
                [0, 0, 0, 0, 1],
                [0, 1, 0, 0, 1],
                [0, 1, 0, 1, 1]], dtype=np.float64)


@njit(cache=True)
def body_coefficients(P):
    """(5 bodies × 5 links) coefficients of the COM positions r_b = Σ_j C[b, j] e(φ_j)."""
    lt, lf, pT, pf, pt = P[8], P[7], P[9], P[10], P[11]
    C = np.zeros((5, 5))
    C[0, 0] = -lt + pt                      # stance tip: knee + p_tip e(φ0), knee = -l_tip e(φ0)
    C[1, 0] = -lt; C[1, 1] = -lf + pf       # stance femur: hip + p_femur e(φ1)
    C[2, 0] = -lt; C[2, 1] = -lf; C[2, 2] = pT    # torso: hip + p_torso e(φ2)
    C[3, 0] = -lt; C[3, 1] = -lf; C[3, 3] = pf    # swing femur
    C[4, 0] = -lt; C[4, 1] = -lf; C[4, 3] = lf; C[4, 4] = pt  # swing tip
    return C


@njit(cache=True)
def model_constants(P):
    C = body_coefficients(P)
    m = np.array([P[2], P[1], P[0], P[1], P[2]])
    inertia = np.array([P[5], P[4], P[3], P[4], P[5]])
    K = np.zeros(NK)
    for i in range(5):
        for j in range(5):
            s = 0.0
            for b in range(5):
                s += m[b] * C[b, i] * C[b, j]
            if i == j:
                s += inertia[i]
            K[K_A + 5 * i + j] = s
        bj = 0.0
        for b in range(5):
            bj += m[b] * C[b, i]
        K[K_B + i] = bj
    K[K_MTOT] = m.sum()
    K[K_G] = P[12]
    K[K_LT] = P[6]
    K[K_LF] = P[7]
    K[K_LTIP] = P[8]
    return K


@njit(cache=True, inline="always")
def _angles(x, s, c):
    q1, q2, q3, q4, q5 = x[0], x[1], x[2], x[3], x[4]
    ph0 = q5 + q1 + q3
    ph1 = q5 + q1
    ph3 = q5 + q2
    ph4 = q5 + q2 + q4
    s[0] = math.sin(ph0); c[0] = math.cos(ph0)
    s[1] = math.sin(ph1); c[1] = math.cos(ph1)
    s[2] = math.sin(q5); c[2] = math.cos(q5)
    s[3] = math.sin(ph3); c[3] = math.cos(ph3)
    s[4] = math.sin(ph4); c[4] = math.cos(ph4)


@njit(cache=True, inline="always")
def _rates(x, w):
    w[0] = x[9] + x[5] + x[7]
    w[1] = x[9] + x[5]
    w[2] = x[9]
    w[3] = x[9] + x[6]
    w[4] = x[9] + x[6] + x[8]


@njit(cache=True)
def phi_dynamics(K, x, M, hG):
    """M(φ) (5×5) and h + G (5) in absolute angles at state x."""
    s = np.empty(5); c = np.empty(5); w = np.empty(5)
    _angles(x, s, c)
    _rates(x, w)
    g = K[K_G]
    for i in range(5):
        acc = -g * K[K_B + i] * s[i]
        for j in range(5):
            a = K[K_A + 5 * i + j]
            M[i, j] = a * (c[i] * c[j] + s[i] * s[j])
            acc += a * (s[i] * c[j] - c[i] * s[j]) * w[j] * w[j]
        hG[i] = acc


@njit(cache=True)
def mass_matrix(K, q):
    """D(q) (5×5) of eq. 1."""
    x = np.zeros(10)
    x[:5] = q
    M = np.empty((5, 5)); hG = np.empty(5)
    phi_dynamics(K, x, M, hG)
    return ABS.T @ M @ ABS


@njit(cache=True)
def bias(K, q, qd):
    """H(q, q̇) = C q̇ + G (5) of eq. 1."""
    x = np.empty(10)
    x[:5] = q
    x[5:] = qd
    M = np.empty((5, 5)); hG = np.empty(5)
    phi_dynamics(K, x, M, hG)
    return ABS.T @ hG


@njit(cache=True)
def point_coefficients(K):
    """(6 points × 5 links): stance_foot, stance_knee, hip, torso_top, swing_knee, swing_foot."""
    lT, lf, lt = K[K_LT], K[K_LF], K[K_LTIP]
    C = np.zeros((6, 5))
    C[1, 0] = -lt
    C[2, 0] = -lt; C[2, 1] = -lf
    C[3, 0] = -lt; C[3, 1] = -lf; C[3, 2] = lT
    C[4, 0] = -lt; C[4, 1] = -lf; C[4, 3] = lf
    C[5, 0] = -lt; C[5, 1] = -lf; C[5, 3] = lf; C[5, 4] = lt
    return C


@njit(cache=True)
def _point_terms(K, q):
    """sin and cos of the absolute link angles at q, and `point_coefficients`."""
    x = np.zeros(10)
    x[:5] = q
    s = np.empty(5); c = np.empty(5)
    _angles(x, s, c)
    return s, c, point_coefficients(K)


@njit(cache=True)
def points(K, q):
    """(6, 2) positions (x, z) in the order of `point_coefficients`."""
    s, c, C = _point_terms(K, q)
    out = np.zeros((6, 2))
    for p in range(6):
        for j in range(5):
            out[p, 0] -= C[p, j] * s[j]
            out[p, 1] += C[p, j] * c[j]
    return out


@njit(cache=True)
def point_jacobians(K, q):
    """(6, 2, 5) Jacobians of the points' (x, z) with respect to q̇."""
    s, c, C = _point_terms(K, q)
    Jphi = np.zeros((6, 2, 5))
    for p in range(6):
        for j in range(5):
            Jphi[p, 0, j] = -C[p, j] * c[j]
            Jphi[p, 1, j] = -C[p, j] * s[j]
    out = np.zeros((6, 2, 5))
    for p in range(6):
        out[p] = Jphi[p] @ ABS
    return out


@njit(cache=True)
def point_velocities(K, q, qd):
    """(6, 2) velocities (ẋ, ż) of the points."""
    J = point_jacobians(K, q)
    out = np.zeros((6, 2))
    for p in range(6):
        out[p] = J[p] @ qd
    return out


@njit(cache=True)
def point_bias_accelerations(K, q, qd):
    """(6, 2) J̇ q̇ of the points: -Σ_j c_j e(φ_j) φ̇_j²."""
    x = np.empty(10)
    x[:5] = q
    x[5:] = qd
    s = np.empty(5); c = np.empty(5); w = np.empty(5)
    _angles(x, s, c)
    _rates(x, w)
    C = point_coefficients(K)
    out = np.zeros((6, 2))
    for p in range(6):
        for j in range(5):
            out[p, 0] += C[p, j] * s[j] * w[j] * w[j]
            out[p, 1] -= C[p, j] * c[j] * w[j] * w[j]
    return out


# --- closed loop ----------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _signed_power(sig, p):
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


@njit(cache=True)
def closed_loop(x, K, cp, phase, xd, aux, want_aux):
    """ẋ of the closed loop (eqs. 2, 4–10) at x for the q4-reference phase.

    If want_aux: aux[0:4] = u (N m), aux[4:6] = ground reaction (Fx, Fz) on the stance foot (N).
    """
    # sliding-mode v (eq. 9)
    v0 = 0.0; v1 = 0.0; v2 = 0.0; v3 = 0.0
    for i in range(4):
        ref = cp[4] if (i == 2 and phase == 1) else cp[i]
        e = x[1 + i] - ref
        sig = x[6 + i] + e / cp[5 + i]
        vi = -cp[9 + i] * _signed_power(sig, 2.0 * cp[13 + i] - 1.0)
        if i == 0:
            v0 = vi
        elif i == 1:
            v1 = vi
        elif i == 2:
            v2 = vi
        else:
            v3 = vi
    q1, q2, q3, q4, q5 = x[0], x[1], x[2], x[3], x[4]
    ph0 = q5 + q1 + q3; ph1 = q5 + q1; ph3 = q5 + q2; ph4 = q5 + q2 + q4
    s0 = math.sin(ph0); c0 = math.cos(ph0)
    s1 = math.sin(ph1); c1 = math.cos(ph1)
    s2 = math.sin(q5); c2 = math.cos(q5)
    s3 = math.sin(ph3); c3 = math.cos(ph3)
    s4 = math.sin(ph4); c4 = math.cos(ph4)
    s = (s0, s1, s2, s3, s4)
    c = (c0, c1, c2, c3, c4)
    w = (x[9] + x[5] + x[7], x[9] + x[5], x[9], x[9] + x[6], x[9] + x[6] + x[8])
    g = K[K_G]
    # known part of φ̈ (with q̈1 = 0) and its q̈1 direction [1, 1, 0, 0, 0]
    pk = (v1 + v3, v3, v3, v0 + v3, v0 + v2 + v3)
    w2 = (w[0] * w[0], w[1] * w[1], w[2] * w[2], w[3] * w[3], w[4] * w[4])
    # unactuated row: Σ_i (M φ̈ + h + G)_i = 0, using a_ij = a_ji, cos symmetric, sin antisymmetric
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
    qdd1 = -rest / wsum0
    for i in range(5):
        xd[i] = x[5 + i]
    xd[5] = qdd1
    xd[6] = v0
    xd[7] = v1
    xd[8] = v2
    xd[9] = v3
    if want_aux:
        pdd = (pk[0] + qdd1, pk[1] + qdd1, pk[2], pk[3], pk[4])
        tau = np.empty(5)
        for i in range(5):
            acc = -g * K[K_B + i] * s[i]
            for j in range(5):
                a = K[K_A + 5 * i + j]
                acc += a * ((c[i] * c[j] + s[i] * s[j]) * pdd[j] + (s[i] * c[j] - c[i] * s[j]) * w2[j])
            tau[i] = acc
        aux[0] = tau[0] + tau[1]
        aux[1] = tau[3] + tau[4]
        aux[2] = tau[0]
        aux[3] = tau[4]
        fx = 0.0
        fz = K[K_MTOT] * g
        for j in range(5):
            b = K[K_B + j]
            fx += b * (-c[j] * pdd[j] + s[j] * w[j] * w[j])
            fz += b * (-s[j] * pdd[j] - c[j] * w[j] * w[j])
        aux[4] = fx
        aux[5] = fz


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
    lT, lf, lt = K[K_LT], K[K_LF], K[K_LTIP]
    q1, q2, q3, q4, q5 = x[0], x[1], x[2], x[3], x[4]
    ph0 = q5 + q1 + q3; ph1 = q5 + q1; ph3 = q5 + q2; ph4 = q5 + q2 + q4
    # e(φ) = (-sin, cos); knee = -lt e0, hip = knee - lf e1, ...
    kx = lt * math.sin(ph0); kz = -lt * math.cos(ph0)
    hx = kx + lf * math.sin(ph1); hz = kz - lf * math.cos(ph1)
    tx = hx - lT * math.sin(q5); tz = hz + lT * math.cos(q5)
    wx = hx - lf * math.sin(ph3); wz = hz + lf * math.cos(ph3)
    fx = wx - lt * math.sin(ph4); fz = wz + lt * math.cos(ph4)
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
    gv[G_PHASE] = 1.0 if phase == 1 else -(q2 - q1)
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
def swing_foot_x(x, K):
    lf, lt = K[K_LF], K[K_LTIP]
    q1, q2, q3, q4, q5 = x[0], x[1], x[2], x[3], x[4]
    return (lt * math.sin(q5 + q1 + q3) + lf * math.sin(q5 + q1) - lf * math.sin(q5 + q2)
            - lt * math.sin(q5 + q2 + q4))


# --- impact ---------------------------------------------------------------------------------------
@njit(cache=True)
def impact(K, x_minus, x_plus, impulse, v_trail):
    """Impact + relabeling at pre-impact x_minus (module docstring). Writes x_plus (10),
    impulse (Fx, Fz) on the robot (N s) and the trailing foot's velocity (m/s)."""
    q = x_minus[:5]
    qd = x_minus[5:]
    D = mass_matrix(K, q)
    s = np.empty(5); c = np.empty(5)
    _angles(x_minus, s, c)
    # Jm = Σ_j b_j e'(φ_j) (row over φ) @ ABS ; swing-foot Jacobian likewise
    Pc = point_coefficients(K)
    Jm_phi = np.zeros((2, 5))
    Jf_phi = np.zeros((2, 5))
    for j in range(5):
        b = K[K_B + j]
        Jm_phi[0, j] = -b * c[j]
        Jm_phi[1, j] = -b * s[j]
        Jf_phi[0, j] = -Pc[5, j] * c[j]
        Jf_phi[1, j] = -Pc[5, j] * s[j]
    Jm = Jm_phi @ ABS
    Jf = Jf_phi @ ABS
    Kmat = np.zeros((9, 9))
    rhs = np.zeros(9)
    Kmat[:5, :5] = D
    Kmat[:5, 5:7] = Jm.T
    Kmat[5:7, :5] = Jm
    Kmat[5, 5] = K[K_MTOT]
    Kmat[6, 6] = K[K_MTOT]
    # E = [Jf, I2]
    Kmat[:5, 7:9] = -Jf.T
    Kmat[5, 7] = -1.0
    Kmat[6, 8] = -1.0
    Kmat[7:9, :5] = Jf
    Kmat[7, 5] = 1.0
    Kmat[8, 6] = 1.0
    rhs[:5] = D @ qd
    rhs[5:7] = Jm @ qd
    sol = np.linalg.solve(Kmat, rhs)
    # relabel (eq. 3): swap q1<->q2, q3<->q4
    x_plus[0] = x_minus[1]; x_plus[1] = x_minus[0]
    x_plus[2] = x_minus[3]; x_plus[3] = x_minus[2]
    x_plus[4] = x_minus[4]
    x_plus[5] = sol[1]; x_plus[6] = sol[0]
    x_plus[7] = sol[3]; x_plus[8] = sol[2]
    x_plus[9] = sol[4]
    v_trail[0] = sol[5]; v_trail[1] = sol[6]
    impulse[0] = sol[7]; impulse[1] = sol[8]


@njit(cache=True)
def impact_alloc(K, x_minus):
    xp = np.empty(10); F = np.empty(2); vt = np.empty(2)
    impact(K, x_minus, xp, F, vt)
    return xp, F, vt


# --- integrator -----------------------------------------------------------------------------------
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


@njit(cache=True)
def _all_finite(x):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True)
def _sample(x, K, cp, phase, armed, clr, tn, nn, diag, xd, aux):
    """ẋ into xd and the diagnostics' sample at x."""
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
def step_one(x_pre, K, cp, slope_deg, gx, gc0, ST, h, x_next, x_end, diag, counts):
    """One step of the Poincaré map. Returns the failure code (0 = ok).

    Ground (module docstring): slope_deg, gx = the stance foot's world x, gc0 = the stance
    foot's height over the ramp part of the ground, ST (K, 2) the sine terms (a_j m, w_j rad/m).
    The ground frame of the diagnostics is the local one at the stance foot (`ground_slope`).

    x_next: next pre-impact state (NaN on failure); x_end: the state where the step ended;
    diag (NDIAG) as in the module docstring; counts[0] += right-hand-side evaluations,
    counts[1] += events located.
    """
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
    tan_s = math.tan(slope_deg * math.pi / 180.0)
    ls = ground_slope(tan_s, gx, ST)  # == tan_s without sine terms
    hyp = math.sqrt(1.0 + ls * ls)
    tn = np.array([1.0 / hyp, ls / hyp])
    nn = np.array([-ls / hyp, 1.0 / hyp])
    x = np.empty(10)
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
    phase = 1 if x[1] >= x[0] else 0
    armed = swing_foot_x(x, K) > 0.0
    k1 = np.empty(10); k2 = np.empty(10); k3 = np.empty(10); k4 = np.empty(10)
    tmp = np.empty(10); aux = np.empty(6); xn = np.empty(10); xs = np.empty(10)
    gv = np.empty(NG); gn = np.empty(NG); gs = np.empty(NG)
    clr = guards_h(x, K, tan_s, gx, gc0, ST, phase, armed, gv)
    t = 0.0
    code = -1
    nrhs = 0
    nev = 0
    while code < 0:
        # k1 at the step's start doubles as the diagnostics' sample
        _sample(x, K, cp, phase, armed, clr, tn, nn, diag, k1, aux)
        nrhs += 1
        hs = h
        timeout = False
        if t + hs >= MAX_STEP_TIME:
            hs = MAX_STEP_TIME - t
            timeout = True
        rk4(x, hs, K, cp, phase, xn, k1, k2, k3, k4, tmp, aux)
        nrhs += 3
        if not _all_finite(xn):
            for i in range(10):
                x[i] = xn[i]
            t += hs
            code = NON_FINITE
            break
        clr = guards_h(xn, K, tan_s, gx, gc0, ST, phase, armed, gn)
        # earliest guard crossing in this step
        best = 2.0
        which = -1
        for gi in range(NG):
            if gv[gi] > 0.0 and gn[gi] <= 0.0:
                # Illinois on θ ∈ (lo, hi]: g(lo) > 0, g(hi) <= 0
                lo = 0.0; hi = 1.0; glo = gv[gi]; ghi = gn[gi]
                side = 0
                it = 0
                while (hi - lo) * hs > EVENT_TOL and it < 100:
                    it += 1
                    th = (lo * ghi - hi * glo) / (ghi - glo)
                    if not (th > lo and th < hi):
                        th = 0.5 * (lo + hi)
                    # keep the interval shrinking: avoid points too close to the ends
                    wid = hi - lo
                    minw = 0.5 * EVENT_TOL / hs
                    if th - lo < minw:
                        th = lo + minw
                    if hi - th < minw:
                        th = hi - minw
                    if lo >= best:  # this root is later than one already found
                        break
                    rk4(x, th * hs, K, cp, phase, xs, k1, k2, k3, k4, tmp, aux)
                    nrhs += 3
                    guards_h(xs, K, tan_s, gx, gc0, ST, phase, armed, gs)
                    gth = gs[gi]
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
                    if wid <= 0.0:
                        break
                if hi < best:
                    best = hi
                    which = gi
        if which < 0:
            for i in range(10):
                x[i] = xn[i]
            t += hs
            for gi in range(NG):
                gv[gi] = gn[gi]
            if timeout:
                code = TIMEOUT
            continue
        # cut the step at the event
        nev += 1
        if best < 1.0:
            rk4(x, best * hs, K, cp, phase, xs, k1, k2, k3, k4, tmp, aux)
            nrhs += 3
        else:
            for i in range(10):
                xs[i] = xn[i]
        for i in range(10):
            x[i] = xs[i]
        t += best * hs
        if which == G_ARM:
            armed = True
        elif which == G_PHASE:
            phase = 1
        elif which == G_TOUCH:
            code = OK
        elif which == G_SKNEE:
            code = STANCE_KNEE
        elif which == G_WKNEE:
            code = SWING_KNEE
        elif which == G_HIP:
            code = HIP
        else:
            code = TORSO_TOP
        clr = guards_h(x, K, tan_s, gx, gc0, ST, phase, armed, gv)
    if code != NON_FINITE:
        _sample(x, K, cp, phase, armed, clr, tn, nn, diag, k1, aux)  # the step's end
        nrhs += 1
    for i in range(10):
        x_end[i] = x[i]
    if code == OK:
        for i in range(10):
            x_next[i] = x[i]
    diag[D_DUR] = t
    diag[D_LEN] = swing_foot_x(x, K) if _all_finite(x) else math.nan
    counts[0] += nrhs
    counts[1] += nev
    return code


@njit(cache=True, parallel=True)
def step_batch(X, K, CP, cidx, slopes_deg, GX, GC, ST, h, x_next, x_end, diag, codes, counts):
    """Batch driver: row r uses controller row CP[cidx[r]] and step size h[cidx[r]], the ground
    of (slopes_deg[r], GX[r], GC[r]) and the shared sine terms ST (K, 2) (see `step_one`).

    counts (N, 2): RHS evaluations and events per row.
    """
    n = X.shape[0]
    for r in prange(n):
        codes[r] = step_one(X[r], K, CP[cidx[r]], slopes_deg[r], GX[r], GC[r], ST, h[cidx[r]], x_next[r],
                            x_end[r], diag[r], counts[r])
