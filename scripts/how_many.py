"""How many controllers are needed (issue 22): on a mesh of a nested controller set, the mean
life for K = 1 (the best fixed controller), 2, 4, ... (the optimal policy among the first K) on
the four i.i.d. terrains and an alternating one (±4° every 50 steps), chain against full simulation within a horizon
(`fivelink_drake.analysis.truth.how_many`).

    .venv/bin/python scripts/how_many.py out/mesh_family4.npz out/how_many [--lives 200] [--horizon 1000]

Writes DIR/how_many.json, DIR/how_many.md and DIR/how_many.png; prints each row as it is done.
"""
import argparse
import math
import json
import time
from pathlib import Path

from fivelink_drake.analysis.mesh.artifact import json_ready
from fivelink_drake.analysis.questions.mesh import Mesh
from fivelink_drake.analysis.truth.how_many import SIZES, TERRAINS, gap_study, markdown, study, terrain_name
from fivelink_drake.plots.how_many import how_many


def life(v):
    return "–" if math.isnan(v) else f"{v:.4g}"


def terrain(text):
    """MU,SIGMA (i.i.d.) or MU,SIGMA,STRETCH (alternating ±MU every STRETCH steps)."""
    parts = text.split(",")
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"a terrain is MU,SIGMA or MU,SIGMA,STRETCH (deg, deg, steps), got {text!r}")
    return (float(parts[0]), float(parts[1])) + ((int(parts[2]),) if len(parts) == 3 else ())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mesh")
    ap.add_argument("out")
    ap.add_argument("--lives", type=int, default=200, help="simulated lives per (terrain, K)")
    ap.add_argument("--horizon", type=int, default=1000, help="steps a simulated life is stopped at")
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="the Ks (those above the mesh's are skipped)")
    ap.add_argument("--terrains", type=terrain, nargs="+", default=list(TERRAINS), metavar="MU,SIGMA[,STRETCH]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--gap-widths", type=float, nargs="*", default=[], metavar="W",
                    help="also the footstep task's rows, one per gap width (m) and K")
    ap.add_argument("--gap-range", type=float, nargs=2, default=[0.3, 0.9], metavar=("LO", "HI"),
                    help="the gap's near edge ahead of the stance foot, uniform in LO..HI m")
    ap.add_argument("--sigma-g", type=float, default=0.02, help="std of the gap's one-step estimate (m)")
    ap.add_argument("--gap-terrain", type=terrain, default=(0.0, 2.0), metavar="MU,SIGMA",
                    help="the slopes of the footstep task (deg)")
    args = ap.parse_args()
    mesh = Mesh.load(args.mesh)
    t0 = time.perf_counter()

    def log(r):
        print(f"{terrain_name(r)} K={r['K']} {r['policy']}: chain {life(r['chain_exact'])}, within "
              f"{r['horizon']}: chain {r['chain_within']:.4g} vs sim {r['sim_within']:.4g} "
              f"[{r['sim_within_ci95'][0]:.4g}, {r['sim_within_ci95'][1]:.4g}] ({100 * r['err_within']:+.1f}%), "
              f"P(fall) chain {r['chain_fail']:.3f} sim {r['sim_fail']:.3f}; {time.perf_counter() - t0:.0f} s",
              flush=True)

    rows = study(mesh, args.terrains, args.sizes, args.lives, args.horizon, args.seed, log=log)
    if args.gap_widths:
        rows += gap_study(mesh, args.gap_widths, *args.gap_range, args.sigma_g, *args.gap_terrain[:2], args.sizes,
                          args.lives, args.horizon, args.seed, log=log)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "how_many.json").write_text(json.dumps(json_ready({"mesh": str(args.mesh), "points": mesh.points,
                                                              "controllers": [mesh.controller_name(c) for c in mesh.controllers],
                                                              "rows": rows, "wall_s": time.perf_counter() - t0}), indent=1))
    (out / "how_many.md").write_text(markdown(rows) + "\n")
    how_many(rows, out / "how_many.png")
    print(f"wrote {out}/how_many.json, .md, .png in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
