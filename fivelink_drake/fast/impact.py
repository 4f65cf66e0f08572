"""Impact and relabeling (eq. 3) of the five-link walker.

Extended coordinates qe = [q, p] with p the stance foot position; points are
p + Σ c_j e(φ_j) (`dynamics`), so De = [[D, Jmᵀ], [Jm, m_tot I2]] with Jm = Σ_b m_b J_b =
m_tot J_com, and E = [J_swing_foot, I2]. [De -Eᵀ; E 0][q̇e⁺; F] = [De q̇e⁻; 0] with
q̇e⁻ = [q̇⁻, 0]; ṗ⁺ is the trailing (old stance) foot's velocity after the impact. Then the
relabeling of eq. 3 (swap q1 ↔ q2, q3 ↔ q4).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .dynamics import ABS, K_B, K_MTOT, link_sincos, mass_matrix, point_coefficients


# --- impact ---------------------------------------------------------------------------------------
@njit(cache=True)
def impact(K, x_minus, x_plus, impulse, v_trail):
    """Impact + relabeling at pre-impact x_minus (module docstring). Writes x_plus (10),
    impulse (Fx, Fz) on the robot (N s) and the trailing foot's velocity (m/s)."""
    q = x_minus[:5]
    qd = x_minus[5:]
    D = mass_matrix(K, q)
    s = np.empty(5); c = np.empty(5)
    link_sincos(x_minus, s, c)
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

