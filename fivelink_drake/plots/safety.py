"""Figs. 5–8 of the mesh's pre-impact states, one panel per coordinate.

Figs. 7–8: the mesh's pre-impact states split into safe and unsafe for bounded slopes
(`analysis.questions.safety`), angles (Fig. 7: q2..q5, deg) and rates (Fig. 8: q̇1, q̇2, q̇3, q̇5, deg/s)
against q1 (deg), and q̇4 (deg/s) against q1 in both (the paper's axes are q1 and q̇4: a large
swing-tip rate q̇4 foretells a fall). Figs. 5–6 (`write_pair_plots`, in `fivelink report`): the
same panels with every point coloured by its previous → current controller pair: the
controller of the step that ended in the point (current) and of the step before it (previous),
from the transition that created the point (`controller_pairs`); grey where unknown."""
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


def scatter_panels(P, groups, path, coords, title) -> Path:
    """One panel per coordinate j of `coords` against q1 (deg, deg/s); `groups` is a list of
    (label, mask, colour) drawn in order."""
    X = np.asarray(P) * DEG
    fig, axes = plt.subplots(1, len(coords), figsize=(3.2 * len(coords), 3.3))
    for ax, j in zip(axes, coords):
        for label, mask, colour in groups:
            ax.scatter(X[mask, 0], X[mask, j], s=2, c=colour, alpha=0.5, label=label, rasterized=True)
        ax.set(xlabel=LABELS[0], ylabel=LABELS[j])
    # the first panel's legend, below the panels, covering no point (loc="best" hid some, and its
    # search of 10^5 points took ~2 s a figure)
    axes[0].legend(loc="lower center", bbox_to_anchor=(0.5, 0.0), bbox_transform=fig.transFigure, ncol=len(groups),
                   markerscale=4, fontsize=8).set_in_layout(False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    return _save(fig, path)


def write_safety_plots(P, safe, directory, label: str) -> list:
    """fig7.png (angles) and fig8.png (rates) in `directory`; `label` names policy and bounds."""
    groups = [("unsafe", ~safe, "tab:red"), ("safe", safe, "tab:green")]
    return [scatter_panels(P, groups, Path(directory) / f"{name}.png", coords, f"Fig. {name[3:]}: {label}")
            for name, coords in PANELS.items()]


PAIR_COLOURS = {(1, 1): "tab:blue", (1, 2): "tab:orange", (2, 1): "tab:green", (2, 2): "tab:red"}
EXTRA_COLOURS = ("tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
UNKNOWN_COLOUR = "0.7"


def controller_pairs(mesh: dict) -> np.ndarray:
    """(n, 2) int (previous, current) controller of each mesh point, from the transition that
    created it (artifact arrays ``origin_parent``, ``origin_column``, ``columns``).

    current: the controller of the step that ended in the point — the point was admitted as the
    next pre-impact state of its parent ``origin_parent[i]`` under column ``origin_column[i]``
    = (controller, slope), so current = ``columns[origin_column[i], 0]``. previous: the
    controller of the step that ended in the parent, i.e. the parent's current controller (the
    step before). -1 where there is no such step: both for the seeds (origin -1) and previous for
    the points created from a seed. Only the creating transition counts: other transitions that
    end near the point (mapped to it by eq. 13) do not change its pair.
    """
    cols = np.asarray(mesh["columns"])
    parent, col = np.asarray(mesh["origin_parent"]), np.asarray(mesh["origin_column"])
    cur = np.where(col >= 0, cols[np.maximum(col, 0), 0], -1).astype(int)
    prev = np.where(parent >= 0, cur[np.maximum(parent, 0)], -1)
    return np.stack([prev, cur], axis=1)


def pair_groups(pairs) -> list:
    """Scatter groups (label, mask, colour) of Figs. 5–6: grey for the points whose pair is
    unknown (seeds and their children), one colour per (previous → current) pair (`PAIR_COLOURS`,
    other pairs in `EXTRA_COLOURS`), each label with its count; largest group first, so that the
    smaller ones are drawn on top."""
    pairs = np.asarray(pairs)
    unknown = np.any(pairs < 0, axis=1)
    known = sorted({(int(a), int(b)) for a, b in pairs[~unknown]})
    groups = [(f"seed or child of a seed ({int(unknown.sum())})", unknown, UNKNOWN_COLOUR)] if unknown.any() else []
    for k, (a, b) in enumerate(known):
        mask = (pairs[:, 0] == a) & (pairs[:, 1] == b) & ~unknown
        colour = PAIR_COLOURS.get((a, b), EXTRA_COLOURS[k % len(EXTRA_COLOURS)])
        groups.append((f"{a} → {b} ({int(mask.sum())})", mask, colour))
    return sorted(groups, key=lambda g: -int(g[1].sum()))


def write_pair_plots(mesh: dict, directory) -> list:
    """Figs. 5–6 (fig5.png angles, fig6.png rates; the panels of Figs. 7–8): every mesh point,
    coloured by its (previous → current) controller pair (`controller_pairs`): the controller
    of the step before the one that ended in the point → the controller of that step."""
    groups = pair_groups(controller_pairs(mesh))
    return [scatter_panels(mesh["P"], groups, Path(directory) / f"fig{k}.png", coords,
                           f"Fig. {k}: mesh points by the controllers of the two steps that led to them "
                           "(previous → current)")
            for k, coords in ((5, PANELS["fig7"]), (6, PANELS["fig8"]))]
