"""The distance a mesh uses to decide that a state is new (eq. 13), as a linear map z = L x.

Two metrics, both ``d(x, p)² = |L (x - p)|²`` with x = [q1..q5, q̇1..q̇5] (rad, rad/s):

* ``table_iv`` — the paper's eq. 13: L = diag(1 / R_i), R of Table IV (times ``radius_scale``).
* ``sensitivity`` — a metric matched to the dynamics (this project's default; a deviation from
  the paper): two states are close when their *successors* are close. With J(x, c, s) the
  Jacobian of the step map (forward differences) and W = diag(1 / R²) measuring the successor
  in Table IV units,

      G = E[ J(x, c, s)ᵀ W J(x, c, s) ]   (average over reachable states x and columns (c, s))
      L = (G + ε W)^½ / radius_scale,

  the "active subspace" of the step map (P. G. Constantine, *Active Subspaces*, SIAM 2015).
  With ``metric_horizon`` H > 1 the successors H steps ahead count too,

      G = Σ_{t=1..H} E[ J_tᵀ W J_t ],   J_t the Jacobian of t steps (random columns),

  so directions whose errors persist (controller 2's slow mode, eigenvalue 0.68) get finer
  cells than those the controllers erase within a step. The
  controllers contract most directions within a step (at the level-ground fixed points the
  step map's eigenvalues are 0.34 (controller 1) and 0.68 (controller 2), all others below
  0.07), so G is nearly rank one or two: the mesh is fine along the few directions that decide
  the future (mostly a combination of q̇1 and q2) and coarse along the ones the controllers
  erase, where Table IV's radii spend most points. ε keeps cells bounded in every direction.
  With threshold 1, a state is new when its successor would differ from the nearest point's by
  more than ``radius_scale`` Table IV units.

The sampled states come from short seeded walks from the seed states with a random controller
and a random slope column per step, so G depends only on the config.
"""
from __future__ import annotations

import numpy as np

TABLE_IV_METRIC = "table_iv"
SENSITIVITY_METRIC = "sensitivity"
METRICS = (TABLE_IV_METRIC, SENSITIVITY_METRIC)
FD_STEP = 1e-5  # forward-difference step, in units of the smallest Table IV radius per R_i / R_min


def table_iv_map(radii: np.ndarray) -> np.ndarray:
    return np.diag(1.0 / np.asarray(radii, float))


def sample_states(seeds, columns, walkers: int, steps: int, seed: int, step_fn) -> np.ndarray:
    """Pre-impact states of `walkers` walks of `steps` steps from the seeds, random column each
    step (a fallen walker restarts from a seed)."""
    rng = np.random.default_rng([seed, 7])
    X = seeds[rng.integers(len(seeds), size=walkers)]
    out = []
    for _ in range(steps):
        k = rng.integers(len(columns), size=walkers)
        res = step_fn(X, columns[k, 0].astype(np.int64), columns[k, 1])
        ok = res["codes"] == 0
        X = np.where(ok[:, None], res["x_next"], seeds[rng.integers(len(seeds), size=walkers)])
        out.append(X[ok])
    return np.concatenate(out)


def sensitivity_gram(states, columns, radii, per_state: int, seed: int, step_fn, horizon: int = 1,
                     clip: float = 0.0) -> np.ndarray:
    """G = Σ_{t=1..horizon} mean J_tᵀ diag(1/R²) J_t over the states, `per_state` random columns
    each, J_t the Jacobian of t steps (a fresh random column per step; forward differences
    carried through the steps). horizon 1 is the one-step G. With ``clip`` c > 0 each sample's
    term is scaled by min(1, c · median / its trace), so no sample weighs more than c times the
    median one (`_clipped`)."""
    R = np.asarray(radii, float)
    rng = np.random.default_rng([seed, 11])
    k = rng.integers(len(columns), size=(len(states), per_state)).ravel()
    base = np.repeat(states, per_state, axis=0)
    dx = FD_STEP * R / R.min()
    rows = np.concatenate([base[:, None, :], base[:, None, :] + np.diag(dx)[None]], axis=1).reshape(-1, 10)
    G = np.zeros((10, 10))
    ok = np.ones(len(base), bool)
    for t in range(horizon):
        if t:
            k = rng.integers(len(columns), size=len(base))
        res = step_fn(rows, np.repeat(columns[k, 0], 11).astype(np.int64), np.repeat(columns[k, 1], 11))
        ok &= np.all(res["codes"].reshape(-1, 11) == 0, axis=1)
        if ok.sum() < 10:
            if t == 0:
                raise RuntimeError(f"sensitivity metric: only {int(ok.sum())} sampled transitions succeeded")
            break
        Y = res["x_next"].reshape(-1, 11, 10)
        J = (Y[ok, 1:, :] - Y[ok, :1, :]) / dx[None, :, None] / R[None, None, :]  # (n, input, output)
        Jw = J * np.sqrt(_clipped(J, clip))[:, None, None] if clip else J
        G += np.einsum("nio,njo->ij", Jw, Jw) / ok.sum()
        rows = np.nan_to_num(res["x_next"])
    return G


def _clipped(J, clip: float) -> np.ndarray:
    """Per-sample weights min(1, clip · median(tr) / tr), tr = trace JᵀJ.

    The sampled sensitivities are heavy-tailed: on the default config's 300 states the one-step
    traces' median is 2.3e5, their 90th percentile 6.4e6 and their largest 3.7e8; one two-step
    sample (controller 2 then 2, trace 1.4e12, 5e7 times the two-step median) makes the two-step
    term along q2 2.1e9 instead of 6.1e6, and with it sets the default metric's cell size along
    q2 everywhere (README, "The last round of work")."""
    tr = np.einsum("nio,nio->n", J, J)
    return np.minimum(1.0, clip * np.median(tr) / np.maximum(tr, 1e-300))


def sensitivity_map(G: np.ndarray, radii, regularization: float) -> np.ndarray:
    """L = (G + ε diag(1/R²))^½ (symmetric square root)."""
    R = np.asarray(radii, float)
    w, V = np.linalg.eigh(G + regularization * np.diag(1.0 / R ** 2))
    return (V * np.sqrt(np.maximum(w, 0.0))) @ V.T


def metric_map(config, seeds, step_fn) -> np.ndarray:
    """The config's L (before division by radius_scale)."""
    radii = np.asarray(config.radii_e3) * 1e-3
    if config.metric == TABLE_IV_METRIC:
        return table_iv_map(radii)
    states = sample_states(np.asarray(seeds), config.columns, config.metric_walkers, config.metric_steps,
                           config.seed, step_fn)
    rng = np.random.default_rng([config.seed, 13])
    states = states[rng.permutation(len(states))[:config.metric_samples]]
    G = sensitivity_gram(states, config.columns, radii, config.metric_columns_per_state, config.seed, step_fn,
                         config.metric_horizon, config.metric_clip)
    return sensitivity_map(G, radii, config.metric_regularization)
