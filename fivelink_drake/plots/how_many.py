""""How many controllers are needed": the mean life against the number K of controllers a policy
may choose from (`analysis.truth.how_many`), one curve per terrain N(µ, σ) (deg). Left: the
chain's exact mean life from the nominal state (log scale; infinite drawn at the cap). Right: the
mean life counted up to the horizon H, chain (line) against full simulation (points, 95%)."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .figures import _save  # noqa: E402

CAP = 1e12  # steps drawn at most (the chain's life is infinite where failure is unreachable)


def how_many(rows, path) -> Path:
    key = lambda r: (r["mu"], r["sigma"], r.get("stretch", 0), (r.get("gaps") or {}).get("width", 0))  # noqa: E731
    terrains = sorted({key(r) for r in rows}, key=lambda t: (t[3], t[2], t[1], t[0]))
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 5.2))
    handles = []
    for i, (mu, sigma, stretch, gap) in enumerate(terrains):
        mine = sorted((r for r in rows if key(r) == (mu, sigma, stretch, gap)), key=lambda r: r["K"])
        k = [r["K"] for r in mine]
        colour = f"C{i % 10}"
        label = (f"±{abs(mu):g} every {stretch} steps, σ {sigma:g}" if stretch else f"N({mu:g}, {sigma:g})"
                 + (f", gaps {gap:g} m" if gap else ""))
        if not stretch:  # the periodic chain has no exact life: within the horizon only (right)
            left.plot(k, [min(r["chain_exact"], CAP) if math.isfinite(r["chain_exact"]) else CAP for r in mine], "o-",
                      color=colour, label=label)
        handles += right.plot(k, [r["chain_within"] for r in mine], "o-", color=colour, mfc="none", ms=0, label=label)
        mid = [r["sim_within"] for r in mine]
        err = [[m - r["sim_within_ci95"][0] for m, r in zip(mid, mine)],
               [r["sim_within_ci95"][1] - m for m, r in zip(mid, mine)]]
        right.errorbar(k, mid, yerr=err, fmt="o", color=colour, mfc="white", capsize=3)
    ks = sorted({r["K"] for r in rows})
    left.set(yscale="log", xscale="log", xticks=ks, xticklabels=[str(k) for k in ks], xlabel="controllers K",
             ylabel="mean steps before failure (chain)", title=f"chain, from nominal (∞ drawn at {CAP:.0e})")
    right.set(yscale="log", xscale="log", xticks=ks, xticklabels=[str(k) for k in ks], xlabel="controllers K",
              ylabel=f"mean steps within H = {rows[0]['horizon']}",
              title="within the horizon: chain (line) vs simulation (o, 95%)")
    for ax in (left, right):
        ax.minorticks_off()
        ax.grid(True, which="major", alpha=0.3)
    # one legend for both panels, below them: inside an axes it covered a curve
    fig.legend(handles=handles, loc="lower center", ncol=min(4, len(handles)), fontsize=8, title="terrain (deg)",
               title_fontsize=8, frameon=False)
    fig.suptitle("How many controllers: K = 1 best fixed, K ≥ 2 the optimal (on gaps: footstep) policy among the first K")
    fig.tight_layout(rect=(0, 0.06 + 0.035 * math.ceil(len(handles) / 4), 1, 1))
    return _save(fig, path)
