"""Figs. 7–8: the mesh's pre-impact states split into safe and unsafe for bounded slopes
(`analysis.safety`), angles (Fig. 7: q2..q5, deg) and rates (Fig. 8: q̇1, q̇2, q̇3, q̇5, deg/s)
against q1 (deg), and q̇4 (deg/s) against q1 in both (the paper's axes are q1 and q̇4: a large
swing-tip rate q̇4 foretells a fall). One panel per coordinate."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .figures import _save  # noqa: E402

DEG = 180.0 / math.pi
LABELS = ["q1 (deg)", "q2 (deg)", "q3 (deg)", "q4 (deg)", "q5 (deg)",
          "q̇1 (deg/s)", "q̇2 (deg/s)", "q̇3 (deg/s)", "q̇4 (deg/s)", "q̇5 (deg/s)"]
PANELS = {"fig7": (1, 2, 3, 4, 8), "fig8": (5, 6, 7, 9, 8)}


def safe_unsafe(P, safe, path, coords, title) -> Path:
    X = np.asarray(P) * DEG
    fig, axes = plt.subplots(1, len(coords), figsize=(3.2 * len(coords), 3.3))
    for ax, j in zip(axes, coords):
        ax.scatter(X[~safe, 0], X[~safe, j], s=2, c="tab:red", alpha=0.4, label="unsafe", rasterized=True)
        ax.scatter(X[safe, 0], X[safe, j], s=2, c="tab:green", alpha=0.6, label="safe", rasterized=True)
        ax.set(xlabel=LABELS[0], ylabel=LABELS[j])
    axes[0].legend(markerscale=4, fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def write_safety_plots(P, safe, directory, label: str) -> list:
    """fig7.png (angles) and fig8.png (rates) in `directory`; `label` names policy and bounds."""
    return [safe_unsafe(P, safe, Path(directory) / f"{name}.png", coords, f"{name[:3].title()}. {name[3:]}: {label}")
            for name, coords in PANELS.items()]
