"""How many controllers are needed: the optimal policy's life against the number K of
controllers it may choose from, each point checked by full simulation (issue 22; the question of
the paper's authors' follow-up, not in the paper).

On one mesh of a controller set of K_max controllers whose files nest (the shipped
``family8`` ⊇ ``family4`` ⊇ ``paper``: the first K controllers of each are the next smaller
set), the policy for K is

* K = 1: the best fixed controller for the terrain (the largest exact mean life from its own
  nominal point; ties, e.g. two that never fail on the chain, to the lower id);
* K >= 2: the optimal policy (`policies.optimal_policy`, policy iteration on the mesh's chain,
  the noisy one-step slope estimate e = s + N(0, σn)) choosing among controllers 1..K only.

Choosing among a subset on the larger mesh keeps one discretization for every K, so the
differences between Ks are not differences between meshes.

Each (terrain, K) is answered twice, like with like (the mesh's slope columns, eq. 14, and its
failure set): the chain's exact mean life from the nominal point, m = (I − Q)⁻¹ 1, and its mean
life counted up to a horizon H with the chance of failing within H (`Question.steps_within`);
simulation (`montecarlo.mesh_lives`, as `run_question` simulates on a mesh; the same policy object: for the optimal one, the
nearest mesh point of the true state) of ``lives`` lives each stopped at H — no censoring
estimator: the sample mean of the capped lengths and the fraction that fell, with 95%
intervals. Lives of millions of steps cannot be simulated here; within H chain and simulation
answer the same question.
"""
from __future__ import annotations

import math

import numpy as np

from ...errors import UserError
from ..chain.lives import Z95
from ..questions.alternating import alternating_within, mixture_prior
from .montecarlo import mesh_lives

ALTERNATING = (4.0, 2.0, 50)  # (µ, σ, stretch): 50 steps ~ N(+4, 2), 50 ~ N(-4, 2), ... (`questions.alternating`)
TERRAINS = ((0.0, 2.0), (0.0, 3.0), (4.0, 2.0), (-4.0, 2.0), ALTERNATING)  # (µ, σ[, stretch]) deg: the five
SIZES = (1, 2, 4, 8)


def policy_for(mesh, k: int, mu: float, sigma: float, sigma_n: float | None = None, stretch: int = 0,
               horizon: int = 1000):
    """(policy, ids) of size `k` on `mesh` for slopes ~ N(µ, σ) (module docstring): a
    controller id for k = 1, else the mesh's optimal policy among its first k controllers. On an
    alternating terrain (``stretch`` > 0): for k = 1 the controller of the largest chain mean
    within `horizon` on that terrain, else the optimal policy for the mixture of its two halves
    (`questions.alternating.mixture_prior`)."""
    ids = sorted(mesh.controllers)
    if not 1 <= k <= len(ids):
        raise UserError(f"K = {k}: the mesh has {len(ids)} controllers")
    if k == 1:
        lives = {c: _fixed_life(mesh, c, mu, sigma, stretch, horizon) for c in ids}
        best = max(ids, key=lambda c: (lives[c], -c))
        return best, (best,)
    among = None if k == len(ids) else ids[:k]
    if stretch:
        from ..questions.policies import SIGMA_N, optimal_policy
        policy = optimal_policy(mesh, mu, sigma, SIGMA_N if sigma_n is None else sigma_n, starts=mesh.nominal_points(),
                                among=ids[:k], prior=mixture_prior(mesh, mu, sigma))
        policy.name = f"optimal for the mixture (sigma_n {policy.sigma_n:g}, among {', '.join(map(str, ids[:k]))})"
        return policy, tuple(ids[:k])
    return mesh.policy("optimal", mu, sigma, sigma_n, among=among), tuple(ids[:k])


def _fixed_life(mesh, c, mu, sigma, stretch, horizon) -> float:
    if stretch:
        return alternating_within(mesh, c, mu, sigma, stretch, horizon)[0]
    return mesh.answer(c, mu, sigma)


def simulate_within(mesh, controller, mu: float, sigma: float, lives: int, horizon: int, seed: int = 0,
                    progress=False, stretch: int = 0) -> dict:
    """Full simulation of `lives` lives from the question's nominal state on the mesh's slope
    columns and failure set (alternating with ``stretch`` > 0), each stopped at `horizon` steps:
    the mean capped length and the fraction failed within the horizon, each with its 95%
    interval (normal approximation; Wilson's for the fraction)."""
    table = mesh_lives(mesh, controller, mu, sigma, lives, horizon, seed, progress, stretch)
    L = np.minimum(table.lengths, horizon).astype(float)
    hw = Z95 * float(np.std(L, ddof=1)) / math.sqrt(len(L)) if len(L) > 1 else math.inf
    fails = table.failures
    return {"sim_within": float(L.mean()), "sim_within_ci95": [float(L.mean() - hw), float(L.mean() + hw)],
            "sim_fail": fails / len(L), "sim_fail_ci95": list(wilson(fails, len(L))), "lives": int(len(L)),
            "sim_steps": int(table.steps), "causes": dict(table.causes), "sim_wall_s": table.wall_s}


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson's 95% interval of a proportion k / n."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def study(mesh, terrains=TERRAINS, sizes=SIZES, lives: int = 200, horizon: int = 1000, seed: int = 0,
          sigma_n: float | None = None, progress=False, log=None) -> list:
    """One row per (terrain, K) with K <= the mesh's controllers (module docstring)."""
    rows = []
    for terrain in terrains:
        mu, sigma, stretch = (tuple(terrain) + (0,))[:3]
        for k in [k for k in sizes if k <= len(mesh.controllers)]:
            policy, ids = policy_for(mesh, k, mu, sigma, sigma_n, stretch, horizon)
            if stretch:  # no exact life on the periodic chain: within the horizon only
                chain = (math.nan, *alternating_within(mesh, policy, mu, sigma, stretch, horizon), math.nan)
            else:
                chain = _chain(mesh, policy, mu, sigma, horizon)
            name = str(policy) if k > 1 else f"fixed {mesh.controller_name(policy)}"
            rows.append(_row(mesh, policy, name, ids, mu, sigma, chain, lives, horizon, seed, progress, stretch))
            if log:
                log(rows[-1])
    return rows


def gap_study(mesh, widths, lo: float, hi: float, sigma_g: float, mu: float = 0.0, sigma: float = 2.0,
              sizes=SIZES, lives: int = 200, horizon: int = 1000, seed: int = 0, log=None) -> list:
    """The footstep task (`questions.footstep`): one row per (gap width, K), the gap's near edge
    U(lo, hi) m ahead, seen with noise σg, on slopes ~ N(µ, σ): K = 1 the fixed controller of the
    largest chain mean within the horizon under the gaps, K >= 2 `Footstep` among the first K;
    chain against simulation within `horizon`, like the i.i.d. rows."""
    from ..questions.footstep import Footstep, GapTask
    ids, rows = sorted(mesh.controllers), []
    for w in widths:
        task = GapTask(float(w), lo, hi, sigma_g)
        for k in [k for k in sizes if k <= len(ids)]:
            if k == 1:
                fixed = [Footstep(mesh, task, mu, sigma, [c]) for c in ids]
                within = [mesh.answer(f, mu, sigma, lambda q: q.steps_within(horizon)[0]) for f in fixed]
                policy = fixed[int(np.argmax(within))]
            else:
                policy = Footstep(mesh, task, mu, sigma, ids[:k])
            rows.append(_row(mesh, policy, policy.name, policy.ids, mu, sigma, _chain(mesh, policy, mu, sigma, horizon),
                             lives, horizon, seed, gaps=task.summary()))
            if log:
                log(rows[-1])
    return rows


def _chain(mesh, policy, mu, sigma, horizon) -> tuple:
    """(exact mean life, E[min(L, H)], P(L ≤ H)) from the nominal point and the share of a long
    life's steps that are frontier transitions (`Question.frontier_share`: above a fifth the
    chain's number is not to be trusted), the matrices released."""
    return mesh.answer(policy, mu, sigma, lambda q: (q.steps_exact_nominal, *q.steps_within(horizon), q.frontier_share))


def _row(mesh, policy, name, ids, mu, sigma, chain, lives, horizon, seed, progress=False, stretch=0, **extra) -> dict:
    """A study row: the chain's (exact, within, fail, frontier share) beside the simulation of the
    same policy."""
    exact, within, fail, share = chain
    row = {"mu": mu, "sigma": sigma, "stretch": int(stretch), **extra, "K": len(ids),
           "among": [mesh.controller_name(c) for c in ids], "policy": name,
           "chain_exact": exact, "chain_within": within, "chain_fail": fail, "chain_frontier_share": share,
           "horizon": int(horizon),
           **simulate_within(mesh, policy, mu, sigma, lives, horizon, seed, progress, stretch)}
    row["err_within"] = (row["chain_within"] - row["sim_within"]) / row["sim_within"]
    return row


def rows_from_json(rows) -> list:
    """The study's rows as read back from its JSON, where every non-finite number was written as
    null: a missing exact life is ∞ (failure unreachable), except on the alternating terrain,
    which has none (NaN)."""
    out = []
    for r in rows:
        r = dict(r)
        if r.get("chain_exact") is None:
            r["chain_exact"] = math.nan if r.get("stretch") else math.inf
        out.append(r)
    return out


def markdown(rows) -> str:
    """The study's table: per terrain and K, the chain's exact life, then chain against simulation
    within the horizon."""
    out = ["| terrain | K | policy | chain: mean life | chain: mean within H | simulation: mean within H (95%) "
           "| chain: P(fall ≤ H) | simulation: P(fall ≤ H) (95%) | chain: frontier share |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lo, hi = r["sim_within_ci95"]
        flo, fhi = r["sim_fail_ci95"]
        out.append(f"| {terrain_name(r)} | {r['K']} | {_short(r)} | {_num(r['chain_exact'])} "
                   f"| {r['chain_within']:.4g} | {r['sim_within']:.4g} ({lo:.4g}…{hi:.4g}) | {r['chain_fail']:.3f} "
                   f"| {r['sim_fail']:.3f} ({flo:.3f}…{fhi:.3f}) | {_share(r.get('chain_frontier_share'))} |")
    return "\n".join(out) + f"\n\nH = {rows[0]['horizon']} steps; {rows[0]['lives']} simulated lives per row." if rows \
        else "\n".join(out)


def terrain_name(r) -> str:
    """N(µ, σ), or ±µ alternating every `stretch` steps."""
    if r.get("gaps"):
        g = r["gaps"]
        return (f"N({r['mu']:g}, {r['sigma']:g}), gaps {g['width']:g} m at {g['lo']:g}…{g['hi']:g} m "
                f"(σg {g['sigma_g']:g} m)")
    if r.get("stretch"):
        return f"N(±{abs(r['mu']):g}, {r['sigma']:g}), ±{abs(r['mu']):g} alternating every {r['stretch']} steps"
    return f"N({r['mu']:g}, {r['sigma']:g})"


def _short(r) -> str:
    if r.get("gaps"):
        return f"fixed {r['among'][0]}" if r["K"] == 1 else "footstep over " + ", ".join(r["among"])
    return r["policy"] if r["K"] == 1 else "optimal over " + ", ".join(r["among"])


def _share(v) -> str:
    """A frontier share in percent; – where there is none (the alternating terrain, older studies)."""
    return "–" if v is None or math.isnan(v) else f"{100 * v:.2g}%"


def _num(v) -> str:
    return "–" if math.isnan(v) else "∞" if not math.isfinite(v) else f"{v:.4g}"
