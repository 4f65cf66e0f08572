"""Fig. 9 on a mesh: eq. 15 curves for controller 1, controller 2 (on a mesh of a controller set:
each of its controllers), the simple switching and the optimal policy, with full-simulation
points (like with like: the mesh's model, slope columns and failure set, from the nominal state)
at a few (µ, σ).

    .venv/bin/python scripts/fig9.py out/mesh.npz out/fig9 [--mu-step 2] [--budget 3000]
        [--questions=4:2,4:3,6:1]

Writes DIR/fig9.png and DIR/fig9.json (curves, simulation points beside the chain's exact mean
from the nominal state, wall times).
"""
import argparse
import json
import time
from pathlib import Path

import numpy as np

from fivelink_drake.analysis.questions.mesh import Mesh
from fivelink_drake.analysis.questions.sweeps import SIGMAS, curves, names
from fivelink_drake.analysis.truth.validation import check_points
from fivelink_drake.plots.fig9 import fig9

QUESTIONS = "4:2,4:3,6:1"  # moderate lives on the default mesh: thousands of steps suffice


def questions(text: str) -> list:
    """[(µ, σ)] of "MU:SIGMA,..." (deg); σ must be one of Fig. 9's panels."""
    try:
        out = [(float(m), float(s)) for m, s in (item.split(":") for item in text.split(","))]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--questions {text!r}: give MU:SIGMA[,...], e.g. 4:2,6:1") from None
    bad = [s for _, s in out if s not in SIGMAS]
    if bad:
        raise argparse.ArgumentTypeError(f"--questions: sigma {bad[0]:g} is not one of Fig. 9's panels "
                                         f"{', '.join(f'{s:g}' for s in SIGMAS)}")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mesh")
    ap.add_argument("out")
    ap.add_argument("--mu-step", type=float, default=2.0, help="deg between mean slopes")
    ap.add_argument("--budget", type=int, default=3000, help="simulated steps per point")
    ap.add_argument("--questions", type=questions, default=questions(QUESTIONS),
                    help="MU:SIGMA,... (deg) of the simulation points, e.g. Table V's -4:1.5,0:3,4:2,5:1")
    args = ap.parse_args()
    mesh = Mesh.load(args.mesh)
    mus = tuple(float(m) for m in np.arange(-10, 10 + 1e-9, args.mu_step))
    data = curves(mesh, mus, progress=lambda text: print(text, flush=True))
    print(f"curves in {data['wall_s']:.1f} s", flush=True)
    out = Path(args.out)
    fig9(data, out / "fig9.png")
    t0 = time.perf_counter()
    asked = [(n, mu, sg) for mu, sg in args.questions for n in names(mesh=mesh)]
    points = check_points(mesh, asked, data["policies"], args.budget)
    for p in points:
        print(f"{p['policy']:>17} mu {p['mu']:g} sigma {p['sigma']:g}: chain {p['chain_exact_nominal']:.4g} "
              f"(eq15 {p['chain_eq15']:.4g}), sim {p['sim_mean']:.4g} [{p['sim_ci95'][0]:.4g}, {p['sim_ci95'][1]:.4g}] "
              f"({p['lives']} lives), err {100 * p['err']:+.1f}%", flush=True)
    fig9(data, out / "fig9.png", points)
    clean = {k: v for k, v in data.items() if k != "policies"}
    clean["steps"] = {n: {str(s): v for s, v in d.items()} for n, d in data["steps"].items()}
    clean["mesh"] = {"path": args.mesh, "points": mesh.points, "model": (mesh.meta.get("model") or {}).get("name"),
                     "controller_set": None if mesh.own_controllers else mesh.controller_set.name}
    clean.update(points=points, sim_wall_s=time.perf_counter() - t0)
    text = json.dumps(clean, default=float, indent=1).replace("Infinity", "null").replace("NaN", "null")
    (out / "fig9.json").write_text(text)
    print(f"wrote {out / 'fig9.png'}, {out / 'fig9.json'}")


if __name__ == "__main__":
    main()
