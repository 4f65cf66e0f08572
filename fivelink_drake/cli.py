"""The ``fivelink`` command line: parsing and printing only; the work lives in the package.

Subcommands: ``walk`` (simulate and log a walk; playback HTML and plots), ``step`` (the
step-to-step map on a file of rows), ``mesh`` (mesh the reachable pre-impact states),
``mesh-info``, ``stability``. Argument types, path checks and one-line errors live in
`cli_args`; bad input ends with one line ``fivelink: error: …`` on stderr and exit status 2.
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np

from .cli_args import (EXIT_BAD_INPUT, EXIT_CODES, CliError, Parser, blame, integer, number,
                       output_dir, output_file, version)

DEG = 180 / math.pi
_positive_int = integer(1)
_finite_float = number()

DESCRIPTION = """\
Simulate the five-link planar biped of Saglam & Byl (ICRA 2013) walking on rough terrain with
its two sliding-mode controllers, and estimate how many steps it takes before it falls.
Start with `fivelink walk --help`. Angles are in degrees at the command line and in files
(radians inside the Python API).
"""
EPILOG = f"""\
examples:
  fivelink walk --controller 1 --steps 8 --html out/walk.html --plots out/plots
  fivelink walk --help

{EXIT_CODES}
"""


def build_parser() -> Parser:
    from .checks import ACCURACY_RANGE
    from .model.terrain import CLIP_DEG

    parser = Parser(prog="fivelink", description=DESCRIPTION, epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"fivelink-drake {version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    walk = sub.add_parser(
        "walk", help="walk the robot and log, play back and plot the walk",
        description="Walk the robot from its reference pre-impact state, on the Drake diagram\n"
                    "(reference; playback and plots) or the compiled engine (fast; summary and JSON).",
        epilog=_examples("fivelink walk --controller random --steps 8 --terrain sine "
                         "--json out/walk.json --html out/walk.html --plots out/plots",
                         "fivelink walk --engine fast --steps 1000 --terrain slopes --mu 0 --sigma 3 --seed 1"))
    walk.add_argument("--controller", default="1", choices=["1", "2", "random"],
                      help="controller of Table II/III, or 'random': drawn uniformly each step (--seed)")
    walk.add_argument("--steps", type=_positive_int, default=20, help="number of steps to walk (>= 1)")
    walk.add_argument("--terrain", default="sine", choices=["flat", "sine", "slopes"],
                      help="flat ground, the eq. 11 sum of sines, or per-step ramps with slopes ~ N(mu, sigma)")
    walk.add_argument("--mu", type=number(-CLIP_DEG, CLIP_DEG, "deg"), default=None,
                      help=f"mean slope (deg, uphill > 0, within ±{CLIP_DEG:g}) of --terrain slopes only (default 0)")
    walk.add_argument("--sigma", type=number(0, CLIP_DEG, "deg"), default=None,
                      help="slope std (deg, >= 0) of --terrain slopes only (default 1)")
    walk.add_argument("--seed", type=integer(0), default=0,
                      help="seed (integer >= 0) of the random controller choice and of --terrain slopes")
    walk.add_argument("--accuracy", type=number(*ACCURACY_RANGE), default=None,
                      help=f"integrator accuracy of --engine drake, in [{ACCURACY_RANGE[0]:g}, "
                           f"{ACCURACY_RANGE[1]:g}] (default 1e-4)")
    walk.add_argument("--json", metavar="PATH", help="write the per-step log (degrees; schema fivelink-walk/1) here")
    walk.add_argument("--html", metavar="PATH",
                      help="write a self-contained playback page here (open it in any browser; no server)")
    walk.add_argument("--plots", metavar="DIR", help="write Fig. 3 (one step) and Fig. 4 (Poincare section) PNGs here")
    walk.add_argument("--engine", default="drake", choices=["drake", "fast"],
                      help="drake (reference, playback) or fast (compiled; no --html/--plots/--accuracy)")
    walk.add_argument("--quiet", action="store_true", help="no progress bar")
    walk.set_defaults(func=cmd_walk)

    step = sub.add_parser(
        "step", help="one step of the Poincare map per row of a file",
        description="One step of the step-to-step (Poincare) map per row: from a pre-impact state,\n"
                    "through the impact and one swing phase on a ramp, to the next pre-impact state.",
        epilog=_examples("fivelink step --in rows.csv --out results.csv",
                         "rows.csv: controller,slope_deg,q1,q2,q3,q4,q5,qd1,qd2,qd3,qd4,qd5 (deg, deg/s)",
                         "          1,0,212.73,267.5,0,0,-60.1,-130.8,0,0.24,0.05,0.5"))
    step.add_argument("--engine", default="fast", choices=["fast", "drake"],
                      help="fast (compiled, batched) or drake (reference, about 1 row a second)")
    step.add_argument("--in", dest="rows", required=True, metavar="ROWS",
                      help="CSV or .npy rows: controller, slope_deg, q1..q5 (deg), qd1..qd5 (deg/s)")
    step.add_argument("--out", dest="results", required=True, metavar="RESULTS",
                      help="results file, .csv or .npy (columns: README, fast/rows.py)")
    step.set_defaults(func=cmd_step)

    mesh = sub.add_parser(
        "mesh", help="mesh the reachable pre-impact states (Section IV-B)",
        description="Mesh the reachable pre-impact states into the Markov chain of Section IV-B;\n"
                    "checkpointed, so an interrupted run continues with --resume.",
        epilog=_examples("fivelink mesh --config ci --out out/mesh_ci.npz --executor serial",
                         "fivelink mesh --config paper --out out/mesh_paper.npz --resume"))
    mesh.add_argument("--out", required=True, metavar="FILE", help="the mesh artifact (.npz); checkpoints go to FILE.ckpt/")
    mesh.add_argument("--config", default="paper",
                      help="a config of configs/ by name (paper, ci, paper_contact) or a TOML file")
    mesh.add_argument("--executor", default="process", choices=["serial", "process", "dask"],
                      help="where the steps run: this process, local processes, or a Dask cluster")
    mesh.add_argument("--workers", type=_positive_int, default=None,
                      help="processes of --executor process/dask (default: all cores)")
    mesh.add_argument("--scheduler", default=None, metavar="ADDRESS",
                      help="Dask scheduler address, e.g. tcp://HOST:8786 (--executor dask only)")
    mesh.add_argument("--resume", action="store_true", help="continue from FILE.ckpt")
    mesh.add_argument("--quiet", action="store_true", help="no progress bar")
    mesh.set_defaults(func=cmd_mesh)

    info = sub.add_parser("mesh-info", help="size, closure, failures and quasi-2-D structure of a mesh",
                          epilog=_examples("fivelink mesh-info --mesh out/mesh_ci.npz"))
    info.add_argument("--mesh", required=True, metavar="FILE", help="a mesh artifact written by fivelink mesh")
    info.set_defaults(func=cmd_mesh_info)

    stab = sub.add_parser("stability", help="expected steps before failure from a mesh (eq. 15)")
    stab.add_argument("--mesh", required=True, metavar="FILE")
    stab.add_argument("--controller", type=int, default=1)
    stab.add_argument("--mu", type=_finite_float, default=0.0, help="mean slope (deg)")
    stab.add_argument("--sigma", type=_finite_float, default=1.0, help="slope std (deg)")
    stab.set_defaults(func=cmd_stability)
    return parser


def _examples(*lines) -> str:
    return "example:\n" + "\n".join(f"  {line}" for line in lines) + f"\n\n{EXIT_CODES}"


def cmd_walk(args):
    from tqdm import tqdm

    from .control.params import CONTROLLERS
    from .sim.nominal import reference_guess

    _check_walk_args(args)
    terrain = _walk_terrain(args)
    walker, meshcat = _walk_engine(args)
    controller = args.controller if args.controller == "random" else int(args.controller)
    x0 = reference_guess(CONTROLLERS[1 if controller == "random" else controller])
    bar = tqdm(total=args.steps, unit="step", disable=args.quiet, file=sys.stderr)
    log = walker.walk(x0, args.steps, controller, terrain, args.seed, progress=lambda ev: bar.update(1))
    bar.close()
    written = _write_walk(args, log, meshcat)  # before printing: a closed pipe must not lose them
    s = log.summary()
    print(f"steps taken: {s['steps']} of {args.steps}"
          + (f"; FAILED at step {s['failed_at_step']}: {s['failure']}" if s["failure"] else "; no fall"))
    if s["steps"]:
        print(f"speed {s['speed_m_s']:.3f} m/s, period {s['period_s']:.3f} s")
        print("mean pre-impact q (deg): " + " ".join(f"{v:.2f}" for v in s["mean_pre_impact_q_deg"]))
        print("mean pre-impact qdot (deg/s): " + " ".join(f"{v:.2f}" for v in s["mean_pre_impact_qdot_deg_s"]))
    for path in written:
        print(f"wrote {path}")
    return 0 if not s["failure"] else 1


def _check_walk_args(args):
    """Option combinations and output paths, before any simulation."""
    if args.terrain == "slopes":
        args.mu = 0.0 if args.mu is None else args.mu
        args.sigma = 1.0 if args.sigma is None else args.sigma
    else:
        given = [f"--{n} {getattr(args, n):g}" for n in ("mu", "sigma") if getattr(args, n) is not None]
        if given:
            raise CliError(f"{' '.join(given)}: only --terrain slopes has a slope distribution "
                           f"(--terrain {args.terrain} is fixed); drop the option or use --terrain slopes")
    if args.engine == "fast":
        used = [o for o, v in (("--html", args.html), ("--plots", args.plots), ("--accuracy", args.accuracy)) if v]
        if used:
            raise CliError(f"{' and '.join(used)}: only --engine drake has an integrator and a playback; "
                           "use --engine drake, or drop the option")
    for option in ("json", "html"):
        if getattr(args, option):
            output_file(f"--{option}", getattr(args, option))
    if args.plots:
        output_dir("--plots", args.plots)


def _walk_terrain(args):
    from .model.terrain import make_terrain
    if args.terrain != "slopes":
        return make_terrain(args.terrain)
    with blame("--mu/--sigma/--seed", f"{args.mu:g}/{args.sigma:g}/{args.seed}"):
        return make_terrain("slopes", mu=args.mu, sigma=args.sigma, seed=args.seed)


def _walk_engine(args):
    """(walker, meshcat or None) for --engine, --accuracy, --html and --plots."""
    from .engines import make_walker
    if args.engine == "fast":
        return make_walker("fast"), None
    from .sim.walker import WalkerOptions
    accuracy = 1e-4 if args.accuracy is None else args.accuracy
    with blame("--accuracy", accuracy):
        options = WalkerOptions(accuracy=accuracy, record_trajectory=bool(args.plots))
    meshcat = None
    if args.html:
        from .sim.playback import quiet_meshcat
        meshcat = quiet_meshcat()
    return make_walker("drake", options=options, meshcat=meshcat), meshcat


def _write_walk(args, log, meshcat) -> list:
    """Write --json, --html and --plots; the paths written."""
    written = []
    if args.json:
        meta = {"controller": args.controller, "terrain": args.terrain, "seed": args.seed, "engine": args.engine}
        if args.terrain == "slopes":
            meta.update(mu_deg=args.mu, sigma_deg=args.sigma)
        path = output_file("--json", args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        log.to_json(path, **meta)
        written.append(path)
    if args.html:
        from .sim.playback import write_html
        written.append(write_html(meshcat, args.html, log, controller=args.controller, terrain=args.terrain))
    if args.plots:
        from .plots.figures import write_walk_plots
        written.extend(write_walk_plots(log, args.plots))
    return written


def cmd_step(args):
    from tqdm import tqdm

    from .engines import step_rows
    from .fast.rows import read_rows, write_results
    from .fast.stepmap import FAILURE_NAMES

    results = output_file("--out", args.results, (".csv", ".npy"))
    X, controllers, slopes = read_rows(args.rows)
    bar = tqdm(total=len(X), unit="step", disable=args.engine == "fast", file=sys.stderr)
    result = step_rows(args.engine, X, controllers, slopes, progress=bar.update)
    bar.close()
    results.parent.mkdir(parents=True, exist_ok=True)
    write_results(results, result)
    names, counts = np.unique([FAILURE_NAMES[c] for c in result.codes], return_counts=True)
    print(f"{len(X)} rows: " + ", ".join(f"{n} {k}" for n, k in zip(names, counts)) + f"; wrote {args.results}")
    return 0


def cmd_mesh(args):
    from .analysis.config import MeshConfig
    from .analysis.executors import make_executor
    from .analysis.mesh import build_mesh

    with blame("--config", args.config):
        config = MeshConfig.named(args.config)
    if args.scheduler and args.executor != "dask":
        raise CliError(f"--scheduler {args.scheduler}: needs --executor dask (got --executor {args.executor})")
    if args.workers and args.executor == "serial":
        raise CliError(f"--workers {args.workers}: --executor serial runs in this process; "
                       "use --executor process, or drop --workers")
    output_file("--out", args.out)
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
    """Run one subcommand; the exit status (`cli_args.EXIT_CODES`)."""
    try:
        return _run(argv)
    except BrokenPipeError:  # the reader went away (`| head`): end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("fivelink: interrupted", file=sys.stderr)
        return 130
    except (CliError, ValueError, OSError) as err:
        print(f"fivelink: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _run(argv) -> int:
    """Parse and run; stdout is flushed here so that a closed pipe is seen by `main`."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # --help, --version or a usage error (already printed)
        sys.stdout.flush()
        return stop.code if isinstance(stop.code, int) else EXIT_BAD_INPUT
    code = args.func(args)
    sys.stdout.flush()
    return code


if __name__ == "__main__":
    sys.exit(main())
