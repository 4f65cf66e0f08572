"""One question answered on a mesh's chain: steps before failure for a controller and N(µ, σ).

`analyze(mesh, meta, controller, mu, sigma)` returns a dict (the `fivelink analyze --json`
object):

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
  a cell from every point: never expanded, or borrowed from a far point, see `analysis.mesh`)
  in a life from the nominal point — the error indicator of `analysis.guide`;
  a warning above 0.1; ``frontier_qsd_per_life``: the same for a life from the quasi-stationary
  distribution (eq. 15's start, `guide.qsd_uses`), with the same warning;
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

import math
import time

import numpy as np

from .markov import (chain_from_weights, column_weights, eq15_steps, expected_steps, mass_outside, mesh_controllers,
                     immortal_reachable, metastable_steps, perron, point_weights, reachable_points,
                     start_controller, transient)

WARN_OUTSIDE = 0.01   # warn when more than this probability lies beyond the mesh's slopes
WARN_FRONTIER = 0.1   # warn when a life from nominal takes more frontier transitions than this
REFUSE_OUTSIDE = 0.5  # refuse when most of it does: the chain would answer another question


def check_question(columns, controller, mu: float, sigma: float) -> list:
    """Warnings for a question on this mesh; ValueError when it cannot be answered here."""
    if not (math.isfinite(mu) and math.isfinite(sigma)):
        raise ValueError(f"--mu and --sigma must be finite numbers (deg), got {mu}, {sigma}")
    if sigma < 0:
        raise ValueError(f"--sigma must be >= 0 deg (the std of the per-step slope), got {sigma:g}")
    if not hasattr(controller, "column_weights"):  # a policy object checks itself
        column_weights(columns, controller, mu, sigma)  # raises for a controller not in the mesh
    s = np.unique(np.asarray(columns)[:, 1])
    out = mass_outside(columns, mu, sigma)
    where = f"the mesh's slopes {s[0]:g}…{s[-1]:g} deg"
    if out > REFUSE_OUTSIDE:
        raise ValueError(f"N({mu:g}, {sigma:g}) puts {out:.0%} of its slopes outside {where}: "
                         "choose --mu inside that range or build a mesh that covers it")
    return [f"{out:.1%} of the slopes of N({mu:g}, {sigma:g}) lie outside {where}; eq. 14 clips "
            "them to the end columns"] if out > WARN_OUTSIDE else []


def nominal_point(mesh: dict, meta: dict, controller) -> int:
    """The mesh point of the nominal state used as the start (module docstring)."""
    ids = mesh_controllers(mesh["columns"])
    c = start_controller(controller, ids)
    known = meta.get("nominal_points") or {}
    if str(c) in known:
        return int(known[str(c)])
    x = nominal_state_of(controller, ids, meta=meta)
    L = mesh["metric"] if "metric" in mesh else np.diag(1.0 / _radii(meta))
    return int(np.argmin(np.sum(((mesh["P"] - x) @ L.T) ** 2, axis=1)))


def nominal_state_of(controller, ids, mesh=None, meta=None, model=None) -> np.ndarray:
    """The nominal (level-ground) pre-impact state a question starts from: the mesh's own point
    when the mesh was seeded with it (the chain and the simulation then start from the same
    state, and it is not settled again), else settled with the compiled map (`sim.nominal`)."""
    c = start_controller(controller, ids)
    known = (meta or {}).get("nominal_points") or {}
    if mesh is not None and str(c) in known:
        return np.array(mesh["P"][int(known[str(c)])])
    from ..sim.nominal import nominal_state
    from .artifact import mesh_model
    from .executors import step_map
    fast = step_map(model if model is not None else mesh_model(meta))
    return nominal_state(c, fast.step, fast.controllers)


def _radii(meta):
    cfg = meta["config"]
    return np.asarray(cfg["radii_e3"]) * 1e-3 * cfg["radius_scale"]


def frontier_uses(mesh: dict, meta: dict, T, keep, start: int, W, lam: float, qsd, Q=None) -> tuple[float, float]:
    """Expected numbers of frontier transitions (`guide.frontier_mask`: never expanded, snapped
    or sent out of the mesh, or borrowed from a far point) in a life from `start` and in one from the quasi-stationary
    distribution, discounted and capped like the guided growth's indicators
    (`guide.frontier_per_life`; `guide.qsd_uses` summed over the frontier, min(eq. 15, cap) ·
    qsd · f); ``Q``: `markov.transient(T)` if at hand."""
    from . import guide
    far = guide.frontier_mask(mesh["dist"][keep], float(meta.get("config", {}).get("threshold", 1.0)))
    f = guide.frontier_chance(W, far, keep)
    at_qsd = min(eq15_steps(lam)[1], guide.LIFE_CAP) * float(np.dot(qsd, f))
    return guide.frontier_per_life(T, start, f, Q=Q), at_qsd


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


def reachable_chain(mesh: dict, controller, mu: float, sigma: float, start: int, W=None):
    """(T on the points reachable from `start` plus failure, those points, start's index in it);
    W the question's `point_weights` when the caller has them already."""
    W = point_weights(mesh, controller, mu, sigma) if W is None else W
    keep = reachable_points(mesh["M"], W, start)
    return chain_from_weights(mesh["M"], W, keep), keep, int(np.searchsorted(keep, start))


def steps_eq15(mesh: dict, meta: dict, controller, mu: float, sigma: float) -> float:
    """Eq. 15's 1/(1 - λ2) on the chain reachable from the nominal point (Fig. 9's quantity;
    an eigenvalue, milliseconds, where the exact solve can take seconds near λ2 = 1)."""
    return metastable_steps(reachable_chain(mesh, controller, mu, sigma, nominal_point(mesh, meta, controller))[0])[1]


def analyze(mesh: dict, meta: dict, controller, mu: float, sigma: float, burn_in: int = 10) -> dict:
    warnings = check_question(mesh["columns"], controller, mu, sigma)
    i0_full = nominal_point(mesh, meta, controller)
    t0 = time.perf_counter()
    W = point_weights(mesh, controller, mu, sigma)
    T, keep, i0 = reachable_chain(mesh, controller, mu, sigma, i0_full, W)
    Q = transient(T)  # sliced once: four uses below
    lam, qsd = perron(T, Q)
    lam, n_eig = eq15_steps(lam)
    if math.isinf(n_eig):  # λ2 = 1 to 1e-12: I − Q is singular to working precision
        m = np.full(len(keep), np.inf)
        warnings = warnings + ["λ2 = 1 to 12 digits: lives in this chain exceed ~10^12 steps, so the exact solves "
                               "are reported as infinite (not attempted: the system is singular to working precision)"]
    else:
        m = expected_steps(T, Q=Q, lam=lam)
    w = W[i0_full]
    use = np.flatnonzero(w > 0)
    with np.errstate(invalid="ignore"):
        m_qsd = float(qsd @ m) if np.all(np.isfinite(m[qsd > 0])) else math.inf
    frontier, frontier_qsd = frontier_uses(mesh, meta, T, keep, i0, W, lam, qsd, Q)
    immortal = immortal_reachable(T, i0) if not math.isfinite(m[i0]) else 0
    if immortal:
        warnings = warnings + [f"{immortal} of the {len(keep)} points the chain reaches from the nominal state never fail "
                               "(failure is unreachable from them): the chain's mean life is infinite"
                               + (" — an artifact of the mesh (those points snap onto each other from outside their "
                                  "cells), not a finding" if frontier_qsd > WARN_FRONTIER else "")]
    for where, uses, what in (("the nominal state", frontier, "the exact solve"),
                              ("the quasi-stationary distribution", frontier_qsd, "eq. 15")):
        if uses > WARN_FRONTIER:
            warnings = warnings + [f"a life from {where} takes {uses:.2g} frontier transitions (successors farther than a "
                                   "cell from every point, never expanded or borrowed from a far point, snapped to "
                                   f"their nearest points): {what} depends on them; a mesh "
                                   "grown (guided) for this question would be more reliable"]
    return {"controller": str(controller), "mu_deg": mu, "sigma_deg": sigma, "points": int(len(mesh["P"])),
            "lambda2": lam, "steps_eq15": n_eig, "steps_exact_nominal": float(m[i0]), "nominal_point": i0_full,
            "reachable_points": int(len(keep)),
            "steps_exact_qsd": m_qsd, "burn_in": int(burn_in),
            "steps_residual": residual_life(T, m, i0, burn_in, Q), "failure_reachable": bool(np.isfinite(m[i0])),
            "immortal_points": immortal,
            "columns": mesh["columns"][use].tolist(), "probabilities": w[use].tolist(),
            "mass_outside": mass_outside(mesh["columns"], mu, sigma), "frontier_per_life": frontier,
            "frontier_qsd_per_life": frontier_qsd,
            "warnings": warnings,
            "closed": bool(meta.get("closed", True)), "frontier_closed": bool(meta.get("frontier_closed", False)),
            "solve_s": time.perf_counter() - t0}
