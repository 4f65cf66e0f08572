"""One question on a mesh's chain: steps before failure for a controller (or policy) on N(µ, σ).

A `Question` (from `Mesh.question(controller, mu, sigma)`) computes each of its answers once,
when first read, and keeps it: the point weights W (eq. 14), the chain T restricted to the
points reachable from the nominal point and its transient block Q, λ2 and the quasi-stationary
distribution, the exact solve m = (I - Q)⁻¹ 1, residual lives, the frontier indicators and the
chain's own Monte Carlo lives. `Question.answer(burn_in)` (and `analyze`) returns them as the
dict of `fivelink analyze --json`:

* ``lambda2``, ``steps_eq15`` = 1 / (1 - λ2) (eq. 15; the mean life from the quasi-stationary
  distribution, to compare with the simulated *residual* life after a burn-in);
* ``steps_exact_nominal``: the exact mean steps before failure, m = (I - Q)⁻¹ 1, from the
  nominal state's point (the controller's level-ground pre-impact state; controller 1's for
  "random" and the switching policies of `policies`), to compare with simulation from the
  nominal state;
* ``steps_exact_qsd``: the same averaged over the quasi-stationary distribution (= eq. 15 up to
  the eigen-solver's tolerance); where λ2 = 1 to 12 digits (eq. 15 infinite) the exact solves
  are not attempted and reported infinite, with a warning (lives beyond ~10^12 steps; the
  system is singular to working precision — it took SuperLU minutes and gigabytes before);
* ``steps_residual``: the chain's exact mean residual life after ``burn_in`` steps from the
  nominal point, (p_K · m) with p_K = e₀ Q^K / |e₀ Q^K| — what a simulation's residual life
  after the same burn-in measures (eq. 15 is its limit K → ∞);
* ``columns`` / ``probabilities``: the slope columns used and eq. 14's probabilities (for a
  policy: its column probabilities at the nominal point);
* ``mass_outside``: the probability of slopes beyond the mesh's slope set (clipped to its end
  columns by eq. 14), with a warning in ``warnings`` above 1%;
* ``frontier_per_life``: the expected number of frontier transitions (successors farther than
  a cell from every point: never expanded, or borrowed from a far point, see `analysis.mesh.build`)
  in a life from the nominal point — the error indicator of `analysis.mesh.guide`;
  a warning above 0.1; ``frontier_qsd_per_life``: the same for a life from the quasi-stationary
  distribution (eq. 15's start, `guide.qsd_uses`), with the same warning; when more than
  `DISTRUST_SHARE` (a fifth) of the steps at quasi-stationarity are frontier transitions
  (`Question.frontier_share`), a further warning that the chain's mean life is not to be trusted
  (measured, docs/trust.md: 54 validated cases and study rows on four meshes had shares up to
  13.9% and agreed within 8.4%; the optimal policy over eight on steep slopes, 41–85%, was
  overrated 1.3–7.7×);
* ``immortal_points``: how many of the reachable points never fail (failure unreachable from
  them); any makes the exact solve from nominal infinite (`markov.expected_steps`), with a
  warning;
* ``points``, ``reachable_points`` (the points the chain can reach from the nominal point: λ2,
  the quasi-stationary distribution and the solves are computed on these — points reached only
  under another controller or slope set do not enter this question), ``solve_s``,
  ``failure_reachable``.

Infinite answers (failure unreachable from the start) are ``math.inf`` here and ``null`` in JSON.
"""
from __future__ import annotations

import functools
import math
import time

import numpy as np

from ...errors import UserError
from ..chain.lives import LifeTable, capped_life, chain_lives
from ..chain.markov import (chain_from_weights, column_weights, eq15_steps, expected_steps, immortal_reachable,
                            mass_outside, perron, point_weights, quasi_stationary, reachable_points, transient)

WARN_OUTSIDE = 0.01   # warn when more than this probability lies beyond the mesh's slopes
WARN_FRONTIER = 0.1   # warn when a life from nominal takes more frontier transitions than this
DISTRUST_SHARE = 0.2  # ... and that the answer is not to be trusted above this share of frontier steps
REFUSE_OUTSIDE = 0.5  # refuse when most of it does: the chain would answer another question


def check_question(columns, controller, mu: float, sigma: float) -> list:
    """Warnings for a question on this mesh; ValueError when it cannot be answered here."""
    if not (math.isfinite(mu) and math.isfinite(sigma)):
        raise UserError(f"--mu and --sigma must be finite numbers (deg), got {mu}, {sigma}")
    if sigma < 0:
        raise UserError(f"--sigma must be >= 0 deg (the std of the per-step slope), got {sigma:g}")
    if not hasattr(controller, "column_weights"):  # a policy object checks itself
        column_weights(columns, controller, mu, sigma)  # raises for a controller not in the mesh
    s = np.unique(np.asarray(columns)[:, 1])
    out = mass_outside(columns, mu, sigma)
    where = f"the mesh's slopes {s[0]:g}…{s[-1]:g} deg"
    if out > REFUSE_OUTSIDE:
        raise UserError(f"N({mu:g}, {sigma:g}) puts {out:.0%} of its slopes outside {where}: "
                         "choose --mu inside that range or build a mesh that covers it")
    return [f"{out:.1%} of the slopes of N({mu:g}, {sigma:g}) lie outside {where}; eq. 14 clips "
            "them to the end columns"] if out > WARN_OUTSIDE else []








def frontier_uses(mesh, T, keep, start: int, W, lam: float, qsd, Q=None) -> tuple[float, float, float]:
    """Expected numbers of frontier transitions (`guide.frontier_mask`: never expanded, snapped
    or sent out of the mesh, or borrowed from a far point) in a life from `start` and in one from the quasi-stationary
    distribution, discounted and capped like the guided growth's indicators
    (`guide.frontier_per_life`; `guide.qsd_uses` summed over the frontier, min(eq. 15, cap) ·
    qsd · f), and the per-step share qsd · f they count; ``Q``: `markov.transient(T)` if at hand."""
    from ..mesh import guide
    far = guide.frontier_mask(mesh["dist"][keep], float(mesh.meta.get("config", {}).get("threshold", 1.0)))
    f = guide.frontier_chance(W, far, keep)
    share = float(np.dot(qsd, f))
    return guide.frontier_per_life(T, start, f, Q=Q), min(eq15_steps(lam)[1], guide.LIFE_CAP) * share, share


def residual_life(T, m, start: int, burn_in: int, Q=None) -> float:
    """Exact mean residual life after `burn_in` steps from point `start` (module docstring);
    ``Q``: `markov.transient(T)` if at hand."""
    n = T.shape[0] - 1
    Qt = (transient(T) if Q is None else Q).T  # CSC: its products need no conversion
    p = np.zeros(n)
    p[start] = 1.0
    for _ in range(burn_in):
        p = Qt @ p
    alive = p.sum()
    if alive <= 0:
        return math.nan
    with np.errstate(invalid="ignore"):
        return float(np.dot(p[p > 0], m[p > 0]) / alive)


class Question:
    """Steps before failure for `controller` (an id, "random" or a `policies.Policy`) on per-step
    slopes ~ N(mu, sigma) deg, on `mesh`'s chain from its nominal point (module docstring). Each
    property is computed when first read and kept."""

    def __init__(self, mesh, controller, mu: float, sigma: float):
        self.mesh, self.controller, self.mu, self.sigma = mesh, controller, float(mu), float(sigma)
        self.checks = check_question(mesh.columns, controller, mu, sigma)  # refuses before any work
        self.compute_s = 0.0  # seconds spent computing this question's answers so far
        self._residual, self._lives = {}, {}

    def _timed(self, fn, *args):
        t0 = time.perf_counter()
        try:
            return fn(*args)
        finally:
            self.compute_s += time.perf_counter() - t0

    @functools.cached_property
    def start(self) -> int:
        """The nominal point (an index of the whole mesh)."""
        return self.mesh.nominal_point(self.controller)

    @functools.cached_property
    def W(self) -> np.ndarray:
        """(n, ncol) column probabilities per point (eq. 14; a policy's own weights)."""
        return self._timed(point_weights, self.mesh, self.controller, self.mu, self.sigma)

    @functools.cached_property
    def fail(self):
        """(n,) failures outside the columns (a policy's ``step_failure``: the footstep task's
        gaps), or None."""
        extra = getattr(self.controller, "step_failure", None)
        return None if extra is None else self._timed(extra, self.mesh, self.mu, self.sigma)

    @functools.cached_property
    def keep(self) -> np.ndarray:
        """The points reachable from the nominal point (sorted mesh indices)."""
        return self._timed(reachable_points, self.mesh.M, self.W, self.start)

    @property
    def i0(self) -> int:
        """The nominal point's index in the reachable chain."""
        return int(np.searchsorted(self.keep, self.start))

    @functools.cached_property
    def T(self):
        """The chain on the reachable points plus failure (CSR)."""
        return self._timed(chain_from_weights, self.mesh.M, self.W, self.keep, self.fail)

    @functools.cached_property
    def Q(self):
        return self._timed(transient, self.T)

    @functools.cached_property
    def T_mesh(self):
        """The chain on every mesh point plus failure (`markov.chain_from_weights`)."""
        return self._timed(chain_from_weights, self.mesh.M, self.W, None, self.fail)

    @functools.cached_property
    def _perron(self):
        lam, qsd = self._timed(perron, self.T, self.Q)
        return eq15_steps(lam), qsd

    @property
    def lambda2(self) -> float:
        return self._perron[0][0]

    @property
    def steps_eq15(self) -> float:
        """Eq. 15's 1/(1 - λ2) (Fig. 9's quantity; an eigenvalue, where the exact solve can take
        seconds near λ2 = 1)."""
        return self._perron[0][1]

    @property
    def qsd(self) -> np.ndarray:
        """The quasi-stationary distribution over the reachable points."""
        return self._perron[1]

    @property
    def singular(self) -> bool:
        """λ2 = 1 to 12 digits: I − Q is singular to working precision (the solves are not tried)."""
        return math.isinf(self.steps_eq15)

    @functools.cached_property
    def m(self) -> np.ndarray:
        """Exact mean steps before failure from every reachable point, (I - Q)⁻¹ 1."""
        if self.singular:
            return np.full(len(self.keep), np.inf)
        return self._timed(lambda: expected_steps(self.T, Q=self.Q, lam=self.lambda2))

    @property
    def steps_exact_nominal(self) -> float:
        return float(self.m[self.i0])

    @property
    def steps_exact_qsd(self) -> float:
        m, qsd = self.m, self.qsd
        with np.errstate(invalid="ignore"):
            return float(qsd @ m) if np.all(np.isfinite(m[qsd > 0])) else math.inf

    def steps_within(self, horizon: int) -> tuple[float, float]:
        """(E[min(L, H)], P(L <= H)) from the nominal point, H = `horizon` steps: the mean life
        counted up to the horizon, Σ_{k<H} P(L > k) with P(L > k) = e₀ Q^k 1, and the chance of
        failing within it — what a simulation whose lives stop at H measures without any
        censoring estimator (the sample mean of its capped lengths, its fraction of failures)."""
        horizon = int(horizon)
        if horizon < 1:
            raise UserError(f"a horizon is a positive number of steps, got {horizon}")
        key = ("within", horizon)
        if key not in self._residual:
            self._residual[key] = self._timed(lambda: capped_life([self.Q.T.tocsr()], self.i0, horizon))
        return self._residual[key]

    def residual(self, burn_in: int) -> float:
        """The exact mean residual life after `burn_in` steps from the nominal point."""
        if burn_in not in self._residual:
            self._residual[burn_in] = self._timed(residual_life, self.T, self.m, self.i0, burn_in, self.Q)
        return self._residual[burn_in]

    @functools.cached_property
    def _frontier(self) -> tuple[float, float, float]:
        return self._timed(frontier_uses, self.mesh, self.T, self.keep, self.i0, self.W, self.lambda2, self.qsd,
                           self.Q)

    @property
    def frontier(self) -> tuple[float, float]:
        """Frontier transitions per life from the nominal point and from the quasi-stationary
        distribution (`frontier_uses`)."""
        return self._frontier[:2]

    @property
    def frontier_share(self) -> float:
        """The share of the steps that are frontier transitions at quasi-stationarity (qsd · f, the
        per-step rate behind ``frontier_qsd_per_life``; `frontier_uses`)."""
        return self._frontier[2]

    @functools.cached_property
    def immortal(self) -> int:
        """Reachable points from which failure is unreachable (when the solve from nominal is infinite)."""
        return self._timed(immortal_reachable, self.T, self.i0) if not math.isfinite(self.m[self.i0]) else 0

    def chain_lives(self, lives: int, seed: int = 0, max_steps: int = 1_000_000, start="nominal") -> LifeTable:
        """Lives walked on the whole mesh's chain (the mesh Monte Carlo of eq. 14) from the nominal
        point or ("qsd") the quasi-stationary distribution of that chain; kept per arguments."""
        key = (lives, seed, max_steps, start)
        if key not in self._lives:
            s0 = self.start if start == "nominal" else quasi_stationary(self.T_mesh)
            self._lives[key] = chain_lives(self.T_mesh, s0, lives, seed=seed, max_steps=max_steps)
        return self._lives[key]

    @property
    def warnings(self) -> list:
        """The question's checks and what its answers warn about (module docstring)."""
        out = list(self.checks)
        if self.singular:
            out.append("λ2 = 1 to 12 digits: lives in this chain exceed ~10^12 steps, so the exact solves are "
                       "reported as infinite (not attempted: the system is singular to working precision)")
        frontier, frontier_qsd = self.frontier
        if self.immortal:
            out.append(f"{self.immortal} of the {len(self.keep)} points the chain reaches from the nominal state never "
                       "fail (failure is unreachable from them): the chain's mean life is infinite"
                       + (" — an artifact of the mesh (those points snap onto each other from outside their "
                          "cells), not a finding" if frontier_qsd > WARN_FRONTIER else ""))
        for where, uses, what in (("the nominal state", frontier, "the exact solve"),
                                  ("the quasi-stationary distribution", frontier_qsd, "eq. 15")):
            if uses > WARN_FRONTIER:
                out.append(f"a life from {where} takes {uses:.2g} frontier transitions (successors farther than a "
                           "cell from every point, never expanded or borrowed from a far point, snapped to "
                           f"their nearest points): {what} depends on them; a mesh "
                           "grown (guided) for this question would be more reliable")
        if self.frontier_share > DISTRUST_SHARE:
            out.append(f"{100 * self.frontier_share:.0f}% of the steps of a long life are frontier transitions: the "
                       "chain's mean life is not to be trusted here (a policy optimized on the chain steers into the "
                       "mesh's gaps; such questions were overrated 1.3–7.7×, docs/trust.md): take it from simulation, "
                       "fivelink montecarlo MESH with the same question")
        return out

    def answer(self, burn_in: int = 10) -> dict:
        """The `fivelink analyze --json` object (module docstring)."""
        mesh = self.mesh
        w = self.W[self.start]
        use = np.flatnonzero(w > 0)
        frontier, frontier_qsd = self.frontier
        out = {"controller": str(self.controller), "mu_deg": self.mu, "sigma_deg": self.sigma, "points": mesh.points,
               "lambda2": self.lambda2, "steps_eq15": self.steps_eq15, "steps_exact_nominal": self.steps_exact_nominal,
               "nominal_point": self.start, "reachable_points": int(len(self.keep)),
               "steps_exact_qsd": self.steps_exact_qsd, "burn_in": int(burn_in),
               "steps_residual": self.residual(burn_in), "failure_reachable": bool(np.isfinite(self.m[self.i0])),
               "immortal_points": self.immortal,
               "columns": mesh.columns[use].tolist(), "probabilities": w[use].tolist(),
               "mass_outside": mass_outside(mesh.columns, self.mu, self.sigma), "frontier_per_life": frontier,
               "frontier_qsd_per_life": frontier_qsd, "warnings": self.warnings,
               "closed": mesh.closed, "frontier_closed": bool(mesh.meta.get("frontier_closed", False)),
               "solve_s": self.compute_s}
        return out

    def release(self):
        """Drop the matrices (W, T, Q and the whole mesh's chain), keeping every answer computed so
        far; a later answer that needs them builds them again."""
        for name in ("W", "T", "Q", "T_mesh"):
            self.__dict__.pop(name, None)

    def __repr__(self):
        return f"Question({self.controller}, N({self.mu:g}, {self.sigma:g}) deg on {self.mesh!r})"


def analyze(mesh, controller, mu: float, sigma: float, burn_in: int = 10) -> dict:
    """``mesh.question(controller, mu, sigma).answer(burn_in)``: the `fivelink analyze --json` object."""
    return mesh.question(controller, mu, sigma).answer(burn_in)
