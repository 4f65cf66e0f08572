"""The ``fivelink`` command line: parsing and printing only; the work lives in the package.

Subcommands: ``walk`` (simulate and log a walk; playback HTML and plots), ``step`` (the
step-to-step map on a file of rows), ``mesh`` (mesh the reachable pre-impact states),
``mesh-info``, ``analyze`` (a question on a mesh's chain), ``montecarlo`` (the same question by
full simulation, or on the chain), ``validate`` (the chain against simulation on many cases),
``safety`` (safe sets for bounded slopes).
Argument types, path checks and one-line errors live in `cli_args`; bad input ends with one
line ``fivelink: error: …`` on stderr and exit status 2.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

from .cli_args import (EXIT_BAD_INPUT, EXIT_CODES, CliError, Parser, add_model_option, blame, finite, integer,
                       load_model_option, number, output_dir, output_file, show_progress, version)

DEG = 180 / math.pi
_positive_int = integer(1)
_nonnegative_int = integer(0)
_finite_float = number()
MAX_WALK_STEPS = 1_000_000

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
                         "fivelink walk --engine fast --steps 1000 --terrain slopes --mu 0 --sigma 2 --seed 1 "
                         "--plots out/plots_fast",
                         "fivelink walk --engine fast --steps 1000 --terrain slopes --mu -2 --sigma 2 --controller simple",
                         "(each walks all its steps; rougher ground, e.g. --sigma 3 or --mu 4, ends in a fall, "
                         "exit status 1)"))
    walk.add_argument("--controller", default="1", choices=["1", "2", "random", "simple", "optimal"],
                      help="controller of Table II/III; 'random': drawn uniformly each step (--seed); 'simple': "
                           "the paper's switching on a noisy estimate of each step's slope (--sigma-n, --band; "
                           "noise from --seed); 'optimal': policy iteration on --mesh's chain for --terrain slopes "
                           "--mu --sigma")
    walk.add_argument("--steps", type=integer(1, MAX_WALK_STEPS), default=20,
                      help=f"number of steps to walk, at most {MAX_WALK_STEPS:,} (>= 1)")
    walk.add_argument("--terrain", default="sine", choices=["flat", "sine", "slopes"],
                      help="flat ground, the eq. 11 sum of sines, or per-step ramps with slopes ~ N(mu, sigma)")
    walk.add_argument("--mu", type=number(-CLIP_DEG, CLIP_DEG, "deg"), default=None,
                      help=f"mean slope (deg, uphill > 0, within ±{CLIP_DEG:g}) of --terrain slopes only (default 0)")
    walk.add_argument("--sigma", type=number(0, CLIP_DEG, "deg"), default=None,
                      help="slope std (deg, >= 0) of --terrain slopes only (default 1)")
    walk.add_argument("--seed", type=integer(0), default=0,
                      help="seed (integer >= 0) of the random controller choice, of the simple/optimal "
                           "policies' estimate noise and of --terrain slopes")
    walk.add_argument("--accuracy", type=number(*ACCURACY_RANGE), default=None,
                      help=f"integrator accuracy of --engine drake, in [{ACCURACY_RANGE[0]:g}, "
                           f"{ACCURACY_RANGE[1]:g}] (default 1e-4)")
    _add_policy_options(walk)
    walk.add_argument("--mesh", metavar="MESH", help="--controller optimal only: the mesh artifact its policy is computed on")
    walk.add_argument("--json", metavar="PATH", help="write the per-step log (degrees; schema fivelink-walk/1) here")
    walk.add_argument("--html", metavar="PATH",
                      help="write a self-contained playback page here (open it in any browser; no server)")
    walk.add_argument("--plots", metavar="DIR",
                      help="write Fig. 3 (one step) and Fig. 4 (Poincare section) PNGs here; with --engine fast, "
                           "Fig. 4 is the fast walk's and Fig. 3 its middle step walked again on the Drake walker "
                           "(default accuracy, about a second) from the fast walk's pre-impact state")
    walk.add_argument("--engine", default="drake", choices=["drake", "fast"],
                      help="drake (reference, playback) or fast (compiled; no --html/--accuracy)")
    walk.add_argument("--quiet", action="store_true", help="no progress bar (there is none unless stderr is a terminal)")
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
    mesh.add_argument("--config", default="default", help=_config_help())
    mesh.add_argument("--executor", default="process", choices=["serial", "process", "dask"],
                      help="where the steps run: this process, local processes, or a Dask cluster")
    mesh.add_argument("--workers", type=_positive_int, default=None,
                      help="processes of --executor process/dask (default: all cores)")
    mesh.add_argument("--scheduler", default=None, metavar="ADDRESS",
                      help="Dask scheduler address, e.g. tcp://HOST:8786 (--executor dask only)")
    mesh.add_argument("--resume", action="store_true", help="continue from FILE.ckpt")
    mesh.add_argument("--quiet", action="store_true", help="no progress bar (there is none unless stderr is a terminal)")
    mesh.set_defaults(func=cmd_mesh)

    info = sub.add_parser("mesh-info", help="size, closure, failures, model and quasi-2-D structure of a mesh",
                          usage="fivelink mesh-info [-h] [--model NAME|FILE] MESH",
                          epilog=_examples("fivelink mesh-info out/mesh_ci.npz"))
    info.add_argument("mesh", nargs="?", metavar="MESH", help="a mesh artifact (.npz) from `fivelink mesh`")
    info.add_argument("--mesh", dest="mesh_option", metavar="FILE", help=argparse.SUPPRESS)  # the former spelling
    info.set_defaults(func=cmd_mesh_info)

    ana = sub.add_parser(
        "analyze", help="expected steps before failure from a mesh's Markov chain (eqs. 14-15)",
        description="Expected steps before failure on a mesh's Markov chain for a controller (or random\n"
                    "switching) on per-step slopes ~ N(mu, sigma): eq. 15, the exact solve from the nominal\n"
                    "state and from the quasi-stationary distribution, the residual life after a burn-in.\n"
                    "Check any answer against simulation with `fivelink montecarlo --discrete MESH`.",
        epilog=_examples("fivelink analyze out/mesh.npz --controller 2 --mu 5 --sigma 1",
                         "fivelink analyze out/mesh.npz --controller random --mu 0 --sigma 3 --json",
                         "fivelink analyze out/mesh.npz --controller optimal --mu 4 --sigma 2 --sigma-n 1"))
    ana.add_argument("mesh", metavar="MESH", help="a mesh artifact (.npz) from `fivelink mesh`")
    _question_args(ana)
    ana.add_argument("--burn-in", type=_nonnegative_int, default=10,
                     help="K for the exact mean residual life after K steps (compare: montecarlo --burn-in)")
    ana.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    ana.set_defaults(func=cmd_analyze)

    mc = sub.add_parser(
        "montecarlo", help="steps before failure by full simulation (or on a mesh's chain)",
        description="Mean steps before failure by full simulation with the compiled step map: every\n"
                    "life runs to its failure (or --max-steps, then an exponential estimator for the\n"
                    "censored lives is used and named). --discrete MESH draws the slopes from the mesh's\n"
                    "columns and uses its failure set (like with like for `analyze`); --mesh MESH walks\n"
                    "the mesh's chain instead (the mesh Monte Carlo of eq. 14).",
        epilog=_examples("fivelink montecarlo --controller 2 --mu 5 --sigma 1 --lives 2000",
                         "fivelink montecarlo --discrete out/mesh.npz --controller 2 --mu 5 --sigma 1 --json",
                         "fivelink montecarlo --mesh out/mesh.npz --controller 1 --mu 0 --sigma 3 --start qsd",
                         "fivelink montecarlo --discrete out/mesh.npz --controller simple --band -1 0 --mu 4 --sigma 2"))
    _question_args(mc, " (optimal needs --discrete or --mesh)")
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
    mc.add_argument("--seed", type=_nonnegative_int, default=0, help="life i draws from the generator [seed, i]")
    mc.add_argument("--executor", default="serial", choices=["serial", "process", "dask"],
                    help="serial: one process, all cores through the compiled map's threads; process/dask: "
                         "chunks of 256 lives as tasks (same result)")
    mc.add_argument("--workers", type=_positive_int, default=None, help="processes of --executor process/dask")
    mc.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address (--executor dask)")
    mc.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    mc.add_argument("--quiet", action="store_true", help="no progress bar (there is none unless stderr is a terminal)")
    mc.set_defaults(func=cmd_montecarlo)

    val = sub.add_parser(
        "validate", help="the chain's answers against full simulation on a set of cases",
        description="For each case (controller, mu, sigma): eq. 15, the exact solve and the mesh Monte\n"
                    "Carlo beside full simulation on the mesh's slope columns and failure set (from the\n"
                    "nominal state, and the residual life after 10 steps), with 95% intervals.",
        epilog=_examples("fivelink validate out/mesh.npz --out out/validate",
                         "fivelink validate out/mesh.npz --out out/v --cases 2:5:1,1:0:3 --budget 50000"))
    val.add_argument("mesh", metavar="MESH", help="a mesh artifact (.npz) from `fivelink mesh`")
    val.add_argument("--out", required=True, metavar="DIR", help="writes validation.json, .md and .png here")
    val.add_argument("--budget", type=_positive_int, default=200_000,
                     help="simulated steps per case at most: lives = min(budget / predicted mean, enough for ±5%% on the "
                          "mean and the residual life, 8000)")
    val.add_argument("--cases", default="all", help="all, table5, or a list like 2:5:1,1:0:3 (controller:mu:sigma)")
    val.add_argument("--no-continuous", action="store_true", help="skip the continuous-slope runs of Table V's cases")
    val.add_argument("--seed", type=_nonnegative_int, default=0,
                     help="seed of the simulations: life i draws from the generator [seed, i] (continuous runs: seed + 1)")
    val.add_argument("--truth", metavar="JSON",
                     help="reuse the simulations of an earlier validation.json for the same slope columns, "
                          "failure set, seed and burn-in (e.g. to validate another resolution)")
    val.add_argument("--convergence", nargs="+", metavar="OTHER_MESH", default=[],
                     help="also answer the cases on these meshes (other resolutions of the same slopes and "
                          "failure set) against the same simulations: convergence.{md,json,png}")
    val.add_argument("--quiet", action="store_true", help="no progress bar (there is none unless stderr is a terminal)")
    val.set_defaults(func=cmd_validate)
    _add_safety(sub)
    from .cli_sensitivity import add_sensitivity
    add_sensitivity(sub, _question_args, add_model_option)
    for name in ("walk", "step", "mesh", "mesh-info", "analyze", "montecarlo", "validate", "safety", "report"):
        add_model_option(sub.choices[name])
    return parser


def _question_args(parser, extra=""):
    """--controller (with the policies' options), --mu, --sigma: the question `analyze` and
    `montecarlo` answer."""
    parser.add_argument("--controller", default="1", help=POLICY_HELP + extra)
    _add_policy_options(parser)
    parser.add_argument("--mu", type=_finite_float, default=0.0, help="mean per-step slope (deg, uphill > 0)")
    parser.add_argument("--sigma", type=_finite_float, default=1.0, help="std of the per-step slope (deg, >= 0)")


def _add_safety(sub):
    saf = sub.add_parser(
        "safety", help="safe sets of a mesh for bounded per-step slopes (Figs. 7-8)",
        description="The mesh points from which no sequence of per-step slopes within [A, B] (and, for\n"
                    "'switching', no sequence of controllers) leads to failure on the mesh's map, for\n"
                    "controller 1, controller 2 and arbitrary switching; the widest bounds with a\n"
                    "non-empty safe set for each (paper: -7..4, -10..3, -5..3 deg). --simulate checks the\n"
                    "claims by full simulation (adversarial and random admissible slopes).",
        epilog=_examples("fivelink safety out/mesh.npz",
                         "fivelink safety out/mesh.npz --bounds -5 3 --json",
                         "fivelink safety out/mesh.npz --simulate --lives 10 --steps 50"))
    saf.add_argument("mesh", metavar="MESH", help="a mesh artifact (.npz) from `fivelink mesh`")
    saf.add_argument("--bounds", nargs=2, type=_finite_float, metavar=("A", "B"),
                     help="per-step slope bounds (deg, mesh slopes, A <= B) for the safe points; "
                          "default: each policy's widest bounds")
    saf.add_argument("--simulate", action="store_true",
                     help="check by full simulation: safe points walked adversarially and at random, "
                          "unsafe points walked 2 adversarial steps; exit status 1 if a safe point's life fell")
    saf.add_argument("--lives", type=_positive_int, default=20, help="--simulate: start points per check")
    saf.add_argument("--steps", type=_positive_int, default=80, help="--simulate: steps per life from safe points")
    saf.add_argument("--seed", type=_nonnegative_int, default=0,
                     help="--simulate: seed of the sampled start points and of the random walks' slopes")
    saf.add_argument("--margin", type=number(0, 100, "metric units"), default=0.0,
                     help="model error allowed after every step: the adversary may also move the state to any point "
                          "within this distance (mesh metric; a cell's radius is 1) of the chain's successor; 0: the "
                          "paper's safe set")
    saf.add_argument("--plots", metavar="DIR",
                     help="write fig7.png (angles) and fig8.png (rates): safe and unsafe points for switching")
    saf.add_argument("--json", action="store_true",
                     help='print one JSON object {"policies": {"1": {...}, "2": {...}, "switching": {...}}}')
    saf.set_defaults(func=cmd_safety)
    _add_report(sub)


def _add_report(sub):
    rep = sub.add_parser(
        "report", help="one HTML page with Figs. 4-9, Table V, the safe bounds and the mesh statistics",
        description="Compute the paper's results on a mesh and write DIR/index.html with its PNGs, each\n"
                    "result beside the paper's value with a short note where they differ.",
        epilog=_examples("fivelink report out/mesh.npz --out out/report",
                         "fivelink report out/mesh.npz --out out/r --mu-step 4 --no-optimal --budget 0"))
    rep.add_argument("mesh", metavar="MESH", help="a mesh artifact (.npz) from `fivelink mesh`")
    rep.add_argument("--out", required=True, metavar="DIR", help="writes index.html and the PNGs here")
    rep.add_argument("--mu-step", type=number(0.5, 20, "deg"), default=2.0, help="Fig. 9: mean slopes -10..10 in these steps")
    rep.add_argument("--no-optimal", action="store_true", help="Fig. 9 without the optimal policy (faster)")
    rep.add_argument("--budget", type=_nonnegative_int, default=3000,
                     help="simulated steps per simulation point (Fig. 9, Table V); 0 skips full simulation")
    rep.add_argument("--validation", metavar="DIR", help="a `fivelink validate` output folder to include")
    rep.add_argument("--seed", type=_nonnegative_int, default=0,
                     help="seed of the simulations: Fig. 4's walk, Fig. 9's and Table V's lives")
    rep.add_argument("--fidelity", metavar="JSON",
                     help="a fidelity study (scripts/fidelity.py's fidelity.json) for its section "
                          "(default: the study shipped in docs/fidelity.json)")
    rep.set_defaults(func=cmd_report)


POLICY_HELP = ("a controller id of the mesh, random, simple (the paper's switching on a noisy one-step "
               "slope estimate) or optimal (policy iteration on the mesh's chain)")


def _add_policy_options(p):
    from .analysis.policies import BAND, SIGMA_N
    p.add_argument("--sigma-n", type=number(0, 30, "deg"), default=SIGMA_N,
                   help="simple/optimal: std of the noise of the one-step slope estimate (deg)")
    p.add_argument("--band", nargs=2, type=_finite_float, default=list(BAND), metavar=("LO", "HI"),
                   help="simple: controller 1 when the estimate is within [LO, HI] deg, else controller 2")


def _policy(args, mesh, meta=None):
    """--controller as a controller id, "random" or a policy object (policies.make_policy)."""
    from .analysis.policies import make_policy
    with blame("--controller/--sigma-n/--band", f"{args.controller}/{args.sigma_n:g}/{args.band[0]:g},{args.band[1]:g}"):
        return make_policy(args.controller, mesh, args.mu, args.sigma, args.sigma_n, args.band, meta)


def _config_help() -> str:
    from .analysis.config import names
    return ("a config of configs/ by name, " + ", ".join(names()) + " (c1, c2: scoped to controller 1 or 2; "
            "paper: the paper's recipe; ci: a small mesh in seconds), or a TOML file")


def _examples(*lines) -> str:
    return "example:\n" + "\n".join(f"  {line}" for line in lines) + f"\n\n{EXIT_CODES}"


def cmd_walk(args):
    from tqdm import tqdm

    from .control.params import CONTROLLERS
    from .sim.nominal import reference_guess

    _check_walk_args(args)
    terrain = _walk_terrain(args)
    controller = _walk_controller(args)
    walker, meshcat = _walk_engine(args)
    known = walker.controllers if getattr(args, "model", None) else CONTROLLERS
    x0 = reference_guess(known[controller if isinstance(controller, int) else getattr(controller, "start", 1)])
    bar = tqdm(total=args.steps, unit="step", desc=f"walk ({args.engine})", disable=not show_progress(args),
               file=sys.stderr)
    log = walker.walk(x0, args.steps, controller, terrain, args.seed, progress=lambda ev: bar.update(1))
    bar.close()
    written, notes = _write_walk(args, log, meshcat, x0, terrain)  # before printing: a closed pipe must not lose them
    s = log.summary()
    print(f"steps taken: {s['steps']} of {args.steps}"
          + (f"; FAILED at step {s['failed_at_step']}: {s['failure']}" if s["failure"] else "; no fall"))
    if s["steps"]:
        print(f"speed {s['speed_m_s']:.3f} m/s, period {s['period_s']:.3f} s")
        print("mean pre-impact q (deg): " + " ".join(f"{v:.2f}" for v in s["mean_pre_impact_q_deg"]))
        print("mean pre-impact qdot (deg/s): " + " ".join(f"{v:.2f}" for v in s["mean_pre_impact_qdot_deg_s"]))
    for line in notes:
        print(line)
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
    if args.mesh and args.controller != "optimal":
        raise CliError(f"--mesh {args.mesh}: only --controller optimal uses a mesh; drop --mesh")
    if args.controller == "optimal" and not (args.mesh and args.terrain == "slopes"):
        raise CliError("--controller optimal: needs --mesh MESH (the policy is computed on its chain) and --terrain "
                       "slopes (its --mu and --sigma are the question); or use --controller simple")
    if args.engine == "fast":
        used = [o for o, v in (("--html", args.html), ("--accuracy", args.accuracy)) if v]
        if used:
            raise CliError(f"{' and '.join(used)}: only --engine drake has an integrator and a playback; "
                           "use --engine drake, or drop the option")
    for option in ("json", "html"):
        if getattr(args, option):
            output_file(f"--{option}", getattr(args, option))
    if args.plots:
        output_dir("--plots", args.plots)


def _walk_controller(args):
    """--controller as an id, "random" or a policy object (simple, optimal: `analysis.policies`,
    which both walkers take as a `sim.policy.Chooser`)."""
    if args.controller == "random":
        return "random"
    if args.controller not in ("simple", "optimal"):
        return int(args.controller)
    mesh, meta = _load_checked_mesh(args.mesh, args, "--mesh") if args.controller == "optimal" else (None, None)
    return _policy(args, mesh, meta)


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
        return make_walker("fast", **_model_kw(args)), None
    from .sim.walker import WalkerOptions
    accuracy = 1e-4 if args.accuracy is None else args.accuracy
    with blame("--accuracy", accuracy):
        options = WalkerOptions(accuracy=accuracy, record_trajectory=bool(args.plots))
    meshcat = None
    if args.html:
        from .sim.playback import quiet_meshcat
        meshcat = quiet_meshcat()
    return make_walker("drake", options=options, meshcat=meshcat, **_model_kw(args)), meshcat


def _model_kw(args) -> dict:
    """{"model": spec} for the walkers when --model is given (else the literal model's defaults)."""
    model = _model_or_none(args)
    return {} if model is None else {"model": model}


def _write_walk(args, log, meshcat, x0, terrain) -> tuple[list, list]:
    """Write --json, --html and --plots; (the paths written, notes to print)."""
    written, notes = [], []
    if args.json:
        meta = {"controller": args.controller, "terrain": args.terrain, "seed": args.seed, "engine": args.engine}
        if args.controller == "simple":
            meta.update(sigma_n_deg=args.sigma_n, band_deg=list(args.band))
        if args.controller == "optimal":
            meta.update(sigma_n_deg=args.sigma_n, mesh=str(args.mesh))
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
        step_log, note = _fast_fig3_step(log, x0, terrain) if args.engine == "fast" else (None, "")
        written.extend(write_walk_plots(log, args.plots, step_log, note and RESIMULATED))
        notes += [note] if note else []
    return written, notes


RESIMULATED = "walked again on the Drake walker from the fast walk's pre-impact state"


def _fast_fig3_step(log, x0, terrain):
    """(one-step log with trajectory, note): the fast walk's middle step walked again on the
    Drake walker (`sim.resimulate`), for Fig. 3."""
    from .sim.resimulate import middle_step, resimulate_step
    k = middle_step(log)
    again = resimulate_step(log, x0, terrain, k)
    fast_end = next(r for r in log.records if r.index == k).x_end
    gap = float(np.abs(again.records[0].x_end - fast_end)[:5].max() * DEG)
    note = (f"Fig. 3: step {k} {RESIMULATED} (its end differs from the fast walk's by {gap:.2g} deg at most"
            + (f"; it FAILED there: {again.failure}" if again.failure else "") + ")")
    return again, note


def cmd_step(args):
    from tqdm import tqdm

    from .engines import step_rows
    from .fast.rows import read_rows, write_results
    from .fast.failures import failure_names

    results = output_file("--out", args.results, (".csv", ".npy"))
    X, controllers, slopes = read_rows(args.rows)
    bar = tqdm(total=len(X), unit="row", desc="rows (drake)", disable=args.engine == "fast" or not show_progress(args),
               file=sys.stderr)
    result = step_rows(args.engine, X, controllers, slopes, progress=bar.update, model=_model_or_none(args))
    bar.close()
    results.parent.mkdir(parents=True, exist_ok=True)
    write_results(results, result)
    names, counts = np.unique([failure_names()[c] for c in result.codes], return_counts=True)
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
    if not str(args.out).lower().endswith(".npz"):
        raise CliError(f"--out {args.out}: the mesh artifact is a .npz file (a numpy archive); "
                       f"give a name ending in .npz, e.g. {os.path.splitext(args.out)[0]}.npz")
    output_file("--out", args.out, (".npz",))
    output_dir("--out", f"{args.out}.ckpt")
    executor = make_executor(args.executor, args.workers, args.scheduler)
    try:
        result = build_mesh(config, args.out, executor, resume=args.resume, progress=show_progress(args),
                            model=_model_or_none(args))
    finally:
        executor.close()
    print(result.summary())
    print(f"wrote {result.path}")
    return 0


def cmd_mesh_info(args):
    from .analysis.artifact import load_mesh, mesh_model, question_model
    from .analysis.structure import format_table, quasi_2d_spread
    from .model.spec import load_model

    if args.mesh and args.mesh_option and args.mesh != args.mesh_option:
        raise CliError(f"--mesh {args.mesh_option}: give the mesh once, as MESH (got also {args.mesh})")
    path = args.mesh or args.mesh_option
    if not path:
        raise CliError("mesh-info needs MESH, a mesh artifact (.npz): fivelink mesh-info out/mesh_ci.npz")
    _check_mesh_file("MESH" if args.mesh else "--mesh", path)
    arrays, meta = load_mesh(path)
    built = mesh_model(meta) or load_model()
    if getattr(args, "model", None):
        with blame("--model", args.model):
            question_model(load_model_option(args), meta)
    names = meta["failure_names"]
    cause = arrays["cause"]
    codes, counts = np.unique(cause[cause > 0], return_counts=True)
    print(f"{path}: {len(arrays['P'])} points, {arrays['M'].shape[1]} columns, "
          f"{'closed' if meta['closed'] else 'NOT closed'}; points per iteration: "
          + " ".join(str(int(v)) for v in arrays["iter_points"]))
    print(f"model: {built.name} ({built.digest()})")
    print("failed transitions: " + (", ".join(f"{names[c]} {k}" for c, k in zip(codes, counts)) or "none"))
    if "borrowed_from" in arrays:
        borrowed = int(np.sum(arrays["borrowed_from"] >= 0))
        print(f"borrowed transitions (column selection, never stepped): {borrowed} of {cause.size} "
              f"({100 * borrowed / cause.size:.1f}%)")
    print("quasi-2-D structure (deg, deg/s): spread and residual after a quadratic fit over (q1, qd4)")
    print(format_table(quasi_2d_spread(arrays)))
    return 0


def _load_checked_mesh(path, args=None, option="MESH"):
    """The mesh's arrays and meta, checked against the code and its own model (the model file
    it records); with --model, that model must be the mesh's. `option` names the path in the
    error when the file is missing."""
    from .analysis.artifact import check_model_hash, load_mesh, mesh_model, question_model
    from .analysis.config import MeshConfig
    from .analysis.mesh import model_hash
    _check_mesh_file(option, path)
    arrays, meta = load_mesh(path, lazy=True)
    check_model_hash(path, meta, model_hash(MeshConfig(**meta["config"]), mesh_model(meta)))
    if args is not None and getattr(args, "model", None):
        with blame("--model", args.model):
            question_model(load_model_option(args), meta)
    return arrays, meta


MAKE_TARGETS = {"mesh": "make mesh", "mesh_c1": "make mesh-c1", "mesh_c2": "make mesh-c2",
                "mesh_paper": "make mesh-paper", "mesh_ci": "make demo"}


def _check_mesh_file(option, path):
    """A missing mesh file: say how to build it (the Makefile's target for out/mesh*.npz, and
    `fivelink mesh` with the config its name suggests)."""
    from pathlib import Path
    from .analysis.config import names
    p = Path(path)
    if p.exists():
        return
    stem = p.name[:-4] if p.name.endswith(".npz") else p.name
    config = stem[5:] if stem.startswith("mesh_") and stem[5:] in names() else "default"
    target = MAKE_TARGETS.get(stem) if os.path.normpath(p.parent) == "out" else None
    how = (f"`{target}` or " if target else "") + f"`fivelink mesh --config {config} --out {path}`"
    raise CliError(f"{option} {path}: does not exist; build it with {how} (see fivelink mesh --help)")


def _model_or_none(args):
    """--model's ModelSpec, or None when not given (the literal model)."""
    return load_model_option(args) if getattr(args, "model", None) else None


def _json_dump(obj):
    import json
    from .analysis.artifact import json_ready
    print(json.dumps(json_ready(obj)))


def cmd_analyze(args):
    from .analysis.analyze import analyze
    arrays, meta = _load_checked_mesh(args.mesh, args)
    r = analyze(arrays, meta, _policy(args, arrays, meta), args.mu, args.sigma, args.burn_in)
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
    print(f"lambda2 = {r['lambda2']:.6f}; eq. 15 expected steps 1/(1-lambda2) = {finite(r['steps_eq15'], '.4g', 'infinite')}")
    print(f"exact mean steps before failure: from the nominal state {finite(r['steps_exact_nominal'], '.4g', 'infinite')}, "
          f"from the quasi-stationary distribution {finite(r['steps_exact_qsd'], '.4g', 'infinite')} "
          f"(solved in {r['solve_s']:.2f} s)")
    residual = r["steps_residual"]
    print(f"exact mean residual life after {r['burn_in']} steps from the nominal state: "
          + (f"none: no life outlives the burn-in (the chain fails within {r['burn_in']} steps from the nominal state)"
             if math.isnan(residual) else finite(residual, ".4g", "infinite")))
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
    option = "--mesh" if args.mesh else "--discrete"
    arrays, meta = _load_checked_mesh(path, args, option) if path else (None, None)
    start, what = _start_states(args, arrays)
    executor = None
    if args.executor != "serial":
        from .analysis.executors import make_executor
        executor = make_executor(args.executor, args.workers, args.scheduler)
    try:
        run = mcm.run_question(_policy(args, arrays, meta), args.mu, args.sigma, args.lives, start=start, mesh=arrays,
                               meta=meta, chain=bool(args.mesh), check_liftoff=args.check_liftoff,
                               burn_in=args.burn_in, max_steps=args.max_steps, walkers=args.walkers,
                               seed=args.seed, progress=show_progress(args), executor=executor,
                               model=_model_or_none(args))
    finally:
        if executor is not None:
            executor.close()
    for w in run["warnings"]:
        print(f"fivelink: warning: {w}", file=sys.stderr)
    if args.json:
        _json_dump(run)
        return 0
    kind = "mesh chain (eq. 14)" if args.mesh else "full simulation" + (" on the mesh's slope columns" if path else "")
    print(f"{kind}: controller {args.controller}, slopes ~ N({args.mu:g}, {args.sigma:g}) deg, from {what}")
    # a chain life stopped in a state that cannot fail (analysis.montecarlo.chain_lives) makes the mean infinite
    stopped = bool(args.mesh) and not math.isfinite(run["mean"]) and not (
        run["failures"] == 0 and run["steps"] == run["lives"] * args.max_steps)
    print(f"{run['lives']} lives, {run['failures']} failed ({run['estimator']}): mean steps before failure "
          + _mean_text(run["mean"], run["ci95"], stopped, args) + f", median {run['median']:g}")
    if run["residual_lives"] == 0:
        print(f"mean residual life after {args.burn_in} steps: none: no life outlived the burn-in "
              f"(all {run['lives']} ended within {args.burn_in} steps"
              + (", or were stopped in states that cannot fail)" if stopped else ")"))
    else:
        print(f"mean residual life after {args.burn_in} steps: "
              + _mean_text(run["residual_mean"], run["residual_ci95"], stopped, args) + f", {run['residual_lives']} "
              + ("life" if run["residual_lives"] == 1 else "lives") + " outlived the burn-in")
    causes = {k: v for k, v in sorted(run["causes"].items()) if v}
    if causes:
        print("causes: " + ", ".join(f"{k} {v}" for k, v in causes.items()))
    rate = finite(run["steps_per_s"], ".0f", "")
    print(f"{run['steps']} steps in {run['wall_s']:.1f} s" + (f" ({rate} steps/s)" if rate else ""))
    return 0


def _mean_text(mean, ci95, stopped, args) -> str:
    """A Monte Carlo mean with its 95% interval, in words where it is unbounded or undefined;
    `stopped`: some chain lives were stopped in states from which failure is unreachable."""
    if not math.isfinite(mean):
        if stopped:
            return "infinite (some lives entered states of the chain from which failure is unreachable)"
        return f"unbounded (no life failed within --max-steps {args.max_steps:,})"
    lo, hi = ci95
    if math.isfinite(lo) and math.isfinite(hi):
        return f"{mean:.4g} (95% {lo:.4g}…{hi:.4g})"
    return f"{mean:.4g} (95% interval unbounded: too few lives or failures)"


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
    output_dir("--out", args.out)
    cases = _cases(args.cases)
    arrays, meta = _load_checked_mesh(args.mesh, args)
    for other in args.convergence:
        _check_mesh_file("--convergence", other)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    from .analysis.validation import load_truth
    truth = load_truth(args.truth) if args.truth else None
    rows = run_validation(arrays, meta, args.out, cases, budget_steps=args.budget, seed=args.seed,
                          continuous=not args.no_continuous, progress=show_progress(args), truth=truth)
    print((Path(args.out) / "validation.md").read_text())
    if args.convergence:
        import json
        from .analysis.validation import convergence, convergence_markdown, plot_convergence
        meshes = {p: _load_checked_mesh(p, option="--convergence") for p in [args.mesh, *args.convergence]}
        table = sorted(convergence(meshes, rows), key=lambda t: t["points"])
        (Path(args.out) / "convergence.json").write_text(json.dumps(table, indent=1))
        (Path(args.out) / "convergence.md").write_text(convergence_markdown(table))
        plot_convergence(table, Path(args.out) / "convergence.png")
        print(convergence_markdown(table))
    print(f"wrote {args.out}/validation.json, validation.md, validation.png ({len(rows)} cases)")
    return 0


def cmd_safety(args):
    from .analysis.safety import check_policy, safety_report
    if args.plots:
        output_dir("--plots", args.plots)
    arrays, meta = _load_checked_mesh(args.mesh, args)
    with blame("--bounds", " ".join(f"{v:g}" for v in args.bounds or ())):
        report = safety_report(arrays, args.bounds, args.margin)
    written = _safety_plots(args.plots, arrays, report) if args.plots else []
    for key, r in report["policies"].items():
        if args.simulate and r["bounds"] is not None:
            r["simulation"] = check_policy(arrays, meta, r["controllers"], r["bounds"], args.lives, args.steps, args.seed,
                                           args.margin)
    fell = any(sim["falls"] for r in report["policies"].values()
               for mode, sim in r.get("simulation", {}).items() if mode != "unsafe")
    if args.json:
        _json_dump(report)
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


UNSAFE_STEPS = 2  # analysis.safety.check_policy walks the unsafe points this many adversarial steps


def _lives(n: int) -> str:
    return f"{n} life" if n == 1 else f"{n} lives"


def _simulation_line(mode, sim, per_life) -> str:
    """One --simulate check: how many lives of how many steps, and at which step they fell."""
    fell = "; ".join(f"at step {k}: {_lives(v)}" for k, v in sorted(sim["fell_at_step"].items()))
    return (f"    simulation, {mode}: {_lives(sim['lives'])} of up to {per_life} steps ({sim['steps']} steps in all), "
            f"{sim['falls']} fell" + (f" ({fell})" if sim["falls"] else ""))


def _safety_plots(directory, arrays, report) -> list:
    from pathlib import Path
    from .plots.safety import write_safety_plots
    Path(directory).mkdir(parents=True, exist_ok=True)
    key = "switching" if "switching" in report["policies"] else next(iter(report["policies"]))
    r = report["policies"][key]
    safe = np.zeros(len(arrays["P"]), bool)
    safe[r["safe_points"]] = True
    bounds = "no safe set" if r["bounds"] is None else f"slopes {r['bounds'][0]:g}..{r['bounds'][1]:g} deg"
    return write_safety_plots(arrays["P"], safe, directory, f"{key}, {bounds}, {int(safe.sum())} safe points")


def _safety_line(key, r) -> str:
    name = "switching (any controller sequence)" if key == "switching" else f"controller {key}"
    fmt = lambda ab: "none" if ab is None else f"{ab[0]:g}..{ab[1]:g}"
    paper = f" (paper {fmt(r['paper_bounds'])})" if r.get("paper_bounds") else ""
    lev = r["unsafe_levels"]
    unsafe = (f"; unsafe {lev['unsafe']}: fail within 1 step {lev['1']}, within 2 {lev['1'] + lev['2']}"
              if lev else "")
    return (f"{name}: widest bounds {fmt(r['widest'])} deg{paper}; maximal "
            + ", ".join(fmt(ab) for ab in r["maximal"])
            + f"\n    for {fmt(r['bounds'])} deg: {r['safe_count']} safe points{unsafe}")


def cmd_report(args):
    from pathlib import Path
    from .report import build_report
    out = output_dir("--out", args.out)
    if args.validation and not (Path(args.validation) / "validation.json").is_file():
        raise CliError(f"--validation {args.validation}: no validation.json there; run `fivelink validate MESH --out DIR`")
    arrays, meta = _load_checked_mesh(args.mesh, args)
    s = np.unique(arrays["columns"][:, 1])
    mus = [float(m) for m in np.arange(-10, 10 + 1e-9, args.mu_step) if s[0] <= m <= s[-1]]
    if args.fidelity and not Path(args.fidelity).is_file():
        raise CliError(f"--fidelity {args.fidelity}: no such file; run `python scripts/fidelity.py --out DIR`")
    path = build_report(arrays, meta, out, Path(args.mesh).name, mus, not args.no_optimal, args.budget, args.seed,
                        args.validation, args.fidelity)
    print(f"wrote {path}")
    return 0


def main(argv=None) -> int:
    """Run one subcommand; the exit status (`cli_args.EXIT_CODES`)."""
    try:
        return _run(argv)
    except BrokenPipeError:  # the reader went away (`| head`): end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        _interrupted()
        return 130
    except (CliError, ValueError, OSError) as err:
        print(f"fivelink: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _interrupted():
    """`fivelink: interrupted` on a line of its own: open progress bars are closed (which ends
    their line) and, on a terminal, the echoed ^C is followed by a newline."""
    closed = 0
    tqdm = sys.modules.get("tqdm")
    if tqdm is not None:
        for bar in list(getattr(tqdm.tqdm, "_instances", ())):
            closed += not bar.disable
            try:
                bar.close()
            except Exception:  # a bar half torn down by the interrupt: its line is ended below
                closed = 0
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    fresh = "" if closed or not _isatty(sys.stderr) else "\n"
    print(f"{fresh}fivelink: interrupted", file=sys.stderr)


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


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
