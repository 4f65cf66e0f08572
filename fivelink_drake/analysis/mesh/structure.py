"""How two-dimensional is the mesh? (Section IV-B: "q2, q5 on flat surfaces over (q1, q̇4)").

For every controller pair (controller of the step that led to the parent point → controller of
the step that produced the point), each coordinate is fitted by a quadratic polynomial in
(q1, q̇4) by least squares; the table reports the raw spread (std) and the residual spread of
the fit, in degrees or deg/s. A quasi-2-D manifold shows as residuals far below the raw spread.
"""
from __future__ import annotations

import numpy as np

NAMES = ("q1", "q2", "q3", "q4", "q5", "qd1", "qd2", "qd3", "qd4", "qd5")
DEG = 180 / np.pi


def _design(q1, qd4):
    return np.column_stack([np.ones_like(q1), q1, qd4, q1 ** 2, q1 * qd4, qd4 ** 2])


def quasi_2d_spread(mesh: dict, min_points: int = 12) -> list[dict]:
    """Rows {pair, n, coordinate, std, residual_std} of a mesh's points (`spread_by_pair`), each
    point's pair taken from the transition that created it and the one that created its parent."""
    parent, col, cols = mesh["origin_parent"], mesh["origin_column"], mesh["columns"]
    cur = np.where(col >= 0, cols[np.maximum(col, 0), 0], -1)
    prev = np.where(parent >= 0, cur[np.maximum(parent, 0)], -1)
    return spread_by_pair(mesh["P"], prev, cur, min_points)


def spread_by_pair(states, previous, current, min_points: int = 12) -> list[dict]:
    """Rows {pair, n, coordinate, std, residual_std} for coordinates other than q1 and q̇4.

    states: (N, 10) pre-impact states (rad, rad/s); previous, current: (N,) the controller of
    the step before the one that ended in each state and of that step (ids > 0; others are
    left out). Pairs with fewer than `min_points` states are left out. std and residual_std in
    deg or deg/s.
    """
    P, prev, cur = np.asarray(states, float).reshape(-1, 10), np.asarray(previous), np.asarray(current)
    out = []
    for a in np.unique(prev[prev > 0]):
        for b in np.unique(cur[cur > 0]):
            sel = (prev == a) & (cur == b)
            if sel.sum() < min_points:
                continue
            X = P[sel] * DEG
            for i, name in enumerate(NAMES):
                if name in ("q1", "qd4"):
                    continue
                fit = quadratic_fit(P[sel], i)
                out.append({"pair": f"{int(a)}->{int(b)}", "n": int(sel.sum()), "coordinate": name,
                            "std": float(X[:, i].std()), "residual_std": float((X[:, i] - fit).std())})
    return out


def quadratic_fit(states, i: int) -> np.ndarray:
    """Coordinate i of (N, 10) states (rad, rad/s) fitted by least squares as a quadratic
    polynomial in (q1, q̇4): the fitted values in deg or deg/s."""
    X = np.asarray(states, float).reshape(-1, 10) * DEG
    A = _design(X[:, 0], X[:, 8])
    coef, *_ = np.linalg.lstsq(A, X[:, i], rcond=None)
    return A @ coef


def format_table(rows) -> str:
    lines = [f"{'pair':6} {'n':>7} {'coord':5} {'std':>9} {'resid':>9}"]
    lines += [f"{r['pair']:6} {r['n']:7d} {r['coordinate']:5} {r['std']:9.3f} {r['residual_std']:9.3f}" for r in rows]
    return "\n".join(lines)
