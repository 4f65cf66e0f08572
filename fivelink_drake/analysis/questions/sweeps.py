"""Expected steps before failure against the mean slope, per σ and policy (Fig. 9's data).

For each σ (deg) and mean slope µ (deg), eq. 15's 1/(1 - λ2) on the chain reachable from the
nominal point (`Question.steps_eq15`, the paper's quantity) for controller 1, controller 2, the
simple switching (`policies.SimpleSwitching`) and the optimal policy (`policies.optimal_policy`,
computed per (µ, σ), warm-started from the previous µ). On a mesh of a controller set
(`control.sets`, e.g. the designed set) the fixed curves are the set's controllers by name and
the simple switching is the mesh's own over K (`policies.BestFixed`, chosen per σ). Their check by full simulation is
`truth.validation.check_points`; the figure is `plots.fig9`.
"""
from __future__ import annotations

import time

from .policies import SIGMA_N, Fixed, SimpleSwitching, optimal_policy

SIGMAS = (1.0, 1.5, 2.0, 3.0)
MUS = tuple(float(m) for m in range(-10, 11))
NAMES = ("controller 1", "controller 2", "simple switching", "optimal")


def fixed_names(mesh=None) -> list:
    """The fixed controllers' curves: "controller 1", "controller 2" on a mesh of the model's own
    pair, the set's controller names on a mesh of a controller set."""
    if getattr(mesh, "own_controllers", True):
        return ["controller 1", "controller 2"]
    return list(mesh.controller_set.names)


def fixed_policies(sigma_n: float = SIGMA_N, mesh=None, sigma: float = 1.0) -> dict:
    """{curve name: policy} of the fixed controllers and the simple switching (module docstring);
    over a controller set the simple switching depends on σ (`Mesh.policy("simple")`)."""
    if getattr(mesh, "own_controllers", True):
        return {"controller 1": Fixed(1), "controller 2": Fixed(2), "simple switching": SimpleSwitching(sigma_n)}
    cset = mesh.controller_set
    out = {name: Fixed(cset.id_of(name)) for name in cset.names}
    out["simple switching"] = mesh.policy("simple", 0.0, sigma, sigma_n)
    return out


def curves(mesh, mus=MUS, sigmas=SIGMAS, sigma_n: float = SIGMA_N, optimal: bool = True, progress=None) -> dict:
    """{"mus", "sigmas", "steps": {name: {σ: [eq. 15 per µ]}}, "policies", "wall_s"} on a
    `mesh.Mesh`; "policies" holds the policy objects by name and, with `optimal`, the optimal
    ones by (µ, σ), so that a check of a point asks the mesh the same `Question`. ``progress``:
    called with a line of text before each σ."""
    t0 = time.perf_counter()
    steps, kept = {}, {}
    for k, sg in enumerate(sigmas):
        if progress:
            progress(f"Fig. 9: σ = {sg:g} deg ({k + 1} of {len(sigmas)}; {len(mus)} mean slopes, "
                     f"{len(names(optimal, mesh))} policies)")
        one, best = sigma_curves(mesh, mus, sg, sigma_n, optimal)
        for name, values in one.items():
            steps.setdefault(name, {})[sg] = values
        kept.update(best)
    return {"mus": list(mus), "sigmas": list(sigmas), "sigma_n": sigma_n, "steps": steps, "policies": kept,
            "wall_s": time.perf_counter() - t0}


def names(optimal: bool = True, mesh=None) -> list:
    """The curves of `curves` on `mesh`, in order: the fixed controllers, the simple switching
    and (with `optimal`) the optimal policy."""
    return [*fixed_names(mesh), "simple switching"] + (["optimal"] if optimal else [])


def sigma_curves(mesh, mus, sigma: float, sigma_n: float = SIGMA_N, optimal: bool = True) -> tuple[dict, dict]:
    """One σ of `curves`: ({name: [eq. 15 per µ]}, the policies asked: {name: fixed policy,
    (name, σ): the same, (µ, σ): optimal policy}, so that a check of a point reads the same
    `Question` (the simple switching over a set is σ's own) and its answers
    are not computed again); the optimal policy of each µ is warm-started from the previous µ's,
    so a σ is one sequential computation (and the σs are independent of each other: `curves` or
    a pool of processes gives the same numbers)."""
    kept, table, starts = fixed_policies(sigma_n, mesh, sigma), None, mesh.nominal_points()
    steps = {name: [_eq15(mesh, pol, mu, sigma) for mu in mus] for name, pol in kept.items()}
    kept.update({(name, sigma): pol for name, pol in list(kept.items())})
    if optimal:
        steps["optimal"] = []
        for mu in mus:
            best = optimal_policy(mesh, mu, sigma, sigma_n, table=table, starts=starts)
            table, kept[(mu, sigma)] = best.table, best
            steps["optimal"].append(_eq15(mesh, best, mu, sigma))
    return steps, kept


def _eq15(mesh, policy, mu, sigma) -> float:
    """Eq. 15 of one question, its matrices released (`Mesh.answer`)."""
    return mesh.answer(policy, mu, sigma, "steps_eq15")
