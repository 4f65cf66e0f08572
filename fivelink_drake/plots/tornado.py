"""Tornado plot of `fivelink sensitivity --all`: one bar per parameter, its elasticity of the
mean life d ln N / d ln p (`analysis.truth.sensitivity`) with the paired-bootstrap 95% interval,
sorted by |elasticity|; parameters whose variants could not walk are listed in the title."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .figures import _save  # noqa: E402


def tornado(result: dict, path) -> Path:
    q = result["question"]
    rows = [(n, e["elasticity"], e["elasticity_ci95"]) for n, e in result["parameters"].items()
            if e.get("elasticity") is not None]
    failed = [n for n, e in result["parameters"].items() if e.get("elasticity") is None]
    rows.sort(key=lambda r: abs(r[1]))
    fig, ax = plt.subplots(figsize=(7.5, 0.32 * max(len(rows), 4) + 1.6))
    y = np.arange(len(rows))
    e = np.array([r[1] for r in rows])
    lo = np.array([r[2][0] for r in rows]) if rows else np.zeros(0)
    hi = np.array([r[2][1] for r in rows]) if rows else np.zeros(0)
    ax.barh(y, e, color=np.where(e >= 0, "tab:blue", "tab:red"), alpha=0.75)
    ax.errorbar(e, y, xerr=[e - lo, hi - e], fmt="none", ecolor="black", capsize=2, lw=0.8)
    ax.set_yticks(y, [r[0] for r in rows])
    ax.axvline(0, color="black", lw=0.8)
    ax.set_xlabel("elasticity of the mean life, d ln N / d ln p (95% paired bootstrap)")
    title = (f"controller {q['controller']}, slopes ~ N({q['mu_deg']:g}, {q['sigma_deg']:g}) deg, "
             f"±{100 * q['rel']:g}%, {q['lives']} lives per variant; base mean {q['base'].get('mean', float('nan')):.4g}"
             f"\nmodel {q['model']['name']}")
    if failed:
        title += f"; no gait at one side: {', '.join(failed)}"
    ax.set_title(title, fontsize=9)
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)
