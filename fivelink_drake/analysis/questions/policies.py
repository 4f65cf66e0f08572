"""Controller-choice policies, one interface for the chain and for full simulation (Section IV-C,
Fig. 9; the optimal policy goes beyond the paper).

A `Policy` offers

* ``column_weights(mesh, mu, sigma) -> W`` (n, ncol): from each mesh point, the probability of
  each column (controller c, slope s) at a step when slopes ~ N(µ, σ) (deg) are binned to the
  columns by eq. 14; the chain is then T = Σ_k diag(W[:, k]) onehot(M[:, k])
  (`markov.chain_from_weights`; `markov.transition_matrix(mesh, policy, mu, sigma)`);
* ``__call__(rng, x, slope_deg) -> controller id``: the choice in simulation
  (`montecarlo.simulate_lives`), given the pre-impact state x (rad, rad/s) and the coming step's
  true slope (deg), which a look-ahead policy sees only through its own noisy estimate
  e = s + N(0, σn) drawn from `rng`. The same call chooses the controllers of a walk: a `Policy`
  is a `policy.Chooser`, which both walkers accept (``walk(x0, steps, policy, terrain,
  seed)``; step k draws from ``policy.chooser_rng(seed, k)``).

Policies: `Fixed` (one controller), `Random` (each controller with probability 1/2),
`SimpleSwitching` (the paper's: controller 1 when the estimate lies in a band around level
ground, controller 2 otherwise, so P(c = 1 | s) = Φ((hi - s)/σn) - Φ((lo - s)/σn)), and
`Optimal`: the table (mesh point, estimate bin) -> controller that maximizes the expected steps
before failure, found by `optimal_policy` (policy iteration on the chain, over every controller
of the mesh); in simulation it uses the nearest mesh point of the true state in the mesh's metric
(`nearest.NearestPoint`). On a mesh of other controllers than the paper's pair (a controller set
of K, `control.sets`), "simple" is `BestFixed`: per estimate bin the best fixed controller.

Life starts (``start``): the simple switching from controller 1's nominal state, the optimal
policy from the nominal state of the larger value when `optimal_policy` is given them.
"""
from __future__ import annotations

import functools

import numpy as np
from scipy.special import ndtr  # the standard normal CDF

from ...errors import UserError
from ...policy import Chooser
from ..chain.howard import (DISCOUNT, SIGMA_N, best_start, choice_weights, choosable, estimate_bins,  # noqa: F401
                            policy_iteration, slope_grid, table_weights)
from ..chain.markov import column_weights, mesh_controllers

# deg, default band of SimpleSwitching, measured on the default mesh (scripts/choose_band.py: mean
# log10 of eq. 15 over Fig. 9's questions with σn = 1): there controller 2 outlives controller 1
# at every µ for σ >= 1 (unlike the paper), so every band using controller 1 costs steps; the best
# band of width >= 1 deg is -1..0 (4.76 against 4.88 for controller 2 alone, 1.67 for controller 1).
BAND = (-1.0, 0.0)


class Policy(Chooser):
    """The interface (module docstring); subclasses set `name` and the two methods. A
    `policy.Chooser`, so both walkers (`sim.walker.Walker`, `fast.walker.FastWalker`) walk
    with it: ``walker.walk(x0, steps, policy, terrain, seed)``."""

    name = "policy"
    start = 1

    def column_weights(self, mesh: dict, mu: float, sigma: float) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, rng, x, slope_deg) -> int:
        raise NotImplementedError

    def __str__(self):
        return self.name


class Fixed(Policy):
    """One controller at every step."""

    def __init__(self, controller: int):
        self.controller = self.start = int(controller)
        self.name = str(self.controller)

    def column_weights(self, mesh, mu, sigma):
        return np.broadcast_to(column_weights(mesh["columns"], self.controller, mu, sigma), mesh["M"].shape)

    def __call__(self, rng, x, slope_deg):
        return self.controller


class Random(Policy):
    """Each controller of the mesh with equal probability at every step, independently."""

    name = "random"

    def __init__(self, ids=(1, 2)):
        self.ids = sorted(int(i) for i in ids)
        self.start = self.ids[0]

    def column_weights(self, mesh, mu, sigma):
        return np.broadcast_to(column_weights(mesh["columns"], "random", mu, sigma), mesh["M"].shape)

    def __call__(self, rng, x, slope_deg):
        return self.ids[int(rng.integers(len(self.ids)))]


def _weights_from_choice(mesh, mu, sigma, choice) -> np.ndarray:
    """W from P(c | point, true slope) (`howard.choice_weights` on the mesh's columns)."""
    return choice_weights(mesh["columns"], mesh["M"].shape, mu, sigma, choice)


class SimpleSwitching(Policy):
    """The paper's simple switching on a noisy one-step estimate e = s + N(0, σn) of the next
    slope: controller 1 if lo <= e <= hi (deg), else controller 2 (Fig. 9)."""

    def __init__(self, sigma_n: float = SIGMA_N, band=BAND, near=1, far=2):
        lo, hi = (float(v) for v in band)
        if not (sigma_n >= 0 and lo <= hi):
            raise UserError(f"simple switching needs sigma_n >= 0 and band lo <= hi, got {sigma_n}, {band}")
        self.sigma_n, self.band, self.near, self.far = float(sigma_n), (lo, hi), int(near), int(far)
        self.start = self.near
        self.name = f"simple(band {lo:g}..{hi:g}, sigma_n {sigma_n:g})"

    def p_near(self, s) -> np.ndarray:
        """P(controller `near` | true slope s) = P(lo <= s + N(0, σn) <= hi)."""
        s = np.asarray(s, float)
        lo, hi = self.band
        if self.sigma_n == 0:
            return ((s >= lo) & (s <= hi)).astype(float)
        return ndtr((hi - s) / self.sigma_n) - ndtr((lo - s) / self.sigma_n)

    def column_weights(self, mesh, mu, sigma):
        def choice(c, s):  # on a mesh of more controllers, the others are never chosen
            return self.p_near(s) if c == self.near else 1.0 - self.p_near(s) if c == self.far else np.zeros(len(s))
        return _weights_from_choice(mesh, mu, sigma, choice)

    def __call__(self, rng, x, slope_deg):
        e = slope_deg + self.sigma_n * rng.standard_normal()
        return self.near if self.band[0] <= e <= self.band[1] else self.far


class Optimal(Policy):
    """A table (mesh point, estimate bin) -> controller (from `optimal_policy`)."""

    def __init__(self, mesh: dict, table, sigma_n: float, meta_question=None):
        self.table = np.asarray(table, int)
        self._points = {"P": mesh["P"], "metric": mesh["metric"]}  # what `locate` needs (not the whole mesh)
        self.sigma_n = float(sigma_n)
        s, _ = slope_grid(mesh["columns"])
        self.edges, self.P_bin = estimate_bins(s, self.sigma_n)
        self.start = 1
        self.question = meta_question or {}
        self.name = f"optimal(sigma_n {sigma_n:g})"

    @functools.cached_property
    def locate(self):
        """The nearest mesh point of a state (`nearest.NearestPoint`), built when first used (in
        simulation; the chain never needs it)."""
        from ..chain.nearest import NearestPoint
        return NearestPoint(self._points)

    def column_weights(self, mesh, mu, sigma):
        return table_weights(mesh["columns"], mesh["M"].shape, self.table, self.P_bin, mu, sigma)

    def __call__(self, rng, x, slope_deg):
        e = slope_deg + self.sigma_n * rng.standard_normal()
        b = int(np.searchsorted(self.edges, e, side="right") - 1)
        i = int(self.locate(x)[0][0])
        return int(self.table[i, b])


def optimal_policy(mesh: dict, mu: float, sigma: float, sigma_n: float = SIGMA_N, table=None,
                   max_sweeps: int = 50, starts=None, among=None, prior=None) -> Optimal:
    """The policy maximizing the expected steps before failure from every mesh point, given the
    point and the estimate bin, for slopes ~ N(µ, σ) binned by eq. 14 and e = s + N(0, σn):
    `howard.policy_iteration` from `table` (e.g. a neighbouring question's) or, by default, the
    better fixed controller at each point. `starts` {controller: its nominal point}: a life
    then starts from the nominal state of the largest value (``policy.start``, `howard.best_start`).
    `among`: the controller ids the policy may choose (default: every controller of the mesh),
    e.g. a nested subset of a K-controller mesh for "how many controllers are needed". `prior`:
    the slope columns' probabilities P(s) in slope order, instead of eq. 14's for N(µ, σ) (e.g.
    the mixture of an alternating terrain's two means, whose phase the policy does not see).
    """
    question = {"mu": mu, "sigma": sigma, "sigma_n": sigma_n}
    table, V = policy_iteration(mesh["M"], mesh["columns"], mu, sigma, sigma_n, table, max_sweeps, among, prior,
                                on_sweep=lambda sweep, V: question.update(sweeps=sweep, values=V))
    policy = Optimal(mesh, table, sigma_n, question)
    ids = choosable(slope_grid(mesh["columns"])[1], among)
    if starts:
        policy.start = best_start(V, starts, ids)
    if among is not None:
        policy.name = f"optimal(sigma_n {sigma_n:g}, among {', '.join(map(str, ids))})"
    return policy


class BestFixed(Policy):
    """The simple switching over K controllers: the best fixed controller for the estimated slope.

    The estimate e = s + N(0, σn) of the coming step's slope is binned like the optimal policy's
    (`estimate_bins`: bins centred on the mesh's slopes, the end bins open); in bin b, centred on
    slope s_b, the policy uses ``table[b]``: the controller with the largest exact mean steps
    before failure from its own nominal point on the mesh's chain for slopes ~ N(s_b, σ), σ the
    question's (`best_fixed_table`; ties, e.g. controllers that never fail there, go to the
    controller that is best in the most bins, so the policy switches less, then to the lowest
    id). The table depends on the mesh and σ, not on µ or σn. A life starts at the nominal state
    of the controller of the bin of level ground. Each bin's choice ignores what switching
    costs (a state left by one controller may be poor for the next): the optimal policy
    accounts for it, this one does not."""

    def __init__(self, mesh: dict, table, sigma_n: float, sigma: float, lives=None):
        self.table = np.asarray(table, int)
        self.sigma_n, self.sigma = float(sigma_n), float(sigma)
        if not self.sigma_n >= 0:
            raise UserError(f"the simple switching needs sigma_n >= 0, got {sigma_n}")
        self.slopes, _ = slope_grid(mesh["columns"])
        if self.table.shape != self.slopes.shape:
            raise UserError(f"a best-fixed table has one controller per mesh slope ({len(self.slopes)}), "
                             f"got {self.table.shape}")
        self.edges, self.P_bin = estimate_bins(self.slopes, self.sigma_n)
        self.lives = lives  # {controller: (nb,) the exact lives the table was chosen from}
        self.start = int(self.table[self._bin(0.0)])
        self.name = f"simple(best fixed controller per estimate for sigma {self.sigma:g}, sigma_n {self.sigma_n:g})"

    def _bin(self, e) -> int:
        return int(np.searchsorted(self.edges, e, side="right") - 1)

    def column_weights(self, mesh, mu, sigma):
        return _weights_from_choice(mesh, mu, sigma, lambda c, s: self.P_bin @ (self.table == c).astype(float))

    def __call__(self, rng, x, slope_deg):
        e = slope_deg + self.sigma_n * rng.standard_normal()
        return int(self.table[self._bin(e)])

    def runs(self) -> list:
        """[(controller, lowest slope, highest slope)] of the table's runs of one controller (deg,
        bin centres; the end bins reach beyond)."""
        out = []
        for b, c in enumerate(self.table.tolist()):
            if out and out[-1][0] == c:
                out[-1][2] = float(self.slopes[b])
            else:
                out.append([c, float(self.slopes[b]), float(self.slopes[b])])
        return [tuple(r) for r in out]


def best_fixed_table(mesh, sigma: float, among=None) -> tuple[np.ndarray, dict]:
    """(table, lives) of `BestFixed` on a `mesh.Mesh`: lives[c][b] the exact mean steps before
    failure of fixed controller c from its nominal point on slopes ~ N(s_b, σ) (the chain
    restricted to what that start reaches, `question.Question`), table[b] the controller of the
    largest; of equal ones (to a relative 1e-9, or both infinite) the one that is best in the
    most bins, then the lowest id. `among`: the controllers it may choose (`choosable`)."""
    from .question import Question
    s, idx = slope_grid(mesh["columns"])
    ids = choosable(idx, among)
    lives = {}
    for c in ids:
        row = []
        for e in s:
            q = Question(mesh, c, float(e), float(sigma))
            row.append(q.steps_exact_nominal)
            q.release()
        lives[c] = np.array(row)
    stack = np.stack([lives[c] for c in ids])
    best = stack.max(axis=0)
    with np.errstate(invalid="ignore"):  # inf - inf: two controllers that never fail there tie
        tied = (stack == best) | (np.abs(stack - best) <= 1e-9 * np.abs(best))
    wins = tied.sum(axis=1)  # bins where each controller is (one of) the best
    score = np.where(tied, wins[:, None], -1)
    return np.asarray(ids)[np.argmax(score, axis=0)], lives  # argmax: the lowest id of equal scores


def make_policy(spec, mesh=None, mu: float = 0.0, sigma: float = 1.0, sigma_n: float = SIGMA_N, band=BAND,
                among=None):
    """The controller choice named `spec`: an id or "random" (returned as is), "simple" or
    "optimal" (`optimal_policy` for this question over every controller of the mesh; needs the
    mesh, and starts from the best nominal point when the mesh is a `mesh.Mesh`). "simple" is
    the paper's `SimpleSwitching(sigma_n, band)` between controllers 1 and 2 without a mesh or on
    a mesh of exactly the model's own two (``own_controllers``), and on a mesh of a controller
    set (K of them, `control.sets`) the best fixed controller for the estimated slope
    (`BestFixed`, for the question's σ). A mesh of one controller is refused. `among`: the
    controller ids "simple" (over a set) and "optimal" may choose (`choosable`; default all)."""
    ids = None if mesh is None else mesh_controllers(mesh["columns"])
    if among is not None and spec not in ("simple", "optimal"):
        raise UserError(f"a choice among controllers {sorted(among)} is for the simple and optimal policies, "
                         f"not {spec}")
    if among is not None and ids is None:
        raise UserError("a choice among controllers is made on a mesh's chain: give a mesh")
    if spec in ("simple", "optimal") and ids is not None and len(ids) < 2:
        raise UserError(f"the {spec} switching policy chooses among two or more controllers (controllers 1 and 2 "
                         f"on the paper's meshes); this mesh has only {ids} (a scoped mesh: use the default mesh)")
    if spec == "simple":
        if ids is None or (ids == [1, 2] and getattr(mesh, "own_controllers", True) and among is None):
            return SimpleSwitching(sigma_n, band)
        if not hasattr(mesh, "nominal_point"):
            raise UserError("the simple switching over more than two controllers is chosen on a mesh's chain: "
                             "give a mesh.Mesh")
        from .question import check_question
        check_question(mesh["columns"], SimpleSwitching(sigma_n), mu, sigma)  # refuse before the work
        table, lives = best_fixed_table(mesh, sigma, among)
        return BestFixed(mesh, table, sigma_n, sigma, lives)
    if spec == "optimal":
        if mesh is None:
            raise UserError("the optimal policy is computed on a mesh's chain: give a mesh (montecarlo MESH)")
        from .question import check_question
        check_question(mesh["columns"], SimpleSwitching(sigma_n, band), mu, sigma)  # refuse before the work
        starts = mesh.nominal_points() if hasattr(mesh, "nominal_points") else None
        return optimal_policy(mesh, mu, sigma, sigma_n, starts=starts, among=among)
    return spec
