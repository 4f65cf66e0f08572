"""``fivelink safety``: safe sets of a mesh for bounded per-step slopes (Figs. 7-8), checked by
simulation with ``--simulate``."""
from __future__ import annotations

import numpy as np

from .args import CliError, blame, number, output_dir
from .meshes import add_mesh
from .options import add_json, examples, finite_float, json_dump, load_mesh, nonnegative_int, positive_int



def add(sub):
    saf = sub.add_parser(
        "safety", help="safe sets of a mesh for bounded per-step slopes (Figs. 7-8)",
        description="The mesh points from which no sequence of per-step slopes within [A, B] (and, for\n"
                    "'switching', no sequence of controllers) leads to failure on the mesh's map, for\n"
                    "controller 1, controller 2 and arbitrary switching; the widest bounds with a\n"
                    "non-empty safe set for each (paper: -7..4, -10..3, -5..3 deg). --simulate checks the\n"
                    "claims by full simulation (adversarial and random admissible slopes).",
        epilog=examples("fivelink safety out/mesh.npz",
                         "fivelink safety out/mesh.npz --bounds -5 3 --json",
                         "fivelink safety out/mesh.npz --simulate --lives 10 --steps 50"))
    add_mesh(saf)
    saf.add_argument("--bounds", nargs=2, type=finite_float, metavar=("A", "B"),
                     help="per-step slope bounds (deg, mesh slopes, A <= B) for the safe points; "
                          "default: each policy's widest bounds")
    saf.add_argument("--simulate", action="store_true",
                     help="check by full simulation: safe points walked adversarially and at random, "
                          "unsafe points walked 2 adversarial steps; exit status 1 if a safe point's life fell")
    saf.add_argument("--lives", type=positive_int, default=20, help="--simulate: start points per check")
    saf.add_argument("--steps", type=positive_int, default=80, help="--simulate: steps per life from safe points")
    saf.add_argument("--seed", type=nonnegative_int, default=0,
                     help="--simulate: seed of the sampled start points and of the random walks' slopes")
    saf.add_argument("--margin", type=number(0, 100, "metric units"), default=0.0,
                     help="model error allowed after every step: the adversary may also move the state to any point "
                          "within this distance (mesh metric; a cell's radius is 1) of the chain's successor; 0: the "
                          "paper's safe set")
    saf.add_argument("--plots", metavar="DIR",
                     help="write fig7.png (angles) and fig8.png (rates): safe and unsafe points for switching")
    add_json(saf, 'print one JSON object {"policies": {"1": {...}, "2": {...}, "switching": {...}}}')
    saf.set_defaults(func=run)


def run(args):
    from ..analysis.questions.safety import safety_report
    from ..analysis.truth.safety_check import check_policy
    if args.plots:
        output_dir("--plots", args.plots)
    if args.bounds and args.bounds[0] > args.bounds[1]:
        raise CliError(f"--bounds {args.bounds[0]:g} {args.bounds[1]:g}: the lower bound A is above the upper B; "
                       f"give A <= B, e.g. --bounds {args.bounds[1]:g} {args.bounds[0]:g}")
    mesh = load_mesh(args.mesh, args)
    with blame("--bounds", " ".join(f"{v:g}" for v in args.bounds or ())):
        report = safety_report(mesh, args.bounds, args.margin)
    written = _safety_plots(args.plots, mesh, report) if args.plots else []
    for key, r in report["policies"].items():
        if args.simulate and r["bounds"] is not None:
            r["simulation"] = check_policy(mesh, r["controllers"], r["bounds"], args.lives, args.steps, args.seed,
                                           args.margin)
    fell = any(sim["falls"] for r in report["policies"].values()
               for mode, sim in r.get("simulation", {}).items() if mode != "unsafe")
    if args.json:
        json_dump(report)
        return 1 if fell else 0
    print(f"mesh {args.mesh}: {report['points']} points")
    for key, r in report["policies"].items():
        print(_safety_line(key, r))
        for mode, sim in r.get("simulation", {}).items():
            print(_simulation_line(mode, sim, UNSAFE_STEPS if mode == "unsafe" else args.steps))
    for path in written:
        print(f"wrote {path}")
    if fell:
        print("a simulated life from a safe point fell (exit status 1): the mesh's safe set is an approximation")
    return 1 if fell else 0


UNSAFE_STEPS = 2  # analysis.questions.safety.check_policy walks the unsafe points this many adversarial steps


def _lives(n: int) -> str:
    return f"{n} life" if n == 1 else f"{n} lives"


def _simulation_line(mode, sim, per_life) -> str:
    """One --simulate check: how many lives of how many steps, and at which step they fell."""
    fell = "; ".join(f"at step {k}: {_lives(v)}" for k, v in sorted(sim["fell_at_step"].items()))
    return (f"    simulation, {mode}: {_lives(sim['lives'])} of up to {per_life} steps ({sim['steps']} steps in all), "
            f"{sim['falls']} fell" + (f" ({fell})" if sim["falls"] else ""))


def _safety_plots(directory, mesh, report) -> list:
    from pathlib import Path
    from ..plots.safety import write_safety_plots
    Path(directory).mkdir(parents=True, exist_ok=True)
    key = "switching" if "switching" in report["policies"] else next(iter(report["policies"]))
    r = report["policies"][key]
    safe = np.zeros(mesh.points, bool)
    safe[r["safe_points"]] = True
    bounds = "no safe set" if r["bounds"] is None else f"slopes {r['bounds'][0]:g}..{r['bounds'][1]:g} deg"
    return write_safety_plots(mesh.P, safe, directory, f"{key}, {bounds}, {int(safe.sum())} safe points")


def _safety_line(key, r) -> str:
    name = "switching (any controller sequence)" if key == "switching" else f"controller {key}"
    fmt = lambda ab: "none" if ab is None else f"{ab[0]:g}..{ab[1]:g}"
    paper = f" (paper {fmt(r['paper_bounds'])})" if r.get("paper_bounds") else ""
    lev = r["unsafe_levels"]
    unsafe = (f"; unsafe {lev['unsafe']}: fail within 1 step {lev['1']}, within 2 {lev['1'] + lev['2']}"
              if lev else "")
    if r["widest"] is None and r["bounds"] is None:
        return f"{name}: no slope bounds with a safe point{paper}"
    return (f"{name}: widest bounds {fmt(r['widest'])} deg{paper}; maximal "
            + ", ".join(fmt(ab) for ab in r["maximal"])
            + f"\n    for {fmt(r['bounds'])} deg: {r['safe_count']} safe points{unsafe}")
