"""Fig. 9: expected steps before failure (log scale) against the mean slope (deg), one panel per
σ (deg), one curve per policy (eq. 15 on the mesh's chain, `analysis.questions.sweeps.curves`:
the fixed controllers, by their set's names on a mesh of a controller set, the simple switching
and the optimal policy), with full simulation points (mean from the nominal state, 95% interval)
where given (`analysis.truth.validation.check_points`)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .figures import _save  # noqa: E402

STYLE = {"controller 1": ("tab:blue", "-"), "controller 2": ("tab:red", "-"),
         "simple switching": ("tab:green", "--"), "optimal": ("black", ":")}
CAP = 1e9  # steps drawn at most (eq. 15 is inf where failure is unreachable from the nominal point)


def fig9(data: dict, path, points=()) -> Path:
    sigmas = data["sigmas"]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5), sharex=True)
    others = [n for n in data["steps"] if n not in STYLE]  # a controller set's names: the colour cycle
    style = {**STYLE, **{n: (f"C{4 + k}", "-") for k, n in enumerate(others)}}
    for ax, sg in zip(axes.ravel(), sigmas):
        for name, by_sigma in data["steps"].items():
            colour, ls = style[name]
            y = np.minimum(np.asarray(by_sigma[sg], float), CAP)
            ax.plot(data["mus"], y, ls, color=colour, label=name)
        for p in (p for p in points if p["sigma"] == sg):
            colour = style.get(p["policy"], ("gray", "-"))[0]
            lo, hi = p["sim_ci95"]
            ax.errorbar([p["mu"]], [p["sim_mean"]], yerr=[[p["sim_mean"] - lo], [hi - p["sim_mean"]]], fmt="o",
                        color=colour, mfc="white", capsize=3)
        ax.set(yscale="log", title=f"St. dev. of {sg:g} degree", xlabel="mean slope (deg)",
               ylabel="expected steps before failure")
        ax.grid(True, which="major", alpha=0.3)
    axes.ravel()[0].legend(fontsize=8, title="eq. 15; o = simulation", title_fontsize=8)
    fig.suptitle(f"Fig. 9 on this mesh (estimate noise σn = {data['sigma_n']:g} deg; capped at {CAP:.0e})")
    fig.tight_layout()
    return _save(fig, path)
