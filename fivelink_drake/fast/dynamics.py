"""Rigid-body terms of the five-link walker in the swing phase: D(q), H(q, q̇), point kinematics.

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

Layouts (flat float arrays, SI units, radians)::

  P (NP = 13): `ModelParameters.as_array()` = [m_torso, m_femur, m_tip, I_torso, I_femur, I_tip,
          l_torso, l_femur, l_tip, p_torso, p_femur, p_tip, g];
  K (NK = 35): `model_constants(P)`: a (25, row-major), b (5), m_tot, g, l_torso, l_femur, l_tip.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

NP = 13
NK = 35
K_A, K_B, K_MTOT, K_G, K_LT, K_LF, K_LTIP = 0, 25, 30, 31, 32, 33, 34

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
    """K (NK) from P (NP): a_ij, b_j of the module docstring, m_tot, g and the link lengths."""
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
def link_trig(x):
    """(sin φ_j, cos φ_j) as two 5-tuples for the absolute link angles φ = ABS q at state x."""
    q1, q2, q3, q4, q5 = x[0], x[1], x[2], x[3], x[4]
    ph0 = q5 + q1 + q3
    ph1 = q5 + q1
    ph3 = q5 + q2
    ph4 = q5 + q2 + q4
    s = (math.sin(ph0), math.sin(ph1), math.sin(q5), math.sin(ph3), math.sin(ph4))
    c = (math.cos(ph0), math.cos(ph1), math.cos(q5), math.cos(ph3), math.cos(ph4))
    return s, c


@njit(cache=True, inline="always")
def link_trig_q1(x, s, c):
    """`link_trig(x)` given the (s, c) of a state with the same q2..q5: only φ0 = q5 + q1 + q3
    and φ1 = q5 + q1 recomputed (the same arithmetic as `link_trig`, so the same bits)."""
    ph0 = x[4] + x[0] + x[2]
    ph1 = x[4] + x[0]
    return ((math.sin(ph0), math.sin(ph1), s[2], s[3], s[4]),
            (math.cos(ph0), math.cos(ph1), c[2], c[3], c[4]))


@njit(cache=True, inline="always")
def link_sincos(x, s, c):
    """sin φ_j and cos φ_j of the absolute link angles φ = ABS q at state x, into s, c (5)."""
    st, ct = link_trig(x)
    for j in range(5):
        s[j] = st[j]
        c[j] = ct[j]


@njit(cache=True, inline="always")
def link_omega(x):
    """φ̇ = ABS q̇ (rad/s) at state x as a 5-tuple."""
    return (x[9] + x[5] + x[7], x[9] + x[5], x[9], x[9] + x[6], x[9] + x[6] + x[8])


@njit(cache=True, inline="always")
def link_rates(x, w):
    """φ̇ = ABS q̇ (rad/s) at state x, into w (5)."""
    wt = link_omega(x)
    for j in range(5):
        w[j] = wt[j]


@njit(cache=True)
def phi_dynamics(K, x, M, hG):
    """M(φ) (5×5) and h + G (5) in absolute angles at state x."""
    s = np.empty(5); c = np.empty(5); w = np.empty(5)
    link_sincos(x, s, c)
    link_rates(x, w)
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
def point_terms(K, q):
    """sin and cos of the absolute link angles at q, and `point_coefficients`."""
    x = np.zeros(10)
    x[:5] = q
    s = np.empty(5); c = np.empty(5)
    link_sincos(x, s, c)
    return s, c, point_coefficients(K)


@njit(cache=True)
def points(K, q):
    """(6, 2) positions (x, z) in the order of `point_coefficients`."""
    s, c, C = point_terms(K, q)
    out = np.zeros((6, 2))
    for p in range(6):
        for j in range(5):
            out[p, 0] -= C[p, j] * s[j]
            out[p, 1] += C[p, j] * c[j]
    return out


@njit(cache=True)
def point_jacobians(K, q):
    """(6, 2, 5) Jacobians of the points' (x, z) with respect to q̇."""
    s, c, C = point_terms(K, q)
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
    link_sincos(x, s, c)
    link_rates(x, w)
    C = point_coefficients(K)
    out = np.zeros((6, 2))
    for p in range(6):
        for j in range(5):
            out[p, 0] += C[p, j] * s[j] * w[j] * w[j]
            out[p, 1] -= C[p, j] * c[j] * w[j] * w[j]
    return out

