"""The footstep task (the paper's application 1): terrain with forbidden footholds.

On every step a gap of width w (m) lies ahead of the stance foot, its near edge at a distance d
~ U(lo, hi) (m, horizontal), drawn afresh each step; a step whose length ℓ (the swing foot's
horizontal distance from the stance foot at impact, `fast.guards.swing_foot_x`) lands in it,
d < ℓ < d + w, fails as ``gap``. Before the step the walker sees the gap one step ahead with
noise: ĝ = d + N(0, σg). Slopes ~ N(µ, σ) (deg) as in every question, binned to the mesh's
columns (eq. 14).

`Footstep` chooses, at mesh point i and estimate ĝ, by a one-step look-ahead: the controller
of the largest

    (1 − P(gap | c, ĝ)) · (1 + E_s V(M[i, (c, s)])),
    P(gap | c, ĝ) = P(ℓ̄_ic − w < d < ℓ̄_ic | ĝ),   d | ĝ ~ N(ĝ, σg²) truncated to [lo, hi]

(the uniform prior times the estimate's likelihood), where ℓ̄_ic is controller c's predicted
step length, the mean over the question's slopes of the lengths of its non-failing transitions
from i, and V(j) the longest discounted life of a fixed controller from point j on the terrain
without gaps (`policies.DISCOUNT`; V = 0 at failure): land clear, and where the walker can walk
on. Ties go to the controller of the longest fixed life from its nominal point (`base`), then
to the lower id. With one controller (``among=[c]``) it is that fixed controller under the gaps.

The chain (`column_weights`, `step_failure`): a transition's length is that of its successor
point, ℓ(i, c, s) = swing_foot_x(P[M[i, (c, s)]]) (within a cell of the true one); over the gap
distance d (`D_NODES` midpoints of [lo, hi]) and the estimate (`G_CELLS` cells of ĝ),
P(c | i, d) is the chance that ĝ picks c, and column (c, s) carries
p_s E_d[P(c | i, d) · 1{ℓ(i, c, s) ∉ (d, d + w)}]; the rest of the step's probability, the
steps into the gap, goes to failure (`markov.chain_from_weights`'s ``fail``). In simulation
(`truth.montecarlo.simulate_lives` with ``gaps``) the true step length decides.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from scipy.special import ndtr

from ..chain.markov import slope_probabilities
from ..chain.howard import choosable, slope_grid
from .policies import Policy

D_NODES = 96   # midpoints of [lo, hi] for the gap distance in the chain's weights
G_CELLS = 256  # cells of the estimate ĝ over [lo - 5 σg, hi + 5 σg] (the end ones open)
TIE = 1e-12   # scores within this (relative) are a tie


@dataclasses.dataclass(frozen=True)
class GapTask:
    """A gap of `width` (m) with its near edge U(lo, hi) (m) ahead of the stance foot on every
    step, seen one step ahead with noise N(0, sigma_g²) (m)."""

    width: float
    lo: float
    hi: float
    sigma_g: float = 0.0

    def __post_init__(self):
        values = (self.width, self.lo, self.hi, self.sigma_g)
        if not all(math.isfinite(v) for v in values) or not (self.width > 0 and 0 <= self.lo <= self.hi
                                                               and self.sigma_g >= 0):
            raise ValueError(f"gaps need width > 0, 0 <= lo <= hi and sigma_g >= 0 (m), got width={self.width:g}, "
                             f"lo={self.lo:g}, hi={self.hi:g}, sigma_g={self.sigma_g:g}")
        if self.hi > 3.0 or self.width > 3.0:
            raise ValueError(f"gaps are in metres (a step is ~0.5-0.7 m): width {self.width:g} and hi {self.hi:g} "
                             "must be at most 3")

    def draw(self, rng: np.random.Generator) -> float:
        """The near edge d of one step's gap (m)."""
        return self.lo + (self.hi - self.lo) * rng.random()

    def in_gap(self, length, d) -> np.ndarray:
        return (np.asarray(length) > d) & (np.asarray(length) < d + self.width)

    def gap_probability(self, length, g) -> np.ndarray:
        """P(ℓ − w < d < ℓ | ĝ = g) for predicted lengths `length` (module docstring)."""
        length, g = np.asarray(length, float), np.asarray(g, float)
        a, b = np.maximum(self.lo, length - self.width), np.minimum(self.hi, length)
        if self.sigma_g == 0:  # d = ĝ
            d = np.clip(g, self.lo, self.hi)
            return ((d > length - self.width) & (d < length)).astype(float)
        z = lambda v: ndtr((v - g) / self.sigma_g)  # noqa: E731
        mass = np.maximum(z(self.hi) - z(self.lo), 1e-300)
        return np.where(b > a, (z(b) - z(a)) / mass, 0.0)

    def summary(self) -> dict:
        return dataclasses.asdict(self)


def point_lengths(mesh) -> np.ndarray:
    """(n,) the step length (m) that ends at each mesh point (its pre-impact configuration)."""
    from ...fast.guards import swing_foot_x_rows
    from ..executors import step_map
    return swing_foot_x_rows(np.ascontiguousarray(mesh.P), step_map(mesh.model, mesh.controller_set).K)


class Footstep(Policy):
    """The footstep task's policy (module docstring) on a `mesh.Mesh` for slopes ~ N(µ, σ)."""

    sees_gap = True

    def __init__(self, mesh, task: GapTask, mu: float, sigma: float, among=None):
        s, idx = slope_grid(mesh.columns)
        one = None if among is None else {int(c) for c in among}
        if one is not None and len(one) == 1:  # a fixed controller under the gaps
            self.ids = sorted(one)
            if self.ids[0] not in idx:
                raise ValueError(f"controller {self.ids[0]} is not on the mesh (controllers {sorted(idx)})")
        else:
            self.ids = choosable(idx, among)
        self.task, self.mu, self.sigma = task, float(mu), float(sigma)
        self._points = {"P": mesh.P, "metric": mesh["metric"]}
        self.n, self.ncol = mesh.points, len(mesh.columns)
        self.p = slope_probabilities(s, mu, sigma)
        lengths = np.r_[point_lengths(mesh), np.nan]
        self.L = {c: lengths[mesh.M[:, idx[c]]] for c in self.ids}  # (n, m): NaN where the step fails
        self.pred = np.stack([_mean_length(self.L[c], self.p) for c in self.ids], axis=1)  # (n, K)
        self.cols = {c: idx[c] for c in self.ids}
        self.walk_on = self._walk_on(mesh, mu, sigma)  # (n, K): 1 + E_s V(successor)
        self.base = self._base(mesh, mu, sigma)
        self.start = self.base[0]
        self.name = (f"fixed {self.ids[0]} under gaps" if len(self.ids) == 1 else
                     f"footstep(among {', '.join(map(str, self.ids))})") + _task_text(task)

    def _walk_on(self, mesh, mu, sigma) -> np.ndarray:
        """(n, K) 1 + Σ_s p_s V(M[i, (c, s)]) (module docstring); ones for a single controller."""
        if len(self.ids) == 1:
            return np.ones((self.n, 1))
        from ..chain.howard import fixed_values
        V = np.r_[np.max([fixed_values(mesh.M, mesh.columns, c, mu, sigma) for c in self.ids], axis=0), 0.0]
        return np.stack([1.0 + V[mesh.M[:, self.cols[c]]] @ self.p for c in self.ids], axis=1)

    def _base(self, mesh, mu, sigma) -> list:
        """The ids by fixed life on the terrain without gaps (longest first; ties to the lower id)."""
        if len(self.ids) == 1:
            return list(self.ids)
        life = {c: mesh.answer(c, mu, sigma) for c in self.ids}
        return sorted(self.ids, key=lambda c: (-life[c], c))

    def choose(self, i, g) -> np.ndarray:
        """Controller ids for points `i` and estimates `g` (arrays of one shape)."""
        i, g = np.broadcast_arrays(np.asarray(i), np.asarray(g, float))
        score = self.scores(i, g)[[self.ids.index(c) for c in self.base]]
        best = score.max(axis=0)
        first = np.argmax(score >= best - TIE * np.abs(best), axis=0)  # the first in `base` order within the tie
        return np.asarray(self.base)[first]

    def scores(self, i, g) -> np.ndarray:
        """(K, ...) the look-ahead score of each controller of `ids` (module docstring)."""
        risk = np.stack([self.task.gap_probability(self.pred[i, k], g) for k in range(len(self.ids))])
        return (1.0 - np.where(np.isnan(risk), 1.0, risk)) * self.walk_on[i].T.reshape((len(self.ids),) + np.shape(i))

    @functools.cached_property
    def _chain(self):
        """(W (n, ncol), failure (n,)): the chain's column weights and gap failures (module docstring)."""
        d = self._distances()
        pc = self._choice_given_distance(d)  # {c: (n, D)}
        W, fail = np.zeros((self.n, self.ncol)), np.zeros(self.n)
        for c in self.ids:
            L = np.nan_to_num(self.L[c], nan=-1.0)  # a failing step is not a step into the gap
            for k, dk in enumerate(d):
                into = self.task.in_gap(L, dk)
                w = pc[c][:, k:k + 1] * self.p[None, :] / len(d)
                W[:, self.cols[c]] += np.where(into, 0.0, w)
                fail += np.sum(np.where(into, w, 0.0), axis=1)
        return W, fail

    def _distances(self) -> np.ndarray:
        t = self.task
        return t.lo + (t.hi - t.lo) * (np.arange(D_NODES) + 0.5) / D_NODES if t.hi > t.lo else np.array([t.lo])

    def _choice_given_distance(self, d) -> dict:
        """{c: (n, len(d))} P(the policy picks c at point i | the gap's near edge d): the choice on
        `G_CELLS` cells of the estimate ĝ, weighted by P(ĝ in the cell | d) (end cells open)."""
        t, pts = self.task, np.arange(self.n)
        if t.sigma_g == 0:
            return {c: np.stack([self.choose(pts, np.full(self.n, dk)) == c for dk in d], axis=1).astype(float)
                    for c in self.ids}
        edges = np.linspace(t.lo - 5 * t.sigma_g, t.hi + 5 * t.sigma_g, G_CELLS + 1)
        centres = (edges[1:] + edges[:-1]) / 2
        cdf = ndtr((edges[:, None] - d[None, :]) / t.sigma_g)
        cdf[0], cdf[-1] = 0.0, 1.0
        kernel = np.diff(cdf, axis=0)  # (G, D)
        chosen = np.stack([self.choose(pts, np.full(self.n, g)) for g in centres], axis=1)  # (n, G)
        return {c: (chosen == c).astype(float) @ kernel for c in self.ids}

    def column_weights(self, mesh, mu, sigma):
        self._check(mu, sigma)
        return self._chain[0]

    def step_failure(self, mesh, mu, sigma) -> np.ndarray:
        """(n,) the probability that the step from each point lands in the gap."""
        self._check(mu, sigma)
        return self._chain[1]

    def _check(self, mu, sigma):
        if (float(mu), float(sigma)) != (self.mu, self.sigma):
            raise ValueError(f"this footstep policy was built for slopes N({self.mu:g}, {self.sigma:g}), "
                             f"not N({mu:g}, {sigma:g})")

    @functools.cached_property
    def locate(self):
        from ..chain.nearest import NearestPoint
        return NearestPoint(self._points)

    def __call__(self, rng, x, slope_deg, gap=None):
        if gap is None:
            raise ValueError("the footstep policy needs the step's gap: simulate with gaps")
        g = gap + self.task.sigma_g * rng.standard_normal()
        if len(self.ids) == 1:
            return self.ids[0]
        i = int(self.locate(x)[0][0])
        return int(self.choose(np.array([i]), np.array([g]))[0])


def _mean_length(L, p) -> np.ndarray:
    """Σ_s p_s ℓ_s / Σ_s p_s over the non-failing columns (NaN where every column fails)."""
    ok = np.isfinite(L)
    w = np.where(ok, p[None, :], 0.0)
    total = w.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, np.sum(np.where(ok, L, 0.0) * w, axis=1) / total, np.nan)


def _task_text(t: GapTask) -> str:
    return f" [gaps {t.width:g} m at {t.lo:g}..{t.hi:g} m, sigma_g {t.sigma_g:g} m]"
