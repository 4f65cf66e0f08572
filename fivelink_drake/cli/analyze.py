"""``fivelink analyze``: a question answered on a mesh's Markov chain (eqs. 14-15)."""
from __future__ import annotations

import math
import sys

from .args import finite
from .options import add_json, add_mesh, add_question, examples, json_dump, load_mesh, nonnegative_int, policy



def add(sub):
    ana = sub.add_parser(
        "analyze", help="expected steps before failure from a mesh's Markov chain (eqs. 14-15)",
        description="Expected steps before failure on a mesh's Markov chain for a controller (or random\n"
                    "switching) on per-step slopes ~ N(mu, sigma): eq. 15, the exact solve from the nominal\n"
                    "state and from the quasi-stationary distribution, the residual life after a burn-in.\n"
                    "Check any answer against simulation with `fivelink montecarlo --discrete MESH`.",
        epilog=examples("fivelink analyze out/mesh.npz --controller 2 --mu 5 --sigma 1",
                         "fivelink analyze out/mesh.npz --controller random --mu 0 --sigma 3 --json",
                         "fivelink analyze out/mesh.npz --controller optimal --mu 4 --sigma 2 --sigma-n 1"))
    add_mesh(ana)
    add_question(ana)
    ana.add_argument("--burn-in", type=nonnegative_int, default=10,
                     help="K for the exact mean residual life after K steps (compare: montecarlo --burn-in)")
    add_json(ana)
    ana.set_defaults(func=run)


def run(args):
    mesh = load_mesh(args.mesh, args)
    r = mesh.question(policy(args, mesh), args.mu, args.sigma).answer(args.burn_in)
    for w in r["warnings"]:
        print(f"fivelink: warning: {w}", file=sys.stderr)
    if args.json:
        json_dump(r)
        return 0
    print(f"mesh {args.mesh}: {r['points']} points" + ("" if r["closed"] else
          " (frontier-closed)" if r["frontier_closed"] else " (NOT closed)")
          + f"; controller {r['controller']}, slopes ~ N({args.mu:g}, {args.sigma:g}) deg")
    print("slope columns (deg: probability): " + ", ".join(
        f"{c[1]:g}: {p:.3g}" for c, p in zip(r["columns"], r["probabilities"]) if p > 1e-4 and c[0] == r["columns"][0][0]))
    print(f"lambda2 = {r['lambda2']:.6f}; eq. 15 expected steps 1/(1-lambda2) = {finite(r['steps_eq15'], '.4g', 'infinite')}")
    print(f"exact mean steps before failure: from the nominal state {finite(r['steps_exact_nominal'], '.4g', 'infinite')}, "
          f"from the quasi-stationary distribution {finite(r['steps_exact_qsd'], '.4g', 'infinite')} "
          f"(solved in {r['solve_s']:.2f} s)")
    residual = r["steps_residual"]
    print(f"exact mean residual life after {r['burn_in']} steps from the nominal state: "
          + (f"none: no life outlives the burn-in (the chain fails within {r['burn_in']} steps from the nominal state)"
             if math.isnan(residual) else finite(residual, ".4g", "infinite")))
    return 0
