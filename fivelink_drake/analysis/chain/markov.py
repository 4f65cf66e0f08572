"""The mesh as a Markov chain (Section IV-C): transition matrices and steps before failure.

Given a closed mesh (points P, map M with the absorbing failure state n, columns (controller,
slope)), a controller c and per-step slopes ~ N(µ, σ) (deg), eq. 14 rounds a slope to the
nearest column slope and clips it to the slope set; so column k of controller c carries the
probability of the slope interval it represents (the end columns carry the tails):

    T[i, M[i, col(c, k)]] += p_k,     T[n, n] = 1.

`column_weights` gives these p per column for a fixed controller or for ``"random"`` (each
controller with probability 1/2 at every step, independently of the slope): the same T then
sums over both controllers' columns. Zero weights are not stored (they are not edges).

* `metastable_steps`: N ≈ 1 / (1 - λ2), λ2 the second largest eigenvalue of T (eq. 15; Byl and
  Tedrake 2009) — for the largest eigenvalue below 1 of the transient block.
* `expected_steps`: the exact mean number of steps before failure from each mesh point,
  m = (I - Q)⁻¹ 1 with Q the transient block of T (a sparse solve), and from a distribution.
"""
from __future__ import annotations

import math
import warnings
from ...errors import UserError

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse import csgraph
from scipy.special import ndtr  # the standard normal CDF (scipy.stats costs ~0.8 s to import)


def slope_probabilities(slopes_deg, mu: float, sigma: float) -> np.ndarray:
    """p_k for the slope columns (sorted, evenly spaced) under N(mu, sigma), tails at the ends."""
    s = np.asarray(slopes_deg, float)
    if sigma < 0 or not (math.isfinite(mu) and math.isfinite(sigma)):
        raise UserError(f"slope distribution needs finite mu and sigma >= 0, got {mu}, {sigma}")
    edges = np.r_[-np.inf, (s[1:] + s[:-1]) / 2, np.inf]
    if sigma == 0:
        p = np.histogram([mu], edges)[0].astype(float)
    else:
        p = np.diff(ndtr((edges - mu) / sigma))
    return p / p.sum()


def _check_closed(M, n):
    if np.any(M < 0):
        raise UserError("the mesh is not closed (some points were never expanded): rebuild it "
                         "with max_iterations = 0, or with frontier_closure = true")


def mesh_controllers(columns) -> list:
    return sorted(set(np.asarray(columns)[:, 0].astype(int).tolist()))


def column_weights(columns, controller, mu: float, sigma: float) -> np.ndarray:
    """Probability of every column (controller, slope) at a step: eq. 14's slope bins of
    N(mu, sigma) for the chosen controller (an id, or "random": each controller 1/2)."""
    cols = np.asarray(columns, float)
    ids = mesh_controllers(cols)
    if isinstance(controller, str) and controller == "random":
        if len(ids) < 2:
            raise UserError(f"random switching needs a mesh with two controllers; this one has only {ids} "
                             "(a scoped mesh: ask for that controller, or use the default mesh)")
        chosen = ids
    else:
        try:
            chosen = [int(controller)]
        except (TypeError, ValueError):
            chosen = [None]
        if chosen[0] not in ids:
            raise UserError(f"controller {controller!r} is not in this mesh (it has {ids}"
                             + ("; or use 'random')" if len(ids) > 1 else ": a scoped mesh)"))
    w = np.zeros(len(cols))
    for c in chosen:
        mine = np.flatnonzero(cols[:, 0] == c)
        order = mine[np.argsort(cols[mine, 1])]
        w[order] = slope_probabilities(cols[order, 1], mu, sigma) / len(chosen)
    return w


def mass_outside(columns, mu: float, sigma: float) -> float:
    """Probability that N(mu, sigma) draws a slope beyond half a slope step outside the mesh's
    slope set (eq. 14 clips it to the end column)."""
    s = np.unique(np.asarray(columns, float)[:, 1])
    half = (s[1] - s[0]) / 2 if len(s) > 1 else 0.5
    lo, hi = s[0] - half, s[-1] + half
    if sigma == 0:
        return float(not lo <= mu <= hi)
    return float(ndtr((lo - mu) / sigma) + ndtr((mu - hi) / sigma))


def start_controller(controller, ids) -> int:
    """The controller whose nominal (level-ground) state starts a life: the id itself, or for
    "random" and switching policies (objects with a ``start`` attribute) that attribute /
    the mesh's first controller."""
    if isinstance(controller, str) and controller == "random":
        return int(ids[0])
    if hasattr(controller, "column_weights"):
        return int(getattr(controller, "start", ids[0]))
    return int(controller)


def point_weights(mesh: dict, controller, mu: float, sigma: float) -> np.ndarray:
    """W (n, ncol): the probability of each column (controller, slope) at a step from each point.
    A fixed id or "random" gives the same row everywhere (`column_weights`); a policy object
    (`analysis.questions.policies.Policy`) gives its own rows, ``controller.column_weights(mesh, mu, sigma)``."""
    if hasattr(controller, "column_weights"):
        return np.asarray(controller.column_weights(mesh, mu, sigma), float)
    w = column_weights(mesh["columns"], controller, mu, sigma)
    return np.broadcast_to(w, mesh["M"].shape)


def shared_row(W) -> bool:
    """Whether W (n, ncol) is one row shared by every point (`point_weights` of a controller id
    or "random": a broadcast, not a copy), so W[0] stands for all of it."""
    W = np.asarray(W)
    return W.ndim == 2 and W.strides[0] == 0


def chain_from_weights(M, W, keep=None, fail=None) -> sp.csr_matrix:
    """T = Σ_k diag(W[:, k]) onehot(M[:, k]) plus the absorbing failure state n (T[n, n] = 1).
    ``fail`` (n,): a further probability of failing on the step from each point, outside the
    columns (a gap stepped into, `questions.footstep`), as one more column whose successor is
    failure.
    ``keep`` (sorted point indices, closed under T as `reachable_points` gives them): T on those
    points plus failure, built directly — entry for entry ``restrict(chain_from_weights(M, W), keep)``
    without the full chain's arrays (a 4.3 M-entry chain: ~0.3 s of copies less); for a ``keep``
    that is not closed, the same matrix to rounding (duplicates summed in another order)."""
    _check_closed(M, len(M))
    W = np.asarray(W)
    if fail is not None:
        M, W = np.c_[M, np.full(len(M), len(M), M.dtype)], np.c_[W, np.asarray(fail, float)]
    broadcast = shared_row(W)
    inside = True  # every successor a point of the chain or failure (M was checked closed)
    if keep is not None:
        label = np.full(len(M) + 1, -1, dtype=M.dtype)
        label[keep], label[len(M)] = np.arange(len(keep)), len(keep)
        M = label[M[keep]]
        W = np.broadcast_to(W[0], M.shape) if broadcast else W[keep]
        inside = bool(np.all(M >= 0))
    n = len(M)
    # Each array is written once, the failure row's entry in its last slot: memory touched for
    # the first time is slow here (a 19 MB gather took 94 ms in a fresh process, 29 ms the next
    # time), so the np.r_ / np.tile copies are avoided.
    if broadcast and inside:  # the same entries as the general case, in the same order
        cols = np.flatnonzero(W[0] > 0)
        data, succ = np.empty(n * len(cols) + 1), np.empty(n * len(cols) + 1, M.dtype)
        data[:-1].reshape(n, len(cols))[:] = W[0, cols]
        succ[:-1].reshape(n, len(cols))[:] = M if len(cols) == M.shape[1] else np.take(M, cols, axis=1)
        indptr = np.arange(n + 2) * len(cols)
        indptr[-1] = indptr[-2] + 1
    else:  # per-row weights, or entries leaving `keep` (M < 0), dropped as `restrict` drops them
        edge = (W > 0) & (M >= 0)
        indptr = np.r_[0, np.cumsum(edge.sum(axis=1)), 0]
        indptr[-1] = indptr[-2] + 1
        data, succ = np.empty(indptr[-1]), np.empty(indptr[-1], M.dtype)
        data[:-1], succ[:-1] = W[edge], M[edge]
    data[-1], succ[-1] = 1.0, n
    T = sp.csr_matrix((data, succ, indptr), shape=(n + 1, n + 1))
    T.sum_duplicates()
    return T


def reachable_points(M, W, start: int) -> np.ndarray:
    """Sorted indices of the points reachable from `start` along the steps of positive weight
    (`reachable_from` on ``chain_from_weights(M, W)``, without building the chain): a
    breadth-first search over M's successor lists, one level at a time (each level's new points
    marked in a mask: cheaper than sorting them, the same set)."""
    n = len(M)
    W = np.asarray(W)
    cols = np.flatnonzero(W[0] > 0) if shared_row(W) else None
    seen = np.zeros(n + 1, bool)
    seen[n] = seen[start] = True  # failure (index n) is never expanded
    level = np.array([int(start)])
    while len(level):
        fresh = np.zeros(n + 1, bool)
        fresh[M[level[:, None], cols] if cols is not None else M[level][W[level] > 0]] = True
        fresh &= ~seen
        seen |= fresh
        level = np.flatnonzero(fresh)
    return np.flatnonzero(seen[:n])


def transition_matrix(mesh: dict, controller, mu: float, sigma: float) -> sp.csr_matrix:
    """(n+1) × (n+1) sparse T for a controller (id or "random") or a policy used at every step."""
    return chain_from_weights(mesh["M"], point_weights(mesh, controller, mu, sigma))


def metastable_steps(T: sp.csr_matrix) -> tuple[float, float]:
    """(λ2, 1/(1-λ2)) of eq. 15: λ2 = spectral radius of the transient block Q."""
    return eq15_steps(perron(T)[0])


def eq15_steps(lam: float) -> tuple[float, float]:
    """(λ2 clipped to 1, eq. 15's 1/(1-λ2); inf at λ2 = 1)."""
    lam = min(float(lam), 1.0)
    return lam, (math.inf if lam >= 1 - 1e-12 else 1.0 / (1.0 - lam))


def perron(T: sp.csr_matrix, Q=None) -> tuple[float, np.ndarray]:
    """(λ2, quasi-stationary distribution): the spectral radius of the transient block Q and
    its left Perron vector normalised to sum 1 (one eigen-solve serves eq. 15 and the QSD).
    ``Q``: `transient(T)` when the caller has it already."""
    Q = transient(T) if Q is None else Q
    if Q.shape[0] == 0:
        return 0.0, np.zeros(0)
    if Q.shape[0] < 200:
        w, v = np.linalg.eig(Q.toarray().T)
        j = int(np.argmax(np.abs(w)))
        lam, vec = np.abs(w[j]), v[:, j]
    else:
        # A fixed start vector (ARPACK's default is random): the same chain gives the same
        # digits on every run, so guided meshes are reproducible. Uniform overlaps the Perron vector.
        start = np.full(Q.shape[0], 1.0 / Q.shape[0])
        w, v = spla.eigs(Q.T, k=1, which="LM", tol=1e-12, maxiter=10000, v0=start)
        lam, vec = np.abs(w[0]), v[:, 0]
    vec = np.abs(np.real(vec))
    return float(np.real(lam)), vec / vec.sum()


def expected_steps(T: sp.csr_matrix, discount: float = 1.0, Q=None, lam: float | None = None) -> np.ndarray:
    """Exact mean number of steps until the failure state, from every mesh point: m = 1 + Q m,
    counting the failing step as eq. 15's 1/(1-λ2) does. Infinite where the walker never fails
    with positive probability: at points from which failure is unreachable, *and* at points from
    which such a point is reachable (an immortal set, e.g. points snapped onto themselves —
    `immortal_reachable`). With discount γ < 1, m = 1 + γ Q m instead (finite everywhere, at most
    1/(1-γ); well conditioned where m would be astronomically large). ``Q``: `transient(T)` if
    at hand. ``lam``: Q's spectral radius (`perron`) if at hand: below 1 − 1e-9, the solve is tried
    on all points first and kept when its m certifies itself (`_certifies`), which skips the
    immortal-set search (two graph searches and a transpose of T)."""
    n = T.shape[0] - 1
    Q = transient(T) if Q is None else Q
    if discount >= 1 and lam is not None and lam < 1 - 1e-9 and n > 0:
        with warnings.catch_warnings():  # a speculative solve: a singular system is caught below
            warnings.simplefilter("ignore", spla.MatrixRankWarning)
            m = solve(Q, np.ones(n))
        if _certifies(Q, m):
            return m
    finite = ~_reaches_immortal(T) if discount >= 1 else np.ones(n, bool)
    out = np.full(n, np.inf)
    idx = np.flatnonzero(finite)
    if len(idx):
        Qr = Q if len(idx) == n else Q[idx][:, idx]  # exact: no edge leaves `finite` (it is closed under T)
        out[idx] = solve(Qr, np.ones(len(idx)), discount)
    return out


def _certifies(Q, m) -> bool:
    """Whether m proves that failure is reachable from every point: m > 0 with Q m < m row by
    row bounds Q's spectral radius by max_i (Q m)_i / m_i < 1 (Collatz–Wielandt), and a
    closed set of points that never fail would have spectral radius 1. A solve that went wrong
    (an immortal set makes I − Q singular) fails the test, and the exact search decides."""
    return bool(np.all(np.isfinite(m)) and np.all(m >= 1.0 - 1e-6) and np.all(m - Q @ m >= 0.5))


def _reaches_immortal(T) -> np.ndarray:
    """Points that can reach a point from which failure is unreachable (those points included)."""
    return _reaching(T, np.flatnonzero(~_reaches_failure(T)))


def immortal_reachable(T, start: int) -> int:
    """How many points reachable from `start` never fail (failure unreachable from them): any
    makes the mean life from `start` infinite in the chain."""
    keep = reachable_from(T, start)
    return int(np.sum(~_reaches_failure(T)[keep]))


DIRECT_MAX = 3000  # states up to which (I - Q) m = 1 is solved directly (SuperLU)
SOLVE_RTOL = 1e-11  # relative residual of the iterative solves


def solve(Q, b, gamma: float = 1.0, rtol: float = SOLVE_RTOL, x0=None):
    """x with (I − γQ) x = b, Q a chain's transient block (CSR): direct for small chains;
    BiCGSTAB for large ones (SuperLU's fill-in makes the direct solve take ~20 s at 10^4 states
    with 40 entries a row) on the operator x ↦ x − γQx (I − γQ is never formed: that copy cost
    as much as the solve), from ``x0`` (default 0; e.g. a neighbouring system's solution),
    to a relative residual ``rtol``, checked, direct as fallback."""
    n = Q.shape[0]
    if n <= DIRECT_MAX:
        return spla.spsolve(_i_minus(Q, gamma), b)
    A = spla.LinearOperator((n, n), matvec=lambda x: x - gamma * (Q @ x), dtype=float)
    try:
        x, info = spla.bicgstab(A, b, x0=x0, rtol=rtol, atol=0.0, maxiter=50 * n, callback=_stop_if_diverged)
    except _Diverged:  # overflowed: every later iterate is NaN, and 50 n iterations of it took hours
        x, info = None, -1
    if info == 0 and np.linalg.norm(A @ x - b) <= 10 * rtol * np.linalg.norm(b) * max(1.0, np.abs(x).max()):
        return x
    return spla.spsolve(_i_minus(Q, gamma), b)


class _Diverged(ArithmeticError):
    pass


def _stop_if_diverged(xk):
    """BiCGSTAB's callback: stop at the first non-finite iterate (the direct solve follows)."""
    if not np.isfinite(xk).all():
        raise _Diverged


def _i_minus(Q, gamma: float) -> sp.csc_matrix:
    return (sp.identity(Q.shape[0], format="csc") - gamma * Q).tocsc()


def reachable_from(T, start) -> np.ndarray:
    """Indices of the transient states reachable from `start` (an index) under T, sorted."""
    n = T.shape[0] - 1
    seen = csgraph.breadth_first_order(sp.csr_matrix(T), int(start), directed=True, return_predecessors=False)
    return np.sort(seen[seen != n])


def restrict(T, keep) -> sp.csr_matrix:
    """T on the states `keep` plus the failure state (the last one); entries leaving `keep` other
    than to failure are dropped (none when `keep` is closed under T, as `reachable_from` is).
    Row selection and a monotone relabelling of the columns (keep is sorted): 0.10 s instead
    of the column fancy index's 0.24 s on a 90,000-point chain (cProfile), entry for entry."""
    T = sp.csr_matrix(T)
    n = T.shape[0] - 1
    idx = np.r_[keep, n]
    sub = T[idx]
    label = np.full(n + 1, -1, dtype=sub.indices.dtype)
    label[idx] = np.arange(len(idx))
    cols = label[sub.indices]
    if np.all(cols >= 0):
        return sp.csr_matrix((sub.data, cols, sub.indptr), shape=(len(idx), len(idx)))
    rows = np.repeat(np.arange(len(idx)), np.diff(sub.indptr))
    ok = cols >= 0
    return sp.csr_matrix((sub.data[ok], (rows[ok], cols[ok])), shape=(len(idx), len(idx)))


def transient(T) -> sp.csr_matrix:
    """Q: the transient block T[:-1, :-1] (CSR). Callers answering several questions of one
    chain slice it once and pass it on (`perron`, `expected_steps`, ... take ``Q=``). The first
    n rows without their entries in column n: entry for entry the slice, without its copies."""
    T = sp.csr_matrix(T)
    n = T.shape[0] - 1
    end = T.indptr[n]
    inside = T.indices[:end] != n
    rows = np.searchsorted(T.indptr, np.flatnonzero(~inside), side="right") - 1  # of the failure entries
    indptr = T.indptr[:n + 1] - np.r_[0, np.cumsum(np.bincount(rows, minlength=n))].astype(T.indptr.dtype)
    return sp.csr_matrix((T.data[:end][inside], T.indices[:end][inside], indptr), shape=(n, n))


def failure_distance(T, dilate=None, reverse=None) -> np.ndarray:
    """The fewest steps from each point to the failure state along edges of T (backward
    breadth-first search; inf where failure is unreachable). ``dilate(points) -> points``: each
    level's newly reached points are replaced by this superset before the next level is searched
    from it (the model-error margin of `analysis.questions.safety`); each point enters a search once.
    ``reverse``: the transpose of T's pattern (CSR, row j: the states with an edge into j) when the
    caller builds it directly; T is then not read."""
    R = sp.csr_matrix(T).T.tocsr() if reverse is None else reverse
    n = R.shape[0] - 1
    dist = np.full(n + 1, np.inf)
    dist[n] = 0
    searched = np.zeros(n + 1, bool)
    searched[n] = True
    frontier, d = np.array([n]), 0
    while len(frontier):
        d += 1
        nxt = np.unique(R[frontier].indices)
        nxt = nxt[~np.isfinite(dist[nxt])]
        dist[nxt] = d
        if dilate is not None and len(nxt):
            nxt = np.asarray(dilate(nxt), dtype=np.int64)
            nxt = nxt[~searched[nxt]]
        searched[nxt] = True
        frontier = nxt
    return dist[:n]


def _reaches_failure(T) -> np.ndarray:
    """Points from which the failure state is reachable."""
    return _reaching(T, [T.shape[0] - 1])


def _reaching(T, targets) -> np.ndarray:
    """(n,) bool over the transient states: those from which some state of `targets` is
    reachable along T's edges (targets included) — one backward breadth-first search, from a
    super-source pointing at all targets when there are several."""
    size = T.shape[0]
    targets = np.asarray(targets, dtype=np.int64)
    if not len(targets):
        return np.zeros(size - 1, bool)
    back = sp.csr_matrix(T).T.tocsr()
    if len(targets) == 1:
        graph, source = back, int(targets[0])
    else:
        src = sp.csr_matrix((np.ones(len(targets)), (np.zeros(len(targets), np.int64), targets)), shape=(1, size))
        graph, source = sp.bmat([[back, None], [src, sp.csr_matrix((1, 1))]], format="csr"), size
    seen = csgraph.breadth_first_order(graph, source, directed=True, return_predecessors=False)
    out = np.zeros(graph.shape[0], bool)
    out[seen] = True
    return out[:size - 1]


def quasi_stationary(T: sp.csr_matrix) -> np.ndarray:
    """The quasi-stationary distribution over mesh points (left Perron vector of Q)."""
    return perron(T)[1]
