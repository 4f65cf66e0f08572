"""Policy iteration (Howard) on a mesh's arrays: the controller table that maximizes the expected
steps before failure, for the optimal policy of `questions.policies` (array level, below the
questions, so that any layer above the chain may optimize on a mesh).

A table policy chooses controller ``table[i, b]`` at mesh point i when the noisy estimate
e = s + N(0, σn) of the coming slope falls in bin b (bins centred on the mesh's slopes s_j, the
end bins open: `estimate_bins`). For slopes ~ N(µ, σ) binned by eq. 14 (probabilities p_j, or
a given prior), column (c, s_j) of point i carries W[i, (c, j)] = p_j Σ_{b: table[i,b] = c}
P(b | s_j) (`table_weights`). Policy iteration alternates the exact evaluation of the table,
m = (I − γ Q_π)⁻¹ 1 (γ = `DISCOUNT`, so values saturate near 10^7 steps instead of making the
solve ill-conditioned; Q_π in one compiled pass, `table_chain`), and the improvement
table[i, b] = argmax_c Σ_j p_j P(b | s_j) m(M[i, col(c, j)]), keeping a controller unless
another is better by a relative 1e-9 (so it ends). While decisions change, each evaluation is
solved to a relative residual of `LOOSE_RTOL`, from the previous sweep's values; once none
changes, the table is evaluated again to `markov.solve`'s full tolerance and improved once more,
and only a table that survives that sweep is returned (on Fig. 9's σ = 2 sweep: the same 21
tables, entry for entry, with 38% fewer BiCGSTAB iterations).
"""
from __future__ import annotations

import numpy as np
from numba import njit
from scipy.special import ndtr  # the standard normal CDF

from ...errors import UserError
from .markov import (SOLVE_RTOL, chain_from_weights, column_weights, expected_steps, mesh_controllers,
                     slope_probabilities, solve)
from .table_chain import table_transient

SIGMA_N = 1.0       # deg, default std of the one-step slope estimate's noise (the paper gives none)
DISCOUNT = 1 - 1e-7  # of the values inside policy iteration: a horizon of 10^7 steps (well conditioned)
MARGIN = 1e-9        # relative: a decision changes only for a value better by this much
LOOSE_RTOL = 1e-7    # relative residual of the evaluations while decisions still change (the last: SOLVE_RTOL)


def slope_grid(columns) -> tuple[np.ndarray, dict]:
    """(s, {c: column indices}) — the sorted slopes shared by every controller, and for each
    controller the indices of its columns in that order."""
    cols = np.asarray(columns, float)
    idx = {}
    for c in mesh_controllers(cols):
        mine = np.flatnonzero(cols[:, 0] == c)
        idx[c] = mine[np.argsort(cols[mine, 1])]
    s = cols[next(iter(idx.values())), 1]
    if any(not np.array_equal(cols[i, 1], s) for i in idx.values()):
        raise UserError("the mesh's controllers have different slope columns; a switching policy needs one grid")
    return s, idx


def estimate_bins(slopes, sigma_n: float) -> tuple[np.ndarray, np.ndarray]:
    """(edges, P) for the discretized estimate: bins centred on the mesh slopes (the end bins
    open), P[k, b] = P(e in bin b | true slope s_k) for e = s_k + N(0, σn)."""
    s = np.asarray(slopes, float)
    edges = np.r_[-np.inf, (s[1:] + s[:-1]) / 2, np.inf]
    if sigma_n == 0:
        P = (np.arange(len(s))[:, None] == np.arange(len(s))[None, :]).astype(float)
    else:
        P = np.diff(ndtr((edges[None, :] - s[:, None]) / sigma_n), axis=1)
    return edges, P


def choosable(idx, among=None) -> list:
    """The sorted controller ids a switching policy may choose: those of `idx` (the mesh's,
    `slope_grid`), or the subset `among` of them (refused unless two or more of the mesh's)."""
    ids = sorted(idx)
    if among is None:
        return ids
    chosen = sorted({int(c) for c in among})
    missing = [c for c in chosen if c not in idx]
    if missing or len(chosen) < 2:
        raise UserError(f"a switching policy chooses among two or more of the mesh's controllers {ids}, "
                         f"got {chosen}" + (f" ({missing} not on the mesh)" if missing else ""))
    return chosen


def choice_weights(columns, shape, mu, sigma, choice) -> np.ndarray:
    """W (``shape`` = (n, ncol)) from P(c | point, true slope): choice(c, s) -> (n, m) or (m,)
    probabilities, times eq. 14's slope probabilities p(s); a choice that ignores the point gives
    one row, broadcast (`markov.shared_row`: the chain is then built on its fast path, entry for
    entry the same)."""
    s, idx = slope_grid(columns)
    p = slope_probabilities(s, mu, sigma)
    parts = {c: np.asarray(choice(c, s)) * p for c in idx}
    shared = all(v.ndim == 1 for v in parts.values())  # the same row at every point: one row, broadcast
    W = np.zeros(shape[1] if shared else shape)
    for c, cols in idx.items():
        W[..., cols] = parts[c]
    return np.broadcast_to(W, shape) if shared else W


def table_weights(columns, shape, table, P_bin, mu, sigma) -> np.ndarray:
    """W of the table policy (module docstring) for slopes ~ N(µ, σ)."""
    return choice_weights(columns, shape, mu, sigma, lambda c, s: (table == c).astype(float) @ P_bin.T)


def action_values(M, V, joint, idx, out=None) -> np.ndarray:
    """(K, n, nb): [k, i, b] = Σ_s J[s, b] V(M[i, col(c, s)]) (V of the failure state = 0), the
    expected value after the step of choosing c = the k-th controller of `idx` ({c: its columns})
    at point i given estimate bin b (up to the common +1); written into `out` if given."""
    Vext = np.r_[V, 0.0]
    out = np.empty((len(idx), len(M), joint.shape[1])) if out is None else out
    after = np.empty((len(M), joint.shape[0]))
    for k, cols in enumerate(idx.values()):
        np.matmul(_gather(Vext, M, np.asarray(cols), after), joint, out=out[k])
    return out


@njit(cache=True)
def _gather(Vext, M, cols, out):
    """out[i, j] = Vext[M[i, cols[j]]] (numpy's Vext[M[:, cols]] in one pass, into `out`)."""
    for i in range(M.shape[0]):
        for j in range(len(cols)):
            out[i, j] = Vext[M[i, cols[j]]]
    return out


@njit(cache=True)
def _improve(values, table, ids, margin):
    """(table, whether a decision changed): the improvement step on `values` (K, n, nb) of the
    controllers `ids` (sorted): at each (point, bin) the first controller of the largest value,
    where it beats the current one by more than the relative `margin`; else the current one."""
    K, n, nb = values.shape
    out = table.copy()
    changed = False
    for i in range(n):
        for b in range(nb):
            best, arg = values[0, i, b], 0
            for k in range(1, K):
                if values[k, i, b] > best:
                    best, arg = values[k, i, b], k
            now = 0
            while now < K - 1 and ids[now] != table[i, b]:
                now += 1
            if values[now, i, b] < best - margin * abs(best):
                out[i, b] = ids[arg]
                changed = True
    return out, changed


def policy_iteration(M, columns, mu: float, sigma: float, sigma_n: float = SIGMA_N, table=None,
                     max_sweeps: int = 50, among=None, prior=None, on_sweep=None) -> tuple[np.ndarray, np.ndarray]:
    """(table, V): the optimal table over the controllers `among` (default: every controller of
    the mesh) and its values, by policy iteration (module docstring) from `table` (e.g. a
    neighbouring question's) or, by default, the better fixed controller at each point.
    `prior`: the slope columns' probabilities P(s) in slope order, instead of eq. 14's for
    N(µ, σ). ``on_sweep(sweep, V)`` is called after each evaluation."""
    s, idx = slope_grid(columns)
    ids = np.asarray(choosable(idx, among))
    idx = {c: idx[c] for c in ids.tolist()}
    _, P_bin = estimate_bins(s, sigma_n)
    p = slope_probabilities(s, mu, sigma) if prior is None else np.asarray(prior, float)
    if p.shape != s.shape or not (np.all(p >= 0) and abs(p.sum() - 1) < 1e-9):
        raise UserError(f"a slope prior is {len(s)} probabilities summing to 1, one per mesh slope")
    joint = p[:, None] * P_bin
    cols = np.array([idx[c] for c in ids])
    if table is None:  # the better fixed controller at each point
        if prior is None:
            fixed = [fixed_values(M, columns, c, mu, sigma) for c in ids]
        else:  # the fixed controllers' values under the prior, by the same pass as the sweeps'
            one = lambda c: np.full((len(M), len(s)), c)  # noqa: E731
            fixed = [solve(table_transient(M, one(c), cols, ids, p, P_bin), np.ones(len(M)), DISCOUNT) for c in ids]
        table = np.repeat(ids[np.argmax(fixed, axis=0)][:, None], len(s), axis=1)
    V, Q, rtol, values = None, None, LOOSE_RTOL, None
    for sweep in range(1, max_sweeps + 1):
        Q = table_transient(M, table, cols, ids, p, P_bin) if Q is None else Q
        V = solve(Q, np.ones(Q.shape[0]), DISCOUNT, rtol=rtol, x0=V)
        values = action_values(M, V, joint, idx, values)
        improved, changed = _improve(values, table, ids, MARGIN)
        if on_sweep is not None:
            on_sweep(sweep, V)
        if not changed:
            if rtol == SOLVE_RTOL:
                break
            rtol = SOLVE_RTOL  # confirm at full precision: the same table, evaluated again
            continue
        table, Q = improved, None
    return table, V


def best_start(V, starts: dict, ids) -> int:
    """The controller of `starts` ({controller: its nominal point}, those among `ids`) whose
    nominal point has the largest value; values within the decisions' margin are a tie (e.g. both
    near 10^7): the lowest id."""
    cand = sorted(c for c in starts if c in set(np.asarray(ids).tolist()))
    top = max(V[starts[c]] for c in cand)
    return int(next(c for c in cand if V[starts[c]] >= top - MARGIN * abs(top)))


def fixed_values(M, columns, c, mu, sigma) -> np.ndarray:
    """The discounted (`DISCOUNT`) expected steps before failure of fixed controller c from every point."""
    W = np.broadcast_to(column_weights(columns, c, mu, sigma), M.shape)
    return expected_steps(chain_from_weights(M, W), DISCOUNT)
