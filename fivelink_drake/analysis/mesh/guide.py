"""Occupation-guided growth: expand the mesh's frontier where the chain actually goes.

A mesh grown breadth-first up to a point budget and then frontier-closed (`analysis.mesh.build`)
snaps the successors of its last points to their nearest points even when they lie far
outside every cell (assignment distance d² above the threshold). Such a *frontier transition*
is harmless where the walker seldom is, and an error wherever it often is: the chain's walker
is put back inside the mesh, usually somewhere safer (controller 2 on N(0°, 3°) then lives
~23% longer in the chain than in simulation; 1.3e-3 of its steps are frontier transitions).

Guided growth ranks frontier transitions by how often a set of *probe questions* uses them. For
a probe (controller c or "random", slopes N(µ, σ)) with chain T = Σ W ⊙ onehot(M) (eq. 14,
`analysis.chain.markov`) and Q its transient block, the expected discounted number of visits to each
point of a life from the nominal point i₀ is

    v = e_{i₀} (I − γ Q)⁻¹,   γ = 1 − 1 / LIFE_CAP,

(γ < 1 caps lives at ~LIFE_CAP steps, so near-immortal questions do not claim everything and
the system is always non-singular), and the expected number of uses of transition (i, k) per
life is ``uses[i, k] = v[i] · W[i, k]``. Their sum over the frontier transitions is the
probe's expected number of frontier transitions per life — the error indicator, reported per
round. Every probe whose indicator exceeds ``guide_tolerance`` selects its most used frontier
transitions up to ``guide_coverage`` of its indicator; their successors are admitted as new
points, the most used first (thresholded against the mesh like any candidate), stepped on
every column, and the ranking is redone on the grown mesh, until no probe exceeds the
tolerance (or the mesh reaches ``guide_max_points``). Near-immortal probes (chain life beyond
~20 × LIFE_CAP, e.g. controller 2 downhill) are not guided: with the two-step
metric their reachable set alone exceeds any budget here, and lives that long are outside what
the guidance protects.

The same frontier uses are also counted for a life started from the quasi-stationary
distribution of the chain reachable from the nominal point (`qsd_uses`): a cluster that lives
from nominal seldom enter but never leave (two points snapped onto each other on every column)
holds the QSD and makes eq. 15 wrong while the nominal indicator stays small. With
``guide_refine_points``, every round also refines inside cells: each probe picks the in-mesh
transitions with the largest snapping error per life, uses · d, whose successors lie farther
than ``guide_refine_threshold`` (d²) from every point.

With ``guide_walk_lives``, every round also walks the *real* map (`walk_states`): each guided
probe's walkers start at its nominal point and at points drawn from its chain's
quasi-stationary distribution, take ``guide_walk_steps`` steps on columns drawn with the
probe's eq. 14 probabilities, and the states they reach that lie outside every cell become
points. The chain can only point at frontier transitions of its own points; a walker whose
real state drifts out of the mesh between points (controller 2 on N(0°, 3°): 2.2% of its
simulated steps on the 90,000-point default, against 1.1% frontier transitions in the chain)
is seen only by walking.

This is set-oriented refinement driven by an occupation measure (in the spirit of Dellnitz &
Junge's subdivision, with the measure taken from the chain itself) — not in the paper.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..chain.markov import (chain_from_weights, column_weights, eq15_steps, perron, reachable_from, restrict, shared_row,
                     solve, start_controller, transient)

LIFE_CAP = 5000  # steps: the longest lives whose accuracy the guidance is asked to protect
UNGUIDED_FRACTION = 0.95  # of the cap: discounted life above which a probe is not guided (~20x undiscounted)
TRAP_FACTOR = 10.0  # a QSD indicator this many times the nominal one marks a trap (`trapped`)


def probes(controllers, mus, sigmas) -> list:
    """(controller, µ, σ) for every mesh controller and "random" over the µ × σ grid (deg);
    a one-controller mesh has no "random" probe (it would be the same chain)."""
    which = [*controllers, "random"] if len(controllers) > 1 else list(controllers)
    return [(c, float(m), float(s)) for c in which for m in mus for s in sigmas]


def discounted_visits(T, start: int, gamma: float) -> np.ndarray:
    """v = e_start (I − γ Q)⁻¹ over the transient states of T (a transposed sparse solve).

    Krylov solvers break down on the one-hot right-hand side e_start (its shadow residual is
    orthogonal to most of the space); solving for u = v − e_start instead, Aᵀ u = γ Qᵀ e_start
    (the start's successors), BiCGSTAB converges ~10× faster than restarted GMRES. Checked;
    GMRES, then a direct solve, as fallbacks."""
    Q = transient(T)
    n = Q.shape[0]
    A = (sp.identity(n, format="csr") - gamma * Q).T.tocsr()
    b = np.zeros(n)
    b[start] = 1.0
    u, info = spla.bicgstab(A, b - A @ b, rtol=1e-11, atol=0.0, maxiter=20 * n)
    v = b + u
    if info != 0 or np.linalg.norm(A @ v - b) > 1e-8:
        v, info = spla.gmres(A, b, rtol=1e-10, atol=0.0, restart=50, maxiter=200)
        if info != 0 or np.linalg.norm(A @ v - b) > 1e-8:
            v = spla.spsolve(A.tocsc(), b)
    return np.maximum(v, 0.0)


def frontier_mask(dist, threshold: float) -> np.ndarray:
    """The frontier transitions: successful steps whose successor lies farther than the
    threshold (d²) from every point (``dist`` NaN for a failed step)."""
    return np.greater(dist, threshold)  # NaN compares False


def life_uses(T, start: int, W, life_cap: float = LIFE_CAP) -> np.ndarray:
    """(n, ncol) expected uses per (discounted) life from `start` of every transition of the
    chain T built from the column weights W: v[i] · W[i, k], v = `discounted_visits`."""
    return discounted_visits(T, start, 1.0 - 1.0 / life_cap)[:, None] * W


def frontier_chance(W, far, rows=None) -> np.ndarray:
    """f_i = Σ_k W[rows[i], k] far[i, k]: the chance that a step from point i is a frontier
    transition (``rows``: the points of W that `far`'s rows are, default all). A W with one row
    for every point (a broadcast: a controller id or "random") is not copied."""
    W = np.asarray(W)
    if shared_row(W):
        return np.einsum("ik,k->i", far, W[0])  # buffered: no float copy of `far` (far @ w makes one)
    return np.einsum("ik,ik->i", W if rows is None else W[rows], far)


def frontier_per_life(T, start: int, f, life_cap: float = LIFE_CAP, Q=None) -> float:
    """The probe indicator Σ_far uses for one start, without the visits vector: with
    f = `frontier_chance`, e_start (I − γ Q)⁻¹ f is the same number as
    ``life_uses(...)[far].sum()``, solved on the right-hand side (`markov.solve`: BiCGSTAB
    converges on this side; checked, direct as fallback). ``Q``: `markov.transient(T)` if at hand."""
    if not np.any(f):
        return 0.0
    x = solve(transient(T) if Q is None else Q, f, 1.0 - 1.0 / life_cap)
    return float(max(x[start], 0.0))


def qsd_uses(lam: float, qsd, keep, W, flat, life_cap: float = LIFE_CAP) -> np.ndarray:
    """Expected uses, in a life started from the quasi-stationary distribution ``qsd`` over the
    points ``keep`` (a stationary start: min(eq. 15's life, life_cap) · qsd[i] · W[i, k], zero
    off ``keep``), of the transitions at the flat indices ``flat`` (point · ncol + column).
    Its frontier part is eq. 15's indicator: a cluster the walker seldom enters from the nominal
    state but never leaves (e.g. two points that snap onto each other on every column) holds
    the QSD, and its frontier use per life is large although the nominal start's is small."""
    scaled = np.zeros(W.shape[0])
    scaled[keep] = min(eq15_steps(lam)[1], life_cap) * np.asarray(qsd)
    rows, cols = np.divmod(flat, W.shape[1])
    return scaled[rows] * W[rows, cols]


class Selection(NamedTuple):
    """What one guided round asks for (see `guided_selection`)."""
    frontier: np.ndarray   # (n, ncol) frontier transitions' priority (0: not selected)
    refine: np.ndarray     # (n, ncol) in-mesh transitions' refinement priority (0: not selected)
    totals: np.ndarray     # each probe's expected frontier transitions per life from the nominal point
    totals_qsd: np.ndarray  # ... and from its quasi-stationary distribution (`qsd_uses`)
    guided: np.ndarray     # whether the probe may select
    qsd_draws: tuple = ()  # per probe: points drawn from its quasi-stationary distribution (``qsd_draws``)
    takes: tuple = ()      # per probe: the flat indices (point · ncol + column) it selected, either kind
    takes_qsd: tuple = ()  # per probe: those of them selected for its quasi-stationary life (`qsd_uses`)


def guided_selection(M, columns, starts: dict, questions, d2, threshold: float, tolerance: float,
                     coverage: float, refine_per_probe: int = 0, refine_threshold: float = math.inf,
                     life_cap: float = LIFE_CAP, qsd_draws: int = 0, rng=None) -> Selection:
    """One round of guided growth over the probe `questions` (controller, µ, σ), from each
    probe's expected uses per life of every transition (`life_uses`; ``starts`` maps a
    controller id to its nominal point, "random" starting at the first controller's):

    * **frontier**: a guided probe whose frontier transitions (d² above ``threshold``, see
      `frontier_mask`) are used more than ``tolerance`` times per life selects its most used
      ones up to ``coverage`` of that total; priority = the largest use among the probes. This
      is done twice, for a life from the nominal point (`life_uses`) and for one from the
      quasi-stationary distribution of the chain reachable from it (`qsd_uses`: eq. 15's life);
    * **refine** (resolution where the probe's life goes): every guided probe selects its
      ``refine_per_probe`` in-mesh transitions of largest *snapping error per life*,
      uses · d (d the distance to the assigned point, metric units), among those whose
      d² exceeds ``refine_threshold``; priority = that error over the probe's total (each probe
      ranks its own share, so long lives do not claim everything);
    * a probe is guided when its discounted life is at most UNGUIDED_FRACTION × life_cap (an
      undiscounted life below ~20 × life_cap; near-immortal questions such as controller 2
      downhill would spend the budget on lives far beyond it);
    * with ``qsd_draws``, each probe's ``qsd_draws`` points drawn (``rng``) from its
      quasi-stationary distribution: starts of `walk_states`."""
    ids = sorted(starts)
    frontier = frontier_mask(d2, threshold)
    where = np.flatnonzero(frontier.ravel())
    d2 = np.nan_to_num(d2, nan=0.0).ravel()
    d = np.sqrt(d2)
    fine = np.flatnonzero(~frontier.ravel() & (d2 > refine_threshold))
    priority, refine = np.zeros(M.shape), np.zeros(M.shape)
    totals, totals_qsd, guided, draws, takes, takes_qsd = [], [], [], [], [], []
    for c, mu, sigma in questions:
        W = np.broadcast_to(column_weights(columns, c, mu, sigma), M.shape)
        T = chain_from_weights(M, W)
        start = starts[start_controller(c, ids)]
        uses = life_uses(T, start, W, life_cap).ravel()
        guided.append(bool(uses.sum() <= UNGUIDED_FRACTION * life_cap))  # rows of W sum to 1: Σ uses = Σ v, the discounted life
        tol = tolerance if guided[-1] else math.inf  # an unguided probe only reports its totals
        total, take = _cover(priority, where, uses[where], tol, coverage)
        totals.append(total)
        keep = reachable_from(T, start)
        lam, qsd = perron(restrict(T, keep))
        at_qsd = qsd_uses(lam, qsd, keep, W, where, life_cap)
        if qsd_draws:
            draws.append(keep[rng.choice(len(keep), size=qsd_draws, p=qsd)])
        total, take_qsd = _cover(priority, where, at_qsd, tol, coverage)
        totals_qsd.append(total)
        take = [take, take_qsd]
        takes_qsd.append(take_qsd)
        if guided[-1] and refine_per_probe and len(fine):
            err = uses[fine] * d[fine]
            top = _descending(err)[:refine_per_probe]
            _raise(refine, fine[top], err[top] / max(float(np.dot(uses, d)), 1e-300))
            take.append(fine[top])
        takes.append(np.concatenate(take))
    return Selection(priority, refine, np.array(totals), np.array(totals_qsd), np.array(guided), draws, tuple(takes),
                     tuple(takes_qsd))


def trapped(sel: Selection, tolerance: float, factor: float = TRAP_FACTOR) -> np.ndarray:
    """The guided probes whose quasi-stationary indicator exceeds `factor` times their nominal
    one (at least the tolerance): a small cluster of points that snap onto each other holds the
    QSD (random switching on N(3°, 1°) on a 140,000-point build: 0.057 frontier transitions per
    life from nominal, 2,500 — the cap — from the QSD, through 16 transitions)."""
    return sel.guided & (sel.totals_qsd > factor * np.maximum(sel.totals, tolerance))


def trap_rows(sel: Selection, tolerance: float) -> np.ndarray:
    """The frontier transitions (flat) the `trapped` probes select for their QSD lives, highest
    priority first."""
    which = [t for t, bad in zip(sel.takes_qsd, trapped(sel, tolerance)) if bad]
    if not which:
        return np.zeros(0, np.int64)
    flat = np.unique(np.concatenate(which))
    return flat[np.argsort(-sel.frontier.ravel()[flat], kind="stable")]


def requested_columns(takes, masks, flat) -> np.ndarray:
    """(len(flat), ncol) bool: for each flat transition index (-1: none), the union of the column
    masks ``masks[p]`` of the probes p whose ``takes[p]`` (`Selection.takes`) include it."""
    flat = np.asarray(flat, np.int64)
    out = np.zeros((len(flat), np.shape(masks)[1]), bool)
    for take, mask in zip(takes, masks):
        out[np.isin(flat, take)] |= mask
    return out


def walk_states(step, starts, weights, columns, steps: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """States the real map reaches: walker w starts at ``starts[w]`` (10,) and takes up to
    ``steps`` steps, each on a column drawn (``rng``) from ``weights[w]`` (its probe's eq. 14
    probabilities over the columns (controller, slope)), until it fails. ``step(X, c, s)`` is
    the batched step map (`analysis.mesh.executors.step_rows`). Returns the successful steps' next
    states (N, 10) and their columns (N,), in (step, walker) order."""
    X = np.array(starts, float)
    cum = np.cumsum(weights, axis=1)
    alive = np.ones(len(X), bool)
    states, cols = [], []
    for _ in range(steps):
        act = np.flatnonzero(alive)
        if not len(act):
            break
        u = rng.random(len(act))[:, None] * cum[act, -1:]
        k = np.minimum((cum[act] < u).sum(axis=1), cum.shape[1] - 1)
        res = step(X[act], columns[k, 0].astype(np.int64), columns[k, 1])
        ok = res["codes"] == 0
        X[act[ok]] = res["x_next"][ok]
        alive[act[~ok]] = False
        states.append(res["x_next"][ok])
        cols.append(k[ok])
    if not states:
        return np.zeros((0, 10)), np.zeros(0, np.int64)
    return np.concatenate(states), np.concatenate(cols)


def _cover(priority, where, u, tolerance: float, coverage: float) -> tuple[float, np.ndarray]:
    """The total use Σ u, and the flat indices taken: above `tolerance`, raise `priority` on the
    most used of `where` up to `coverage` of it."""
    total = float(u.sum())
    if total <= tolerance:
        return total, np.zeros(0, np.int64)
    take = _top_cover(u, coverage * total)
    _raise(priority, where[take], u[take])
    return total, where[take]


def _descending(u) -> np.ndarray:
    """The positive entries of u, largest first (ties by index): the head of the stable
    descending order of all of u, sorted over the positive entries only."""
    pos = np.flatnonzero(u > 0)
    return pos[np.argsort(-u[pos], kind="stable")]


def _top_cover(u, target: float) -> np.ndarray:
    """The stable descending order of u cut where its running sum reaches `target`: the
    positive entries' order (`_descending`) when the cut falls among them, which is the whole
    order's cut entry for entry; the whole order when it reaches past them."""
    order = _descending(u)
    cut = int(np.searchsorted(np.cumsum(u[order]), target))
    if cut >= len(order):  # the cut reaches past the positive entries: the whole order
        order = np.argsort(-u, kind="stable")
        cut = int(np.searchsorted(np.cumsum(u[order]), target))
    return order[:cut + 1]


def _raise(priority, flat_idx, values):
    flat = priority.ravel()
    flat[flat_idx] = np.maximum(flat[flat_idx], values)
