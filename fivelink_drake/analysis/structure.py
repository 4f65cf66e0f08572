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
    """Rows {pair, n, coordinate, std, residual_std} for coordinates other than q1 and q̇4."""
    P, parent, col, cols = mesh["P"], mesh["origin_parent"], mesh["origin_column"], mesh["columns"]
    cur = np.where(col >= 0, cols[np.maximum(col, 0), 0], -1)
    prev = np.where(parent >= 0, cur[np.maximum(parent, 0)], -1)
    out = []
    for a in np.unique(prev[prev > 0]):
        for b in np.unique(cur[cur > 0]):
            sel = (prev == a) & (cur == b)
            if sel.sum() < min_points:
                continue
            X = P[sel] * DEG
            A = _design(X[:, 0], X[:, 8])
            for i, name in enumerate(NAMES):
                if name in ("q1", "qd4"):
                    continue
                coef, *_ = np.linalg.lstsq(A, X[:, i], rcond=None)
                out.append({"pair": f"{int(a)}->{int(b)}", "n": int(sel.sum()), "coordinate": name,
                            "std": float(X[:, i].std()), "residual_std": float((X[:, i] - A @ coef).std())})
    return out


def format_table(rows) -> str:
    lines = [f"{'pair':6} {'n':>7} {'coord':5} {'std':>9} {'resid':>9}"]
    lines += [f"{r['pair']:6} {r['n']:7d} {r['coordinate']:5} {r['std']:9.3f} {r['residual_std']:9.3f}" for r in rows]
    return "\n".join(lines)
