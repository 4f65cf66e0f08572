"""The ``fivelink`` command line: parsing and printing only; the work lives in the package.

Subcommands: ``walk`` (simulate and log a walk; playback HTML and plots), ``step`` (the
step-to-step map on a file of rows), ``mesh`` (mesh the reachable pre-impact states),
``mesh-info``, ``analyze`` (a question on a mesh's chain), ``montecarlo`` (the same question by
full simulation, or on the chain).
Bad input ends with one line ``fivelink: error: …`` on stderr and exit status 2.
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np

DEG = 180 / math.pi


class CliError(Exception):
    pass


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _nonnegative_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def _finite_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fivelink", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    walk = sub.add_parser("walk", help="simulate a walk with the Drake diagram")
    walk.add_argument("--controller", default="1", choices=["1", "2", "random"])
    walk.add_argument("--steps", type=_positive_int, default=20)
    walk.add_argument("--terrain", default="sine", choices=["flat", "sine", "slopes"])
    walk.add_argument("--mu", type=_finite_float, default=0.0, help="mean slope (deg) for --terrain slopes")
    walk.add_argument("--sigma", type=_finite_float, default=1.0, help="slope std (deg) for --terrain slopes")
    walk.add_argument("--seed", type=int, default=0)
    walk.add_argument("--accuracy", type=_finite_float, default=1e-4, help="integrator accuracy")
    walk.add_argument("--json", metavar="PATH", help="write the per-step log (degrees) here")
    walk.add_argument("--html", metavar="PATH", help="write a self-contained meshcat playback here")
    walk.add_argument("--plots", metavar="DIR", help="write Fig. 3 and Fig. 4 PNGs here")
    walk.add_argument("--engine", default="drake", choices=["drake", "fast"],
                      help="drake (reference, playback) or fast (compiled; no --html/--plots)")
    walk.add_argument("--quiet", action="store_true", help="no progress bar")
    walk.set_defaults(func=cmd_walk)

    step = sub.add_parser("step", help="one step of the Poincaré map per row of a file")
    step.add_argument("--engine", default="fast", choices=["fast", "drake"])
    step.add_argument("--in", dest="rows", required=True, metavar="ROWS",
                      help="CSV or .npy rows: controller, slope_deg, q1..q5 (deg), qd1..qd5 (deg/s)")
    step.add_argument("--out", dest="results", required=True, metavar="RESULTS", help="CSV or .npy results")
    step.set_defaults(func=cmd_step)

    mesh = sub.add_parser("mesh", help="mesh the reachable pre-impact states (Section IV-B)")
    mesh.add_argument("--out", required=True, metavar="FILE", help="the mesh artifact (.npz)")
    mesh.add_argument("--config", default="paper", help="paper, ci, or a TOML file (default paper)")
    mesh.add_argument("--executor", default="process", choices=["serial", "process", "dask"])
    mesh.add_argument("--workers", type=_positive_int, default=None, help="processes (default: all cores)")
    mesh.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address")
    mesh.add_argument("--resume", action="store_true", help="continue from FILE.ckpt")
    mesh.add_argument("--quiet", action="store_true", help="no progress bar")
    mesh.set_defaults(func=cmd_mesh)

    info = sub.add_parser("mesh-info", help="size, closure, failures and quasi-2-D structure of a mesh")
    info.add_argument("--mesh", required=True, metavar="FILE")
    info.set_defaults(func=cmd_mesh_info)

    ana = sub.add_parser("analyze", help="expected steps before failure from a mesh's Markov chain (eqs. 14-15)")
    ana.add_argument("mesh", metavar="MESH", help="a mesh artifact (.npz) from `fivelink mesh`")
    ana.add_argument("--controller", default="1", help="a controller id of the mesh, or random")
    ana.add_argument("--mu", type=_finite_float, default=0.0, help="mean per-step slope (deg)")
    ana.add_argument("--sigma", type=_finite_float, default=1.0, help="std of the per-step slope (deg)")
    ana.add_argument("--burn-in", type=_nonnegative_int, default=10,
                     help="K for the exact mean residual life after K steps (compare: montecarlo --burn-in)")
    ana.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    ana.set_defaults(func=cmd_analyze)

    mc = sub.add_parser("montecarlo", help="steps before failure by full simulation (or on a mesh's chain)")
    mc.add_argument("--controller", default="1", help="1, 2 or random")
    mc.add_argument("--mu", type=_finite_float, default=0.0, help="mean per-step slope (deg)")
    mc.add_argument("--sigma", type=_finite_float, default=1.0, help="std of the per-step slope (deg)")
    mc.add_argument("--lives", type=_positive_int, default=1000, help="lives, each run to failure")
    mc.add_argument("--start", default="nominal",
                    help="nominal, qsd (needs --discrete or --mesh), or a state: 10 comma-separated numbers, "
                         "q1..q5 (deg), qd1..qd5 (deg/s)")
    mc.add_argument("--burn-in", type=_nonnegative_int, default=10, help="K: also report the mean residual life after K steps")
    mc.add_argument("--discrete", metavar="MESH", help="draw slopes from this mesh's columns (eq. 14) instead of continuous")
    mc.add_argument("--mesh", metavar="MESH", help="walk this mesh's chain instead of simulating (mesh Monte Carlo)")
    mc.add_argument("--check-liftoff", action="store_true",
                    help="also fail on no trailing-foot lift-off / a pulling stance foot (default: the mesh's setting)")
    mc.add_argument("--max-steps", type=_positive_int, default=1_000_000, help="censor a life at this many steps")
    mc.add_argument("--walkers", type=_positive_int, default=512, help="lives stepped together as one batch")
    mc.add_argument("--seed", type=_nonnegative_int, default=0)
    mc.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    mc.add_argument("--quiet", action="store_true", help="no progress bar")
    mc.set_defaults(func=cmd_montecarlo)

    val = sub.add_parser("validate", help="the chain's answers against full simulation on a set of cases")
    val.add_argument("mesh", metavar="MESH")
    val.add_argument("--out", required=True, metavar="DIR", help="writes validation.json, .md and .png here")
    val.add_argument("--budget", type=_positive_int, default=200_000,
                     help="simulated steps per case at most (lives = min(1600, budget / predicted mean))")
    val.add_argument("--cases", default="all", help="all, table5, or a list like 2:5:1,1:0:3 (controller:mu:sigma)")
    val.add_argument("--no-continuous", action="store_true", help="skip the continuous-slope runs of Table V's cases")
    val.add_argument("--seed", type=_nonnegative_int, default=0)
    val.add_argument("--quiet", action="store_true", help="no progress bar")
    val.set_defaults(func=cmd_validate)
    return parser


def cmd_walk(args):
    from tqdm import tqdm

    from .control.params import CONTROLLERS
    from .engines import make_walker
    from .model.terrain import make_terrain
    from .sim.nominal import reference_guess
    from .sim.walker import WalkerOptions

    if args.terrain == "slopes" and args.sigma < 0:
        raise CliError(f"--sigma must be >= 0, got {args.sigma}")
    terrain = make_terrain(args.terrain, **({"mu": args.mu, "sigma": args.sigma, "seed": args.seed}
                                           if args.terrain == "slopes" else {}))
    controller = args.controller if args.controller == "random" else int(args.controller)
    meshcat = None
    if args.engine == "fast":
        if args.html or args.plots:
            raise CliError("--html and --plots need the Drake diagram: use --engine drake")
        walker = make_walker("fast")
    else:
        if args.html:
            from pydrake.geometry import Meshcat
            meshcat = Meshcat()
        options = WalkerOptions(accuracy=args.accuracy, record_trajectory=bool(args.plots))
        walker = make_walker("drake", options=options, meshcat=meshcat)
    start = 1 if controller == "random" else controller
    x0 = reference_guess(CONTROLLERS[start])
    bar = tqdm(total=args.steps, unit="step", disable=args.quiet, file=sys.stderr)
    log = walker.walk(x0, args.steps, controller, terrain, args.seed, progress=lambda ev: bar.update(1))
    bar.close()
    s = log.summary()
    print(f"steps taken: {s['steps']} of {args.steps}"
          + (f"; FAILED at step {s['failed_at_step']}: {s['failure']}" if s["failure"] else "; no fall"))
    if s["steps"]:
        print(f"speed {s['speed_m_s']:.3f} m/s, period {s['period_s']:.3f} s")
        print("mean pre-impact q (deg): " + " ".join(f"{v:.2f}" for v in s["mean_pre_impact_q_deg"]))
        print("mean pre-impact qdot (deg/s): " + " ".join(f"{v:.2f}" for v in s["mean_pre_impact_qdot_deg_s"]))
    if args.json:
        log.to_json(args.json, controller=args.controller, terrain=args.terrain, seed=args.seed,
                    mu_deg=args.mu, sigma_deg=args.sigma, engine=args.engine)
        print(f"wrote {args.json}")
    if args.html:
        from .sim.playback import write_html
        write_html(meshcat, args.html)
        print(f"wrote {args.html}")
    if args.plots:
        from .plots.figures import write_walk_plots
        for path in write_walk_plots(log, args.plots):
            print(f"wrote {path}")
    return 0 if not s["failure"] else 1


def cmd_step(args):
    from tqdm import tqdm

    from .engines import step_rows
    from .fast.rows import read_rows, write_results
    from .fast.stepmap import FAILURE_NAMES

    X, controllers, slopes = read_rows(args.rows)
    bar = tqdm(total=len(X), unit="step", disable=args.engine == "fast", file=sys.stderr)
    result = step_rows(args.engine, X, controllers, slopes, progress=bar.update)
    bar.close()
    write_results(args.results, result)
    names, counts = np.unique([FAILURE_NAMES[c] for c in result.codes], return_counts=True)
    print(f"{len(X)} rows: " + ", ".join(f"{n} {k}" for n, k in zip(names, counts)) + f"; wrote {args.results}")
    return 0


def cmd_mesh(args):
    from .analysis.config import MeshConfig
    from .analysis.executors import make_executor
    from .analysis.mesh import build_mesh

    config = MeshConfig.named(args.config)
    if args.scheduler and args.executor != "dask":
        raise CliError("--scheduler needs --executor dask")
    executor = make_executor(args.executor, args.workers, args.scheduler)
    try:
        result = build_mesh(config, args.out, executor, resume=args.resume, progress=not args.quiet)
    finally:
        executor.close()
    print(result.summary())
    print(f"wrote {result.path}")
    return 0


def cmd_mesh_info(args):
    from .analysis.artifact import load_mesh
    from .analysis.structure import format_table, quasi_2d_spread

    arrays, meta = load_mesh(args.mesh)
    names = meta["failure_names"]
    cause = arrays["cause"]
    codes, counts = np.unique(cause[cause > 0], return_counts=True)
    print(f"{args.mesh}: {len(arrays['P'])} points, {arrays['M'].shape[1]} columns, "
          f"{'closed' if meta['closed'] else 'NOT closed'}; points per iteration: "
          + " ".join(str(int(v)) for v in arrays["iter_points"]))
    print("failed transitions: " + (", ".join(f"{names[c]} {k}" for c, k in zip(codes, counts)) or "none"))
    print("quasi-2-D structure (deg, deg/s): spread and residual after a quadratic fit over (q1, qd4)")
    print(format_table(quasi_2d_spread(arrays)))
    return 0


def _load_checked_mesh(path):
    from .analysis.artifact import load_mesh
    from .analysis.config import MeshConfig
    from .analysis.mesh import model_hash
    arrays, meta = load_mesh(path)
    load_mesh(path, model_hash(MeshConfig(**meta["config"])))
    return arrays, meta


def _json_dump(obj):
    import json

    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v
    print(json.dumps(clean(obj)))


def cmd_analyze(args):
    from .analysis.analyze import analyze
    arrays, meta = _load_checked_mesh(args.mesh)
    r = analyze(arrays, meta, args.controller, args.mu, args.sigma, args.burn_in)
    for w in r["warnings"]:
        print(f"fivelink: warning: {w}", file=sys.stderr)
    if args.json:
        _json_dump(r)
        return 0
    print(f"mesh {args.mesh}: {r['points']} points" + ("" if r["closed"] else
          " (frontier-closed)" if r["frontier_closed"] else " (NOT closed)")
          + f"; controller {r['controller']}, slopes ~ N({args.mu:g}, {args.sigma:g}) deg")
    print("slope columns (deg: probability): " + ", ".join(
        f"{c[1]:g}: {p:.3g}" for c, p in zip(r["columns"], r["probabilities"]) if p > 1e-4 and c[0] == r["columns"][0][0]))
    print(f"lambda2 = {r['lambda2']:.6f}; eq. 15 expected steps 1/(1-lambda2) = {r['steps_eq15']:.4g}")
    print(f"exact mean steps before failure: from the nominal state {r['steps_exact_nominal']:.4g}, "
          f"from the quasi-stationary distribution {r['steps_exact_qsd']:.4g} (solved in {r['solve_s']:.2f} s)")
    print(f"exact mean residual life after {r['burn_in']} steps from the nominal state: {r['steps_residual']:.4g}")
    return 0


def _start_states(args, mesh):
    """(start: "nominal", "qsd" or a state in rad, rad/s; its description)."""
    if args.start == "nominal":
        return "nominal", "the nominal state"
    if args.start == "qsd":
        if mesh is None:
            raise CliError("--start qsd needs a mesh: --discrete MESH or --mesh MESH")
        return "qsd", "the chain's quasi-stationary distribution"
    try:
        vals = np.array([float(v) for v in args.start.split(",")])
    except ValueError:
        vals = np.zeros(0)
    if vals.shape != (10,) or not np.all(np.isfinite(vals)):
        raise CliError(f"--start must be nominal, qsd, or 10 comma-separated numbers (q1..q5 deg, "
                       f"qd1..qd5 deg/s); got {args.start!r}")
    return vals / DEG, "the given state"


def cmd_montecarlo(args):
    from .analysis import montecarlo as mcm
    if args.mesh and args.discrete:
        raise CliError("give either --mesh (walk the chain) or --discrete (simulate on its slopes), not both")
    path = args.mesh or args.discrete
    arrays, meta = _load_checked_mesh(path) if path else (None, None)
    start, what = _start_states(args, arrays)
    run = mcm.run_question(args.controller, args.mu, args.sigma, args.lives, start=start, mesh=arrays, meta=meta,
                           chain=bool(args.mesh), check_liftoff=args.check_liftoff, burn_in=args.burn_in,
                           max_steps=args.max_steps, walkers=args.walkers, seed=args.seed, progress=not args.quiet)
    for w in run["warnings"]:
        print(f"fivelink: warning: {w}", file=sys.stderr)
    if args.json:
        _json_dump(run)
        return 0
    kind = "mesh chain (eq. 14)" if args.mesh else "full simulation" + (" on the mesh's slope columns" if path else "")
    print(f"{kind}: controller {args.controller}, slopes ~ N({args.mu:g}, {args.sigma:g}) deg, from {what}")
    print(f"{run['lives']} lives, {run['failures']} failed ({run['estimator']}): mean steps before failure "
          f"{run['mean']:.4g} (95% {run['ci95'][0]:.4g}…{run['ci95'][1]:.4g}), median {run['median']:g}")
    print(f"mean residual life after {args.burn_in} steps: {run['residual_mean']:.4g} "
          f"(95% {run['residual_ci95'][0]:.4g}…{run['residual_ci95'][1]:.4g}, {run['residual_lives']} lives)")
    if run["causes"]:
        print("causes: " + ", ".join(f"{k} {v}" for k, v in sorted(run["causes"].items())))
    print(f"{run['steps']} steps in {run['wall_s']:.1f} s ({run['steps_per_s']:.0f} steps/s)")
    return 0


def _cases(text):
    from .analysis.validation import CASES, TABLE_V
    if text == "all":
        return CASES
    if text == "table5":
        return list(TABLE_V)
    try:
        return [(c, float(m), float(sg)) for c, m, sg in (item.split(":") for item in text.split(","))]
    except ValueError:
        raise CliError(f"--cases must be all, table5 or controller:mu:sigma[,...], got {text!r}") from None


def cmd_validate(args):
    from pathlib import Path
    from .analysis.validation import run_validation
    arrays, meta = _load_checked_mesh(args.mesh)
    cases = _cases(args.cases)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    rows = run_validation(arrays, meta, args.out, cases, budget_steps=args.budget, seed=args.seed,
                          continuous=not args.no_continuous, progress=not args.quiet)
    print((Path(args.out) / "validation.md").read_text())
    print(f"wrote {args.out}/validation.json, validation.md, validation.png ({len(rows)} cases)")
    return 0


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (CliError, ValueError, OSError) as err:
        print(f"fivelink: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
