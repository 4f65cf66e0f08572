"""Fig. 9 on a mesh: eq. 15 curves for controller 1, controller 2, the simple switching and the
optimal policy, with full-simulation points (like with like: the mesh's slope columns and
failure set, from the nominal state) at a few (µ, σ).

    .venv/bin/python scripts/fig9.py out/mesh.npz out/fig9 [--mu-step 2] [--budget 3000]

Writes DIR/fig9.png and DIR/fig9.json (curves, simulation points beside the chain's exact mean
from the nominal state, wall times).
"""
import argparse
import json
import time
from pathlib import Path

import numpy as np

from fivelink_drake.analysis.questions.mesh import Mesh
from fivelink_drake.analysis.questions.sweeps import NAMES, curves
from fivelink_drake.analysis.truth.validation import check_points
from fivelink_drake.plots.fig9 import fig9

QUESTIONS = ((4.0, 2.0), (4.0, 3.0), (6.0, 1.0))  # moderate lives: thousands of steps suffice


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mesh")
    ap.add_argument("out")
    ap.add_argument("--mu-step", type=float, default=2.0, help="deg between mean slopes")
    ap.add_argument("--budget", type=int, default=3000, help="simulated steps per point")
    args = ap.parse_args()
    mesh = Mesh.load(args.mesh)
    mus = tuple(float(m) for m in np.arange(-10, 10 + 1e-9, args.mu_step))
    data = curves(mesh, mus)
    print(f"curves in {data['wall_s']:.1f} s", flush=True)
    out = Path(args.out)
    fig9(data, out / "fig9.png")
    t0 = time.perf_counter()
    points = check_points(mesh, [(n, mu, sg) for mu, sg in QUESTIONS for n in NAMES], data["policies"], args.budget)
    for p in points:
        print(f"{p['policy']:>17} mu {p['mu']:g} sigma {p['sigma']:g}: chain {p['chain_exact_nominal']:.4g} "
              f"(eq15 {p['chain_eq15']:.4g}), sim {p['sim_mean']:.4g} [{p['sim_ci95'][0]:.4g}, {p['sim_ci95'][1]:.4g}] "
              f"({p['lives']} lives), err {100 * p['err']:+.1f}%", flush=True)
    fig9(data, out / "fig9.png", points)
    clean = {k: v for k, v in data.items() if k != "policies"}
    clean["steps"] = {n: {str(s): v for s, v in d.items()} for n, d in data["steps"].items()}
    clean.update(points=points, sim_wall_s=time.perf_counter() - t0)
    text = json.dumps(clean, default=float, indent=1).replace("Infinity", "null").replace("NaN", "null")
    (out / "fig9.json").write_text(text)
    print(f"wrote {out / 'fig9.png'}, {out / 'fig9.json'}")


if __name__ == "__main__":
    main()
