"""The mesh as a Markov chain (Section IV-C): transition matrices and steps before failure.

Given a closed mesh (points P, map M with the absorbing failure state n, columns (controller,
slope)), a controller c and per-step slopes ~ N(µ, σ) (deg), eq. 14 rounds a slope to the
nearest column slope and clips it to the slope set; so column k of controller c carries the
probability of the slope interval it represents (the end columns carry the tails):

    T[i, M[i, col(c, k)]] += p_k,     T[n, n] = 1.

* `metastable_steps`: N ≈ 1 / (1 - λ2), λ2 the second largest eigenvalue of T (eq. 15; Byl and
  Tedrake 2009) — for the largest eigenvalue below 1 of the transient block.
* `expected_steps`: the exact mean number of steps before failure from each mesh point,
  m = (I - Q)⁻¹ 1 with Q the transient block of T (a sparse solve), and from a distribution.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.stats import norm


def slope_probabilities(slopes_deg, mu: float, sigma: float) -> np.ndarray:
    """p_k for the slope columns (sorted, evenly spaced) under N(mu, sigma), tails at the ends."""
    s = np.asarray(slopes_deg, float)
    if sigma < 0 or not (math.isfinite(mu) and math.isfinite(sigma)):
        raise ValueError(f"slope distribution needs finite mu and sigma >= 0, got {mu}, {sigma}")
    edges = np.r_[-np.inf, (s[1:] + s[:-1]) / 2, np.inf]
    if sigma == 0:
        p = np.histogram([mu], edges)[0].astype(float)
    else:
        p = np.diff(norm.cdf((edges - mu) / sigma))
    return p / p.sum()


def _check_closed(M, n):
    if np.any(M < 0):
        raise ValueError("the mesh is not closed (some points were never expanded): rebuild it "
                         "with max_iterations = 0")


def transition_matrix(mesh: dict, controller: int, mu: float, sigma: float) -> sp.csr_matrix:
    """(n+1) × (n+1) sparse T for one controller used at every step."""
    M, cols = mesh["M"], mesh["columns"]
    n = len(M)
    _check_closed(M, n)
    mine = np.flatnonzero(cols[:, 0] == controller)
    if len(mine) == 0:
        raise ValueError(f"controller {controller!r} is not in this mesh (it has {sorted(set(cols[:, 0].astype(int).tolist()))})")
    order = mine[np.argsort(cols[mine, 1])]
    p = slope_probabilities(cols[order, 1], mu, sigma)
    rows = np.repeat(np.arange(n), len(order))
    dest = M[:, order].ravel()
    vals = np.tile(p, n)
    T = sp.coo_matrix((np.r_[vals, 1.0], (np.r_[rows, n], np.r_[dest, n])), shape=(n + 1, n + 1))
    return T.tocsr()


def metastable_steps(T: sp.csr_matrix) -> tuple[float, float]:
    """(λ2, 1/(1-λ2)) of eq. 15: λ2 = spectral radius of the transient block Q."""
    Q = T[:-1, :-1]
    if Q.shape[0] == 0:
        return 0.0, 1.0
    if Q.shape[0] < 200:
        lam = np.max(np.abs(np.linalg.eigvals(Q.toarray())))
    else:
        lam = float(np.max(np.abs(spla.eigs(Q, k=1, which="LM", return_eigenvectors=False, tol=1e-12, maxiter=10000))))
    lam = float(np.real(lam))
    return lam, (math.inf if lam >= 1 else 1.0 / (1.0 - lam))


def expected_steps(T: sp.csr_matrix) -> np.ndarray:
    """Exact mean number of steps until the failure state, from every mesh point (inf where
    failure is unreachable): m = 1 + Q m, counting the failing step as eq. 15's 1/(1-λ2) does."""
    n = T.shape[0] - 1
    Q = T[:-1, :-1].tocsr()
    reach = _reaches_failure(T)
    out = np.full(n, np.inf)
    idx = np.flatnonzero(reach)
    if len(idx):
        Qr = Q[idx][:, idx]
        A = sp.identity(len(idx), format="csc") - Qr.tocsc()
        out[idx] = spla.spsolve(A, np.ones(len(idx)))
    return out


def _reaches_failure(T) -> np.ndarray:
    """Points from which the failure state is reachable (backward search)."""
    n = T.shape[0] - 1
    R = T.T.tocsr()
    seen = np.zeros(n + 1, bool)
    seen[n] = True
    frontier = [n]
    while frontier:
        nxt = np.unique(R[frontier].indices)
        nxt = nxt[~seen[nxt]]
        seen[nxt] = True
        frontier = nxt.tolist()
    return seen[:n]


def quasi_stationary(T: sp.csr_matrix) -> np.ndarray:
    """The quasi-stationary distribution over mesh points (left Perron vector of Q)."""
    Q = T[:-1, :-1]
    if Q.shape[0] < 200:
        w, v = np.linalg.eig(Q.toarray().T)
        vec = v[:, np.argmax(np.abs(w))]
    else:
        _, v = spla.eigs(Q.T, k=1, which="LM", tol=1e-12, maxiter=10000)
        vec = v[:, 0]
    vec = np.abs(np.real(vec))
    return vec / vec.sum()
