"""A design's figures (`analysis.design`): convergence, and mean life against cost of transport.

Left: per generation the best score so far, the generation's best and median (symlog: an
inadmissible candidate scores −V, its violation, an admissible one its mean life T/(F+1) ≥ 1,
steps) and, on the right axis, the admissible share. Right: every admissible candidate the design
evaluated, its life score T/(F+1) (the mean life before any energy weighting) against its
nominal step's mechanical cost of transport (the stability–energy trade-off), else against its
nominal speed (m/s) when the diagnostics carry no CoT; the candidates not dominated in (higher
life, lower CoT) joined as the Pareto front.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .figures import _save  # noqa: E402


def pareto_front(cost, life) -> np.ndarray:
    """Indices of the points not dominated in (lower `cost`, higher `life`), by increasing cost."""
    order = np.lexsort((-np.asarray(life), np.asarray(cost)))
    front, best = [], -np.inf
    for i in order:
        if life[i] > best:
            front.append(i)
            best = life[i]
    return np.array(front, int)


def design_figure(state: dict, path, name: str = "designed") -> str:
    h = state["history"]
    g = np.array([r["generation"] + 1 for r in h])
    best = np.maximum.accumulate([r["best"] for r in h])
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    left.plot(g, best, "k-", lw=2, label="best so far")
    left.plot(g, [r["best"] for r in h], "o", color="C0", label="generation best")
    left.plot(g, [r["median"] for r in h], "s", color="C1", mfc="white", label="generation median")
    left.set(yscale="symlog", xlabel="generation", ylabel="score (steps; < 0: violation)",
             title=f"{name}: convergence")
    share = left.twinx()
    share.plot(g, [r["admissible"] / r["candidates"] for r in h], "--", color="C2", label="admissible share")
    share.set(ylim=(0, 1.05), ylabel="admissible share")
    left.legend(loc="upper left", fontsize=8)
    ev = [e for e in state["evaluated"] if e.get("admissible", True)]  # older records held the admissible only
    key = "cot" if ev and all("cot" in e for e in ev) else "speed"
    if ev:
        x = np.array([e[key] for e in ev])
        y = np.array([e["life"] if e.get("life") is not None else e["score"] for e in ev])
        sc = right.scatter(x, y, c=[e["generation"] for e in ev], s=12, cmap="viridis")
        fig.colorbar(sc, ax=right, label="generation")
        if key == "cot":
            front = pareto_front(x, y)
            right.plot(x[front], y[front], "r-", lw=1, label="Pareto front (life up, CoT down)")
            right.legend(loc="lower right", fontsize=8)
    right.set(yscale="log", xlabel="cost of transport" if key == "cot" else "nominal speed (m/s)",
              ylabel="mean life T/(F+1) (steps)", title="admissible candidates: stability vs energy")
    fig.tight_layout()
    return str(_save(fig, Path(path)))
