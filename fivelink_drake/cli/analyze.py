"""``fivelink analyze``: a question answered on a mesh's Markov chain (eqs. 14-15)."""
from __future__ import annotations

import math
import sys

import numpy as np

from .args import finite
from .gaps import add_gap_options
from .meshes import add_mesh
from .options import (add_json, add_question, controller_name, examples, json_dump, load_mesh,
                      nonnegative_int, policy)



def add(sub):
    ana = sub.add_parser(
        "analyze", help="expected steps before failure from a mesh's Markov chain (eqs. 14-15)",
        description="Expected steps before failure on a mesh's Markov chain for a controller (or random\n"
                    "switching) on per-step slopes ~ N(mu, sigma): eq. 15, the exact solve from the nominal\n"
                    "state and from the quasi-stationary distribution, the residual life after a burn-in.\n"
                    "Check any answer against simulation with `fivelink montecarlo MESH`.",
        epilog=examples("fivelink analyze out/mesh.npz --controller 2 --mu 5 --sigma 1",
                         "fivelink analyze out/mesh.npz --controller random --mu 0 --sigma 3 --json",
                         "fivelink analyze out/mesh.npz --controller optimal --mu 4 --sigma 2 --sigma-n 1",
                         "fivelink analyze out/mesh_family4.npz --controller footstep --gaps 0.1,0.3,0.9 --sigma-g 0.02"))
    add_mesh(ana)
    add_question(ana)
    add_gap_options(ana)
    ana.add_argument("--burn-in", type=nonnegative_int, default=10,
                     help="K for the exact mean residual life after K steps (compare: montecarlo --burn-in)")
    add_json(ana)
    ana.set_defaults(func=run)


def run(args):
    mesh = load_mesh(args.mesh, args)
    chosen = policy(args, mesh)
    r = mesh.question(chosen, args.mu, args.sigma).answer(args.burn_in)
    name = controller_name(args, mesh)
    if not mesh.own_controllers:  # names only for a set other than the model's own
        r.update(controller_set=mesh.controller_set.summary(), **({"controller_name": name} if name else {}),
                 **set_use(chosen, mesh))
    for w in r["warnings"]:
        print(f"fivelink: warning: {w}", file=sys.stderr)
    if args.json:
        json_dump(r)
        return 0
    print(f"mesh {args.mesh}: {r['points']} points" + ("" if r["closed"] else
          " (frontier-closed)" if r["frontier_closed"] else " (NOT closed)")
          + f"; controller {name or r['controller']}, slopes ~ N({args.mu:g}, {args.sigma:g}) deg")
    if "policy_uses" in r:
        print(f"{r['controller'].split('(')[0]} policy over {', '.join(map(mesh.controller_name, mesh.controllers))}: "
              + r["policy_text"])
    print("slope columns (deg: probability): " + _shares(r, 1))
    if len({c[0] for c, p in zip(r["columns"], r["probabilities"]) if p > 1e-4}) > 1:  # a policy: its choice too
        print("controller of a step (probability): " + _shares(r, 0, lambda c: name_of(mesh, c)))
    print(f"lambda2 = {r['lambda2']:.6f}; eq. 15 expected steps 1/(1-lambda2) = {finite(r['steps_eq15'], '.4g', 'infinite')}")
    print(f"exact mean steps before failure: from the nominal state {finite(r['steps_exact_nominal'], '.4g', 'infinite')}, "
          f"from the quasi-stationary distribution {finite(r['steps_exact_qsd'], '.4g', 'infinite')} "
          f"(solved in {r['solve_s']:.2f} s)")
    residual = r["steps_residual"]
    print(f"exact mean residual life after {r['burn_in']} steps from the nominal state: "
          + (f"none: no life outlives the burn-in (the chain fails within {r['burn_in']} steps from the nominal state)"
             if math.isnan(residual) else finite(residual, ".4g", "infinite")))
    return 0


def _shares(r, axis, label=lambda v: f"{v:g}") -> str:
    """The columns' probabilities summed by slope (axis 1) or by controller (axis 0): a policy's
    (controller, slope) columns share a slope's probability between the controllers."""
    total = {}
    for column, p in zip(r["columns"], r["probabilities"]):
        total[column[axis]] = total.get(column[axis], 0.0) + p
    return ", ".join(f"{label(k)}: {p:.3g}" for k, p in sorted(total.items()) if p > 1e-4)


def name_of(mesh, controller) -> str:
    return mesh.controller_name(int(controller))


def set_use(chosen, mesh) -> dict:
    """What a switching policy over a controller set does, by the controllers' names:
    ``policy_uses`` {name: share} (simple: of the estimate bins; optimal: of the (point,
    estimate bin) entries) and ``policy_text`` (simple: the estimate ranges of each)."""
    names = mesh.controller_set.names
    if hasattr(chosen, "runs"):  # policies.BestFixed
        t = chosen.table
        text = ", ".join(f"{names[c - 1]} for estimates {lo:g}…{hi:g}" if lo != hi else f"{names[c - 1]} at {lo:g}"
                         for c, lo, hi in chosen.runs()) + " deg"
        return {"policy_uses": {names[c - 1]: float(np.mean(t == c)) for c in np.unique(t)}, "policy_text": text}
    if hasattr(chosen, "table") and np.ndim(chosen.table) == 2:  # policies.Optimal
        t = chosen.table
        uses = {names[c - 1]: float(np.mean(t == c)) for c in np.unique(t)}
        return {"policy_uses": uses, "policy_text": ", ".join(f"{n} {100 * v:.0f}%" for n, v in uses.items())
                + " of the (point, estimate) entries"}
    return {}
