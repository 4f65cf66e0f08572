"""``fivelink montecarlo``: a question answered by full simulation (or by walking a mesh's chain)."""
from __future__ import annotations

import math
import sys

import numpy as np

from .args import CliError, finite, show_progress
from .gaps import add_gap_options
from .options import (add_json, add_question, add_quiet, controller_name, controller_spec, examples,
                      json_dump, load_mesh, nonnegative_int, policy, positive_int, question_model, question_set)
from .meshes import add_mesh
from .workers import add_executor, executor_of

DEG = 180 / math.pi


def add(sub):
    mc = sub.add_parser(
        "montecarlo", help="steps before failure by full simulation (or on a mesh's chain)",
        description="Mean steps before failure by full simulation with the compiled step map (or Drake's\n"
                    "compliant contact, --engine contact, the same lives and slope streams): every\n"
                    "life runs to its failure (or --max-steps, then an exponential estimator for the\n"
                    "censored lives is used and named). With MESH the slopes are drawn from the mesh's\n"
                    "columns and its failure set is used (like with like for `analyze`); MESH --chain walks\n"
                    "the mesh's chain instead (the mesh Monte Carlo of eq. 14).",
        epilog=examples("fivelink montecarlo --controller 2 --mu 5 --sigma 1 --lives 2000",
                         "fivelink montecarlo out/mesh.npz --controller 2 --mu 5 --sigma 1 --json",
                         "fivelink montecarlo out/mesh.npz --chain --controller 1 --mu 0 --sigma 3 --start qsd",
                         "fivelink montecarlo out/mesh.npz --controller simple --band -1 0 --mu 4 --sigma 2",
                         "fivelink montecarlo out/mesh.npz --controller 2 --gaps 0.1,0.3,0.9 --mu 0 --sigma 2",
                         "fivelink montecarlo --engine contact --controller 2 --mu 6 --sigma 1.5 --lives 100 "
                         "--checkpoint out/c2.ckpt.json"))
    add_mesh(mc, "simulate on its slope columns and failure set (eq. 14's slopes), or walk its chain (--chain)",
             aliases={"--discrete": {}, "--mesh": {"chain": True}})
    add_question(mc, " (optimal needs MESH)")
    add_gap_options(mc)
    mc.add_argument("--lives", type=positive_int, default=1000, help="lives, each run to failure")
    mc.add_argument("--start", default="nominal",
                    help="nominal, qsd (needs MESH), or a state: 10 comma-separated numbers, "
                         "q1..q5 (deg), qd1..qd5 (deg/s)")
    mc.add_argument("--burn-in", type=nonnegative_int, default=10, help="K: also report the mean residual life after K steps")
    mc.add_argument("--chain", action="store_true", help="walk MESH's chain instead of simulating (mesh Monte Carlo)")
    mc.add_argument("--check-liftoff", action="store_true",
                    help="also fail on no trailing-foot lift-off / a pulling stance foot (default: the mesh's setting)")
    mc.add_argument("--max-steps", type=positive_int, default=1_000_000, help="censor a life at this many steps")
    mc.add_argument("--walkers", type=positive_int, default=512, help="lives stepped together as one batch")
    mc.add_argument("--seed", type=nonnegative_int, default=0, help="life i draws from the generator [seed, i]")
    mc.add_argument("--engine", default="fast", choices=["drake", "fast", "contact"],
                    help="fast: the compiled rigid step map; contact: Drake's compliant contact (sim.contact), the "
                         "same lives and slope streams for the same seed, one life after another (a few steps per "
                         "CPU second), failures including slip; drake: the same on the reference Drake diagram")
    mc.add_argument("--checkpoint", default=None, metavar="FILE",
                    help="--engine contact or drake: keep every finished life in FILE (JSON) and resume from it")
    add_executor(mc, "serial", "serial: one process, all cores through the compiled map's threads; process/dask: "
                               "chunks of 256 lives as tasks (same result)")
    add_json(mc)
    add_quiet(mc)
    mc.set_defaults(func=run)


def _start_states(args, mesh):
    """(start: "nominal", "qsd" or a state in rad, rad/s; its description)."""
    if args.start == "nominal":
        return "nominal", "the nominal state"
    if args.start == "qsd":
        if mesh is None:
            raise CliError("--start qsd needs a mesh: fivelink montecarlo MESH --start qsd")
        return "qsd", "the chain's quasi-stationary distribution"
    try:
        vals = np.array([float(v) for v in args.start.split(",")])
    except ValueError:
        vals = np.zeros(0)
    if vals.shape != (10,) or not np.all(np.isfinite(vals)):
        raise CliError(f"--start must be nominal, qsd, or 10 comma-separated numbers (q1..q5 deg, "
                       f"qd1..qd5 deg/s); got {args.start!r}")
    from ..sim.plausible import walking_state_problem  # degrees typed as radians, or a typo
    problem = walking_state_problem(vals / DEG, question_model(args, mesh))
    if problem:
        raise CliError(f"--start {args.start}: {problem}")
    return vals / DEG, "the given state"


def run(args):
    from ..analysis.truth import montecarlo as mcm
    if args.chain and not args.mesh:
        raise CliError("--chain walks a mesh's chain: give the mesh, fivelink montecarlo MESH --chain")
    path = args.mesh
    mesh = load_mesh(path, args, "MESH") if path else None
    start, what = _start_states(args, mesh)
    _check_engine(args)
    with executor_of(args, serial=False) as executor:
        run = mcm.run_question(policy(args, mesh), args.mu, args.sigma, args.lives, start=start, mesh=mesh,
                               chain=args.chain, check_liftoff=args.check_liftoff,
                               burn_in=args.burn_in, max_steps=args.max_steps, walkers=args.walkers,
                               seed=args.seed, progress=show_progress(args), executor=executor,
                               model=question_model(args, mesh), controllers=question_set(args, mesh),
                               engine=args.engine, checkpoint=args.checkpoint)
    for w in run["warnings"]:
        print(f"fivelink: warning: {w}", file=sys.stderr)
    if args.json:
        json_dump(run)
        return 0
    kind = "mesh chain (eq. 14)" if args.chain else ("full simulation" + (f" ({args.engine} engine)" if args.engine != "fast"
                                                                          else "") + (" on the mesh's slope columns" if path else ""))
    name = controller_name(args, mesh)
    who = args.controller if name is None else f"{name} (id {controller_spec(args, mesh)})"
    print(f"{kind}: controller {who}, slopes ~ N({args.mu:g}, {args.sigma:g}) deg, from {what}")
    # a chain life stopped in a state that cannot fail (analysis.chain.lives.chain_lives) makes the mean infinite
    stopped = args.chain and not math.isfinite(run["mean"]) and not (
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
    if run.get("short_steps"):
        print(f"completed steps shorter than 10 cm (a stumbling walker's shuffles, counted): {run['short_steps']}")
    cot = run.get("mean_cost_of_transport", math.nan)
    if cot is not None and math.isfinite(cot):
        print(f"cost of transport of the distance walked: {cot:.3f}")
    rate = finite(run["steps_per_s"], ".0f", "")
    print(f"{run['steps']} steps in {run['wall_s']:.1f} s" + (f" ({rate} steps/s)" if rate else ""))
    return 0


def _check_engine(args):
    """--engine contact's and drake's refusals, one line each: what only the compiled map's Monte Carlo does."""
    if args.engine == "fast":
        if args.checkpoint:
            raise CliError("--checkpoint is for --engine contact's or drake's slow lives; the compiled map's run needs none")
        return
    refused = {"--chain": args.chain, "--check-liftoff (use a model file's failure set)": args.check_liftoff,
               f"--executor {args.executor} (its lives run one after another in this process)": args.executor != "serial",
               "--gaps (the footstep task is the rigid engines')": getattr(args, "gaps", None)}
    for option, given in refused.items():
        if given:
            raise CliError(f"--engine {args.engine} does not take {option}: drop it or use --engine fast")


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
