"""Lives on a chain and the estimators of a table of lives (the mesh Monte Carlo of eq. 14).

* `LifeTable`: the lengths of N lives (steps, the failing one included: the convention of the
  chain's m = 1 + Q m and of eq. 15) and which were censored (stopped at ``max_steps``). Its mean
  is the sample mean when no life is censored, else the exponential (constant hazard)
  maximum-likelihood mean Σ lengths / failures, and `estimator` says which; the residual life
  after a burn-in K averages L - K over the lives with L > K. Simulation
  (`truth.montecarlo.simulate_lives`) fills the same table.
* `chain_lives`: lives of a Markov chain T ((n+1)×(n+1), absorbing failure state n) from a state
  or a distribution, all stepped together; life draws come from ``default_rng(seed)``.
"""
from __future__ import annotations

import dataclasses
import math
import time

import functools

import numpy as np

from .markov import _reaches_failure

Z95 = 1.959963984540054


# --- the life table -----------------------------------------------------------------------------
@dataclasses.dataclass
class LifeTable:
    """Lengths of N lives (steps, the failing one included) and whether each was censored."""

    lengths: np.ndarray
    censored: np.ndarray
    causes: dict
    wall_s: float = math.nan
    steps: int = 0
    immortal: np.ndarray | None = None  # (chain lives) stopped in a state that cannot reach failure
    work_per_mg: float = 0.0  # m, (simulated lives) Σ over the completed steps of work / (m g) = CoT_i d_i
    distance: float = 0.0  # m, Σ of those steps' lengths d_i

    @property
    def mean_cost_of_transport(self) -> float:
        """The cost of transport of the distance walked, Σ work / (m g Σ d): the length-weighted
        mean of the completed steps' CoT (a plain mean would be ruled by the rare near-zero-length
        steps). NaN for chain lives, which have none."""
        return self.work_per_mg / self.distance if self.distance > 0 else math.nan

    @property
    def failures(self) -> int:
        return int(np.sum(~self.censored))

    @property
    def estimator(self) -> str:
        return "sample mean" if not self.censored.any() else "exponential MLE (censored lives)"

    def mean_ci(self, burn_in: int = 0) -> tuple[float, float, int]:
        """(mean, half-width of the 95% interval, lives counted) of the (residual) life L - K
        over the lives with L > K."""
        keep = self.lengths > burn_in
        L, cens = self.lengths[keep] - burn_in, self.censored[keep]
        if len(L) == 0:
            return math.nan, math.nan, 0
        if self.immortal is not None and self.immortal[keep].any():
            return math.inf, math.inf, len(L)
        if not cens.any():
            sd = float(np.std(L, ddof=1)) if len(L) > 1 else math.inf
            return float(np.mean(L)), Z95 * sd / math.sqrt(len(L)), len(L)
        fails = int(np.sum(~cens))
        mean = float(np.sum(L)) / max(fails, 1) if fails else math.inf
        return mean, (Z95 * mean / math.sqrt(fails) if fails else math.inf), len(L)

    def survival(self, k: np.ndarray) -> np.ndarray:
        """P(L > k) for the step counts k (censored lives count as surviving past their end)."""
        k = np.asarray(k)
        return np.mean(self.lengths[None, :] > k[:, None], axis=1)

    def summary(self, burn_in: int = 0) -> dict:
        mean, hw, n = self.mean_ci()
        rmean, rhw, rn = self.mean_ci(burn_in)
        return {"mean": mean, "ci95": [mean - hw, mean + hw], "median": float(np.median(self.lengths)),
                "lives": int(len(self.lengths)), "failures": self.failures,
                "censored": int(self.censored.sum()), "estimator": self.estimator,
                "causes": dict(self.causes), "burn_in": int(burn_in), "residual_mean": rmean,
                "residual_ci95": [rmean - rhw, rmean + rhw], "residual_lives": rn,
                "steps": int(self.steps), "wall_s": self.wall_s, "mean_cost_of_transport": self.mean_cost_of_transport,
                "steps_per_s": self.steps / self.wall_s if self.wall_s and self.wall_s > 0 else math.nan}


# --- Monte Carlo on a chain ---------------------------------------------------------------------
def _row_sampler(T):
    """(flat keys, column indices, row pointers) such that the next state of row r for
    u ~ U(0, 1) is cols[searchsorted(keys, r + u, side="right")]: keys = r + the row's normalized
    cumulative sums, made non-decreasing (a row's last sums can round a hair below an earlier
    one; searchsorted needs sorted keys). The first key above r + u is then always in row r's
    own run indptr[r]:indptr[r + 1], where `_walk` looks for it."""
    T = T.tocsr()
    T.sum_duplicates()
    counts = np.diff(T.indptr)
    rows = np.repeat(np.arange(T.shape[0]), counts)
    total = np.cumsum(T.data)
    before = np.r_[0.0, total][T.indptr[:-1]]           # mass of the rows above each row
    row_sum = np.add.reduceat(T.data, T.indptr[:-1][counts > 0]) if len(T.data) else np.zeros(0)
    sums = np.ones(T.shape[0])
    sums[counts > 0] = row_sum
    cum = (total - np.repeat(before, counts)) / np.repeat(sums, counts)   # each row's cumulative sums / its total
    keys = np.maximum.accumulate(rows + np.minimum(cum, 1.0) - 1e-15 * (cum >= 1.0)) if len(cum) else cum
    return keys, T.indices, T.indptr


@functools.cache
def compiled_walk():
    """`_walk` compiled (numba imported only when lives are walked: `analyze` never pays for it)."""
    from numba import njit
    return njit(cache=True)(_walk)


def _walk(keys, cols, indptr, state, lengths, idx, u, n, max_steps, mortal):
    """One step of the lives `idx` (ascending), life idx[k] drawing u[k]: its next state is
    cols[j], j the first key above state + u (`np.searchsorted(keys, ·, side="right")`, found by
    bisection in the state's row: the keys before it are <= r <= state + u, and a row's last key
    rounds to at most r + 1; over all keys if the row has none above). Returns the lives still
    running (not failed, younger than `max_steps`, in a state that can fail), in order."""
    kept = 0
    for k in range(len(idx)):
        i = idx[k]
        r = state[i]
        x = r + u[k]
        lo, hi = indptr[r], indptr[r + 1]
        while lo < hi:
            mid = lo + ((hi - lo) >> 1)
            if keys[mid] <= x:
                lo = mid + 1
            else:
                hi = mid
        if lo == indptr[r + 1]:
            lo = np.searchsorted(keys, x, side="right")
        s = cols[lo]
        state[i] = s
        lengths[i] += 1
        if s != n and lengths[i] < max_steps and mortal[s]:
            idx[kept] = i
            kept += 1
    return idx[:kept]


def chain_lives(T, start, lives: int, seed: int = 0, max_steps: int = 1_000_000) -> LifeTable:
    """Lives of the chain T from `start` (a state index or a probability vector over states)
    to the absorbing failure state n = T.shape[0] - 1. A life that enters a state from which
    failure is unreachable (a closed class of the chain) never ends: it is stopped there and
    counted as censored (its mean is then infinite, as the exact solve says)."""
    n = T.shape[0] - 1
    mortal = np.r_[_reaches_failure(T), True]
    rng = np.random.default_rng(seed)
    keys, cols, indptr = _row_sampler(T)
    walk = compiled_walk()
    if np.ndim(start) == 0:
        state = np.full(lives, int(start))
    else:
        p = np.asarray(start, float)
        state = rng.choice(len(p), size=lives, p=p / p.sum())
    lengths = np.zeros(lives, np.int64)
    idx = np.flatnonzero((state != n) & mortal[state])
    t0 = time.perf_counter()
    steps = 0
    while len(idx):
        steps += len(idx)
        idx = walk(keys, cols, indptr, state, lengths, idx, rng.random(len(idx)), n, max_steps, mortal)
    censored = state != n
    return LifeTable(lengths, censored, {"failure": int((~censored).sum())}, time.perf_counter() - t0, steps,
                     immortal=~mortal[state])


def capped_life(steps, start: int, horizon: int, stretch: int = 1) -> tuple[float, float]:
    """(E[min(L, H)], P(L ≤ H)) of a life from point `start`, H = `horizon`, where step t moves
    the distribution over the transient points by ``steps[(t // stretch) % len(steps)]`` (Qᵀ of
    the step's chain, CSR): one chain for i.i.d. slopes, two alternating every `stretch` steps
    for the alternating terrain. E[min(L, H)] = Σ_{t<H} P(L > t), P(L > t) the mass left."""
    v = np.zeros(steps[0].shape[0])
    v[start] = 1.0
    total = 0.0
    for t in range(horizon):
        alive = float(v.sum())
        total += alive
        if alive < 1e-300:
            break
        v = steps[(t // stretch) % len(steps)] @ v
    return total, 1.0 - float(v.sum())
