"""The ``fivelink`` command line: parsing and printing only; the work lives in the package.

Subcommands: ``walk`` (simulate and log a walk; playback HTML and plots), ``step`` (the
step-to-step map on a file of rows), ``mesh`` (mesh the reachable pre-impact states).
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

    stab = sub.add_parser("stability", help="expected steps before failure from a mesh (eq. 15)")
    stab.add_argument("--mesh", required=True, metavar="FILE")
    stab.add_argument("--controller", type=int, default=1)
    stab.add_argument("--mu", type=_finite_float, default=0.0, help="mean slope (deg)")
    stab.add_argument("--sigma", type=_finite_float, default=1.0, help="slope std (deg)")
    stab.set_defaults(func=cmd_stability)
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


def cmd_stability(args):
    from .analysis.artifact import load_mesh
    from .analysis.markov import expected_steps, metastable_steps, quasi_stationary, transition_matrix
    from .analysis.mesh import model_hash
    from .analysis.config import MeshConfig

    arrays, meta = load_mesh(args.mesh)
    load_mesh(args.mesh, model_hash(MeshConfig(**meta["config"])))
    T = transition_matrix(arrays, args.controller, args.mu, args.sigma)
    lam, n_eig = metastable_steps(T)
    m = expected_steps(T)
    qsd = quasi_stationary(T)
    print(f"mesh {args.mesh}: {len(arrays['P'])} points; controller {args.controller}, "
          f"slopes ~ N({args.mu:g}, {args.sigma:g}) deg")
    print(f"lambda2 = {lam:.6f}; expected steps before failure 1/(1-lambda2) = {n_eig:.4g}")
    print(f"exact mean steps to failure: from the quasi-stationary distribution {float(qsd @ m):.4g}, "
          f"from the seed states {float(np.mean(m[:meta['config']['seed_states']])):.4g}")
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
