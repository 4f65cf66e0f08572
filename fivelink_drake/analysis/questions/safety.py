"""Safe sets of the mesh under bounded per-step slopes (Section IV-C, Figs. 7–8).

For per-step slopes bounded to [a, b] (deg, on the mesh's slope grid) and a set C of allowed
controllers, the admissible columns are K = {(c, s) : c ∈ C, a ≤ s ≤ b}. A mesh point is
*safe* when no sequence of admissible columns leads from it to the failure state along the
mesh's map M (eq. 14): the greatest set S with M[i, k] ∈ S for all i ∈ S, k ∈ K. Its
complement, the *unsafe* set, is everything from which failure is reachable by admissible
edges, found by one backward breadth-first search from the failure state
(`markov.failure_distance`): the search's level is the fewest steps an adversary needs to
make the point fail (the paper: "most of the unsafe states are in fact guaranteed to fail
within the next step or two").

Policies (`POLICIES`): ``"1"`` and ``"2"`` (one controller at every step) and
``"switching"`` — both controllers admissible at every step, i.e. safe for *any* switching
sequence, the paper's reading of Figs. 7–8 (the adversary picks slope and controller).

Widest bounds (`widest_bounds`): S shrinks as [a, b] widens, so for each lower bound a the
admissible upper bounds form a range a…b*(a); the *maximal* intervals are the [a, b*(a)] not
inside another such interval, and the *widest* is the maximal one of largest width b - a
(ties: more safe points, then nearest to level ground). Paper: controller 1 −7…+4, controller 2
−10…+3, switching −5…+3 (`PAPER_BOUNDS`).

`adversary_scores` ranks the states for the greedy adversary of `truth.safety_check`, which
checks the claims by full simulation.

Margin (``margin`` R, mesh metric units; `fivelink safety --margin`): the chain moves a cell
to its point's successor, the true state anywhere in the cell lands near it instead. With R > 0
the adversary may also put the state on any point within R of each successor, so a point is
safe only if its admissible successors stay R away from the unsafe set — a safe set robust to a
bounded model error of R (R = 0: the paper's definition).
"""
from __future__ import annotations

import functools
import math
from collections import Counter

import numpy as np

import scipy.sparse as sp
from scipy.sparse import csgraph

from ...errors import UserError
from ..chain.markov import _check_closed, failure_distance, mesh_controllers

PAPER_BOUNDS = {"1": (-7.0, 4.0), "2": (-10.0, 3.0), "switching": (-5.0, 3.0)}


def policies(columns) -> dict:
    """{"1": (1,), "2": (2,), "switching": (1, 2)} for the mesh's controllers."""
    ids = mesh_controllers(columns)
    out = {str(c): (c,) for c in ids}
    if len(ids) > 1:
        out["switching"] = tuple(ids)
    return out


def mesh_slopes(columns) -> np.ndarray:
    return np.unique(np.asarray(columns, float)[:, 1])


def check_bounds(columns, bounds) -> tuple[float, float]:
    """(a, b) as mesh slopes (deg); ValueError naming the mesh's slope grid otherwise."""
    s = mesh_slopes(columns)
    a, b = (float(v) for v in bounds)
    grid = f"the mesh's slopes {s[0]:g}…{s[-1]:g} deg" + (f" in steps of {s[1] - s[0]:g}" if len(s) > 1 else "")
    for name, v in (("lower", a), ("upper", b)):
        if not (math.isfinite(v) and np.any(np.isclose(s, v, atol=1e-9))):
            raise UserError(f"the {name} bound {v:g} deg is not one of {grid}")
    if a > b:
        raise UserError(f"the lower bound {a:g} deg is above the upper bound {b:g} deg: give A <= B")
    return a, b


def admissible(columns, controllers, bounds) -> np.ndarray:
    """Indices of the columns (c, s) with c in `controllers` and a <= s <= b."""
    cols = np.asarray(columns, float)
    a, b = bounds
    ok = np.isin(cols[:, 0].astype(int), list(controllers)) & (cols[:, 1] >= a - 1e-9) & (cols[:, 1] <= b + 1e-9)
    return np.flatnonzero(ok)


def levels(mesh: dict, controllers, bounds, margin: float = 0.0) -> np.ndarray:
    """Fewest admissible steps from each point to failure (inf = safe): the backward search of
    the module docstring on the graph of admissible edges i → M[i, k], k ∈ K. With ``margin``
    R > 0 (mesh metric units) the adversary may also move the state, after every step, to any
    point within R of the chain's successor (`_ball_dilation`)."""
    R = _reverse_edges(mesh["M"], admissible(mesh["columns"], controllers, bounds))
    return failure_distance(None, _ball_dilation(mesh, margin) if margin > 0 else None, reverse=R)


def _reverse_edges(M, columns) -> sp.csr_matrix:
    """The admissible edges i → M[i, k], k ∈ `columns`, reversed: row j of the (n+1)-square CSR
    pattern lists the points with such an edge into j (n: the failure state) — the pattern of
    ``chain_from_weights(M, W).T`` for W one on those columns. Filtered from every column's
    reversed edges (`_all_reverse_edges`, sorted once per mesh), so no sort per bound."""
    dest, src, col = _all_reverse_edges(M)
    keep = np.zeros(M.shape[1], bool)
    keep[columns] = True
    use = keep[col]
    n = len(M)
    indptr = np.r_[0, np.cumsum(np.bincount(dest[use], minlength=n + 1))]
    return sp.csr_matrix((np.ones(int(indptr[-1]), bool), src[use], indptr), shape=(n + 1, n + 1))


_REVERSED = []  # [(M, (dest, src, col))]: the last mesh's, held by reference (not by id)


def _all_reverse_edges(M):
    """Every edge i → M[i, k] as (successor, point, column) arrays sorted by successor."""
    if _REVERSED and _REVERSED[0][0] is M:
        return _REVERSED[0][1]
    _check_closed(M, len(M))
    n, ncol = M.shape
    succ = np.asarray(M).ravel()
    order = np.argsort(succ, kind="stable")
    edges = (succ[order], (order // ncol).astype(np.int64), (order % ncol).astype(np.int64))
    _REVERSED[:] = [(M, edges)]
    return edges


def _ball_dilation(mesh: dict, margin: float):
    """`markov.failure_distance`'s ``dilate`` for a bounded model error: a point is unsafe at
    level d when an admissible edge leads to a point *within `margin`* of one unsafe at level
    < d (or to failure). The chain's successor of a cell is its point's successor, while the
    true state anywhere in the cell lands near it, not on it (a safe start fell in simulation
    after its true state had been nearest an unsafe point); the margin covers that difference.
    The pairs of points within `margin` (mesh metric) are found once per mesh and margin
    (`_neighbours`): the widest-bounds search calls this for ~40 bounds."""
    near = _neighbours(mesh, margin)

    def dilate(points):
        return np.union1d(points, near[points].indices)
    return dilate


_NEIGHBOURS = []  # [(P, metric, margin, graph)]: the last mesh's, held by reference (not by id)


def _neighbours(mesh: dict, margin: float):
    """CSR graph of the point pairs within `margin` of each other (`nearest.NearestPoint`'s
    k-d tree on the metric coordinates), cached for the last (points, metric, margin)."""
    from ..chain.nearest import NearestPoint
    P, L = mesh["P"], mesh["metric"]
    if _NEIGHBOURS and _NEIGHBOURS[0][0] is P and _NEIGHBOURS[0][1] is L and _NEIGHBOURS[0][2] == margin:
        return _NEIGHBOURS[0][3]
    pairs = NearestPoint(mesh).tree.query_pairs(margin, output_type="ndarray")
    n = len(P)
    graph = sp.csr_matrix((np.ones(2 * len(pairs)), (np.r_[pairs[:, 0], pairs[:, 1]], np.r_[pairs[:, 1], pairs[:, 0]])),
                          shape=(n, n))
    _NEIGHBOURS[:] = [(P, L, margin, graph)]
    return graph


def safe_mask(mesh: dict, controllers, bounds, margin: float = 0.0) -> np.ndarray:
    """The safe points (``levels`` infinite). Without a margin, the unsafe set is the failure
    state's backward reach, one compiled breadth-first search (`scipy.sparse.csgraph`); the
    widest-bounds search asks this for ~40 bounds per policy."""
    if margin > 0:
        return ~np.isfinite(levels(mesh, controllers, bounds, margin))
    R = _reverse_edges(mesh["M"], admissible(mesh["columns"], controllers, bounds))
    n = R.shape[0] - 1
    safe = np.ones(n + 1, bool)
    safe[csgraph.breadth_first_order(R, n, directed=True, return_predecessors=False)] = False
    return safe[:n]


def widest_bounds(mesh: dict, controllers, margin: float = 0.0) -> dict:
    """Upper bound b*(a) per lower bound a, the maximal intervals and the widest (docstring).
    Two pointers: b*(a) does not decrease with a, so each (a, b) is tried at most once."""
    s = mesh_slopes(mesh["columns"])
    best, count, j = {}, {}, 0
    safe = functools.lru_cache(maxsize=None)(lambda a, b: int(safe_mask(mesh, controllers, (a, b), margin).sum()))
    for i, a in enumerate(s):
        j = max(j, i)
        while j < len(s) and safe(a, s[j]):
            j += 1
        if j > i:  # s[j - 1] is the largest b with a non-empty safe set
            best[float(a)] = float(s[j - 1])
            count[float(a)] = safe(a, s[j - 1])
        j = max(j - 1, i + 1)
    maximal = [(a, b) for a, b in best.items() if not any(a2 < a and b2 >= b for a2, b2 in best.items())]
    widest = max(maximal, key=lambda ab: (ab[1] - ab[0], count[ab[0]], -abs(ab[0] + ab[1]))) if maximal else None
    return {"upper_by_lower": best, "maximal": maximal, "widest": widest}


def policy_report(mesh: dict, controllers, bounds=None, margin: float = 0.0) -> dict:
    """One policy's answer: the widest bounds, and the safe points and unsafe levels for
    `bounds` (default: the widest), with the model-error `margin` of `levels`."""
    wide = widest_bounds(mesh, controllers, margin)
    use = bounds if bounds is not None else wide["widest"]
    out = {"controllers": list(controllers), "widest": bounds_pair(wide["widest"]),
           "maximal": [bounds_pair(ab) for ab in wide["maximal"]],
           "upper_by_lower": {f"{a:g}": b for a, b in wide["upper_by_lower"].items()}}
    if use is None:
        return {**out, "bounds": None, "safe_points": [], "safe_count": 0, "unsafe_levels": {}}
    lev = levels(mesh, controllers, use, margin)
    finite = lev[np.isfinite(lev)].astype(int)
    within = Counter(np.minimum(finite, 3).tolist())
    return {**out, "bounds": bounds_pair(use), "width": use[1] - use[0],
            "safe_points": np.flatnonzero(~np.isfinite(lev)).tolist(), "safe_count": int((~np.isfinite(lev)).sum()),
            "unsafe_levels": {"1": within.get(1, 0), "2": within.get(2, 0), "3+": within.get(3, 0),
                              "unsafe": int(len(finite))}}


def bounds_pair(ab):
    return None if ab is None else [float(ab[0]), float(ab[1])]


def safety_report(mesh: dict, bounds=None, margin: float = 0.0) -> dict:
    """``{"policies": {"1": …, "2": …, "switching": …}}`` (`policy_report` each, with the
    paper's bounds beside); `bounds` (a, b) replaces the widest for the safe points; `margin`
    (metric units, ≥ 0) is the model error of `levels`."""
    if not (math.isfinite(margin) and margin >= 0):
        raise UserError(f"the safety margin must be a finite number >= 0 (mesh metric units), got {margin}")
    if bounds is not None:
        bounds = check_bounds(mesh["columns"], bounds)
    out = {}
    for key, ids in policies(mesh["columns"]).items():
        out[key] = policy_report(mesh, ids, bounds, margin)
        out[key]["paper_bounds"] = list(PAPER_BOUNDS[key]) if key in PAPER_BOUNDS else None
    return {"policies": out, "requested_bounds": bounds_pair(bounds), "points": int(len(mesh["M"])), "margin": float(margin)}


# --- the adversary of the simulation checks (truth.safety_check) --------------------------------
def adversary_scores(mesh: dict, controllers, bounds, margin: float = 0.0, lev=None) -> np.ndarray:
    """Score of landing on each state (n + 1 entries; the adversary picks the least): for a safe
    point its distance (mesh metric) to the nearest unsafe point, for an unsafe point -1/level
    (deeper is lower), for the failure state -inf. ``lev``: `levels` for these arguments, if at
    hand."""
    from ..chain.nearest import NearestPoint
    lev = levels(mesh, controllers, bounds, margin) if lev is None else lev
    safe = ~np.isfinite(lev)
    score = np.empty(len(lev) + 1)
    score[-1] = -np.inf
    with np.errstate(divide="ignore"):
        score[:-1] = -1.0 / lev
    if safe.any() and (~safe).any():
        score[:-1][safe] = NearestPoint(mesh, np.flatnonzero(~safe))(mesh["P"][safe])[1]
    elif safe.any():
        score[:-1][safe] = np.inf
    return score
