"""The safe sets of `questions.safety` checked by full simulation (`fivelink safety --simulate`).

Lives started at mesh points' states take steps on admissible slopes chosen by a greedy
adversary (the column whose predicted next point — the nearest mesh point's M entry — is
nearest the unsafe set in the mesh's metric, or deepest inside it: `questions.safety.
adversary_scores`) or at random, with the compiled step map and the mesh's failure set
(`simulate_bounded`); `check_policy` runs both walks from sampled safe points and two adversarial
steps from sampled unsafe ones.
"""
from __future__ import annotations

from collections import Counter

import numpy as np

from ..chain.nearest import NearestPoint
from ..executors import failure_names, step_rows
from ..questions.safety import admissible, adversary_scores, bounds_pair, levels


def simulate_bounded(mesh, controllers, bounds, start_points, steps: int,
                     mode: str = "adversarial", seed: int = 0, margin: float = 0.0, score=None) -> dict:
    """Lives from the states of mesh points `start_points`, `steps` steps each on admissible
    columns picked by the greedy adversary or uniformly at random (module docstring); full
    simulation with the mesh's failure set. Counts falls (and the step they happened at) and
    the steps on which the nearest mesh point of the true state was unsafe. ``score``:
    `adversary_scores` for these arguments, if at hand."""
    if mode not in ("adversarial", "random"):
        raise ValueError(f"mode must be adversarial or random, got {mode!r}")
    cols = np.asarray(mesh["columns"], float)
    adm = admissible(cols, controllers, bounds)
    score = adversary_scores(mesh, controllers, bounds, margin) if score is None else score
    near, rng = NearestPoint(mesh), np.random.default_rng(seed)
    X = np.asarray(mesh["P"], float)[np.asarray(start_points, int)].copy()
    alive = np.ones(len(X), bool)
    fell_at, off_safe, taken = np.zeros(len(X), int), 0, 0
    causes, names = Counter(), failure_names()
    check, model, cset = mesh.check_liftoff, mesh.model, getattr(mesh, "controller_set", None)
    for step in range(1, steps + 1):
        idx = np.flatnonzero(alive)
        if not len(idx):
            break
        j, _ = near(X[idx])
        off_safe += int(np.sum(np.isfinite(score[j]) & (score[j] < 0)))
        pick = (adm[np.argmin(score[mesh["M"][j][:, adm]], axis=1)] if mode == "adversarial"
                else adm[rng.integers(len(adm), size=len(idx))])
        res = step_rows(X[idx], cols[pick, 0].astype(int), cols[pick, 1], check, model, cset)
        taken += len(idx)
        ok = res["codes"] == 0
        X[idx[ok]] = res["x_next"][ok]
        for i, code in zip(idx[~ok], res["codes"][~ok]):
            alive[i], fell_at[i] = False, step
            causes[names[int(code)]] += 1
    return {"mode": mode, "bounds": bounds_pair(bounds), "lives": int(len(X)), "steps": int(taken),
            "falls": int((~alive).sum()), "fell_at_step": Counter(fell_at[~alive].tolist()),
            "causes": dict(causes), "off_safe_steps": int(off_safe)}


def check_policy(mesh, controllers, bounds, lives: int = 20, steps: int = 100,
                 seed: int = 0, margin: float = 0.0) -> dict:
    """Simulation checks of one policy's safe set: `lives` sampled safe points walked `steps`
    steps by the adversary and at random (no fall is the claim), and `lives` sampled unsafe
    points walked 2 steps by the adversary (how many fall within one or two steps)."""
    lev = levels(mesh, controllers, bounds, margin)
    score = adversary_scores(mesh, controllers, bounds, margin, lev)  # once for the three walks
    rng = np.random.default_rng(seed)
    safe, unsafe = np.flatnonzero(~np.isfinite(lev)), np.flatnonzero(np.isfinite(lev))
    out = {}
    if len(safe):
        starts = rng.choice(safe, size=min(lives, len(safe)), replace=False)
        for mode in ("adversarial", "random"):
            out[mode] = simulate_bounded(mesh, controllers, bounds, starts, steps, mode, seed, margin, score)
    if len(unsafe):
        starts = rng.choice(unsafe, size=min(lives, len(unsafe)), replace=False)
        out["unsafe"] = simulate_bounded(mesh, controllers, bounds, starts, 2, "adversarial", seed, margin,
                                         score)
    return out
