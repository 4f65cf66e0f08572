"""The transient block of a table policy's chain in one compiled pass (policy iteration's inner loop).

A table policy (`questions.policies.Optimal`) chooses controller ``table[i, b]`` at mesh point i
when the noisy slope estimate falls in bin b. For slopes ~ N(µ, σ) binned to the mesh's slopes
s_j (eq. 14, probabilities p_j) and the estimate's bin probabilities P(b | s_j), column
(c, s_j) of point i carries

    W[i, (c, j)] = p_j Σ_{b : table[i, b] = c} P(b | s_j),

and the transient block is Q[i, M[i, (c, j)]] = Σ W over the columns whose successor is that
point (failure, index n, dropped). `questions.policies.Optimal.column_weights` followed by
`markov.chain_from_weights` and `markov.transient` build the same Q through dense (n, ncol)
arrays and scipy's sort of every row; here one pass over the table's runs of equal controllers
(the bin sum as a difference of cumulative sums) writes each row's distinct successors
directly. Entries agree to rounding (a few ulps), not bit for bit, and a row's entries are not
sorted: this Q serves the evaluation inside policy iteration, whose decisions carry a relative
margin of 1e-9 (`policies.optimal_policy`); a question's own chain is always
`markov.chain_from_weights`.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit
from ...errors import UserError


@njit(cache=True)
def _rows(M, table, cols, ids, p, C):
    """(indptr, indices, data) of Q (module docstring). M (n, ncol) successors (n: failure);
    table (n, nb) controller ids; cols (K, m) the column of controller ids[k] at slope j;
    p (m,) slope probabilities; C (m, nb + 1) cumulative bin probabilities, C[j, 0] = 0."""
    n, nb = table.shape
    K, m = cols.shape
    indptr = np.zeros(n + 1, np.int64)
    indices = np.empty(n * K * m, np.int32)
    data = np.empty(n * K * m)
    where = np.full(n, -1, np.int64)  # position of successor s in the current row, if written
    pos = 0
    for i in range(n):
        start = pos
        b0 = 0
        while b0 < nb:
            c = table[i, b0]
            b1 = b0 + 1
            while b1 < nb and table[i, b1] == c:
                b1 += 1
            k = 0
            while ids[k] != c:
                k += 1
            for j in range(m):
                w = p[j] * (C[j, b1] - C[j, b0])
                s = M[i, cols[k, j]]
                if w > 0.0 and s < n:
                    at = where[s]
                    if at >= start:
                        data[at] += w
                    else:
                        where[s] = pos
                        indices[pos] = s
                        data[pos] = w
                        pos += 1
            b0 = b1
        indptr[i + 1] = pos
    return indptr, indices[:pos].copy(), data[:pos].copy()


def table_transient(M, table, cols, ids, p, P_bin) -> sp.csr_matrix:
    """Q (n × n, CSR, rows unsorted) of the table policy (module docstring). cols: (K, m) column
    indices of the controllers `ids` in slope order (`policies.slope_grid`); p: the slopes'
    probabilities; P_bin: (m, nb) P(estimate bin b | slope s_j) (`policies.estimate_bins`)."""
    M = np.ascontiguousarray(M)
    n = len(M)
    table = np.ascontiguousarray(table, np.int64)
    if table.shape[0] != n:
        raise UserError(f"the table has {table.shape[0]} rows for a mesh of {n} points")
    ids = np.ascontiguousarray(ids, np.int64)
    if not np.all(np.isin(table, ids)):
        raise UserError(f"the table chooses controllers outside {ids.tolist()}")
    C = np.zeros((P_bin.shape[0], P_bin.shape[1] + 1))
    np.cumsum(P_bin, axis=1, out=C[:, 1:])
    indptr, indices, data = _rows(M, table, np.ascontiguousarray(cols, np.int64), ids,
                                  np.ascontiguousarray(p, float), C)
    return sp.csr_matrix((data, indices, indptr), shape=(n, n))
