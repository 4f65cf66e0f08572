"""``fivelink walk``: walk the robot on the Drake diagram or the compiled engine; log, play
back and plot the walk (parsing and printing only; the walkers are `engines.make_walker`)."""
from __future__ import annotations

import math
import sys

import numpy as np

from .args import CliError, blame, integer, number, output_dir, output_file, show_progress
from .meshes import add_mesh
from .options import (add_policy_options, policy_defaults, add_quiet, controller_spec, examples, load_mesh, policy, question_ids,
                      walker_kw)

DEG = 180 / math.pi
MAX_WALK_STEPS = 1_000_000


def add(sub):
    from ..checks import ACCURACY_RANGE
    from ..model.terrain import CLIP_DEG

    walk = sub.add_parser(
        "walk", help="walk the robot and log, play back and plot the walk",
        description="Walk the robot from its reference pre-impact state, on the Drake diagram\n"
                    "(reference; playback and plots) or the compiled engine (fast; summary and JSON).",
        epilog=examples("fivelink walk --controller random --steps 8 --terrain sine "
                         "--log out/walk.json --html out/walk.html --plots out/plots",
                         "fivelink walk --engine fast --steps 1000 --terrain slopes --mu 0 --sigma 2 --seed 1 "
                         "--plots out/plots_fast",
                         "fivelink walk --engine fast --steps 1000 --terrain slopes --mu -2 --sigma 2 --controller simple",
                         "(each walks all its steps; rougher ground, e.g. --sigma 3 or --mu 4, ends in a fall, "
                         "exit status 1)"))
    walk.add_argument("--controller", default="1",
                      help="controller of Table II/III (1, 2), or of --controllers by id or name (e.g. c3); "
                           "'random': drawn uniformly each step (--seed); 'simple': "
                           "the paper's switching on a noisy estimate of each step's slope (--sigma-n, --band; "
                           "noise from --seed; over more than two controllers it needs MESH); 'optimal': policy "
                           "iteration on MESH's chain for --terrain slopes --mu --sigma")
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
    add_policy_options(walk)
    add_mesh(walk, "--controller optimal (or simple over more than two controllers) only: the mesh its policy "
                   "is computed on", aliases={"--mesh": {}})
    walk.add_argument("--json", action="store_true",
                      help="print the per-step log (degrees; schema fivelink-walk/1) on stdout instead of text, as "
                           "every command's --json (the former --json PATH still writes PATH, with a warning: use "
                           "--log PATH)")
    walk.add_argument("--log", metavar="PATH", help="write the per-step log (degrees; schema fivelink-walk/1) here")
    walk.add_argument("--html", metavar="PATH",
                      help="write a self-contained playback page here (open it in any browser; no server)")
    walk.add_argument("--plots", metavar="DIR",
                      help="write Fig. 3 (one step) and Fig. 4 (Poincare section) PNGs here; with --engine fast, "
                           "Fig. 4 is the fast walk's and Fig. 3 its middle step walked again on the Drake walker "
                           "(default accuracy, about a second) from the fast walk's pre-impact state")
    walk.add_argument("--engine", default="drake", choices=["drake", "fast", "contact"],
                      help="drake (reference, playback), fast (compiled; no --html/--accuracy) or contact "
                           "(Drake compliant contact, no impact map: docs/contact.md; no --accuracy)")
    add_quiet(walk)
    walk.set_defaults(func=run)


def run(args):
    from tqdm import tqdm

    from ..sim.nominal import reference_guess

    _check_walk_args(args)
    terrain = _walk_terrain(args)
    mesh = load_mesh(args.mesh, args, "MESH") if args.mesh else None
    controller = _walk_controller(args, mesh)
    walker, meshcat = _walk_engine(args, mesh)
    start = controller if isinstance(controller, int) else getattr(controller, "start", 1)
    x0 = reference_guess(walker.controllers[start])
    bar = tqdm(total=args.steps, unit="step", desc=f"walk ({args.engine})", disable=not show_progress(args),
               file=sys.stderr)
    log = walker.walk(x0, args.steps, controller, terrain, args.seed, progress=lambda ev: bar.update(1))
    bar.close()
    written, notes = _write_walk(args, log, meshcat, x0, terrain)  # before printing: a closed pipe must not lose them
    s = log.summary()
    if args.json:  # the log on stdout, alone: the notes and files written go to stderr
        print(log.to_json(**_log_meta(args)))
        for line in notes + [f"wrote {path}" for path in written]:
            print(line, file=sys.stderr)
        return 0 if not s["failure"] else 1
    print(f"steps taken: {s['steps']} of {args.steps}"
          + (f"; FAILED at step {s['failed_at_step']}: {s['failure']}" if s["failure"] else "; no fall"))
    if s["steps"]:
        print(f"speed {s['speed_m_s']:.3f} m/s, period {s['period_s']:.3f} s, "
              f"mean cost of transport {s['mean_cost_of_transport']:.3f}")
        print("mean pre-impact q (deg): " + " ".join(f"{v:.2f}" for v in s["mean_pre_impact_q_deg"]))
        print("mean pre-impact qdot (deg/s): " + " ".join(f"{v:.2f}" for v in s["mean_pre_impact_qdot_deg_s"]))
    for line in notes:
        print(line)
    for path in written:
        print(f"wrote {path}")
    return 0 if not s["failure"] else 1


def _json_convention(args):
    """--json prints on stdout (docs/cli.md, "Conventions"). The former ``--json PATH`` parses as
    --json and a MESH that is no mesh (.npz): it is ``--log PATH``, with one warning line."""
    if not (args.json and args.mesh) or str(args.mesh).endswith(".npz"):
        return
    if args.log:
        raise CliError(f"--json {args.mesh}: --json takes no file (it prints on stdout); the log file is --log "
                       f"{args.log}")
    print(f"fivelink: warning: walk --json PATH is deprecated: use --log {args.mesh} (--json alone prints the log "
          "on stdout, as every command's --json)", file=sys.stderr)
    args.log, args.mesh, args.json = args.mesh, None, False


def _check_walk_args(args):
    """Option combinations and output paths, before any simulation."""
    _json_convention(args)
    if args.terrain == "slopes":
        args.mu = 0.0 if args.mu is None else args.mu
        args.sigma = 1.0 if args.sigma is None else args.sigma
    else:
        given = [f"--{n} {getattr(args, n):g}" for n in ("mu", "sigma") if getattr(args, n) is not None]
        if given:
            raise CliError(f"{' '.join(given)}: only --terrain slopes has a slope distribution "
                           f"(--terrain {args.terrain} is fixed); drop the option or use --terrain slopes")
    if args.mesh and args.controller not in ("optimal", "simple"):
        raise CliError(f"MESH {args.mesh}: only --controller optimal (or simple) uses a mesh; drop it")
    if args.mesh and args.controller == "simple" and args.terrain != "slopes":
        raise CliError("--controller simple with MESH: the policy is chosen for --terrain slopes' --sigma; "
                       "use --terrain slopes")
    if args.controller == "optimal" and not (args.mesh and args.terrain == "slopes"):
        raise CliError("--controller optimal: needs MESH (the policy is computed on its chain) and --terrain "
                       "slopes (its --mu and --sigma are the question); or use --controller simple")
    if args.engine == "contact" and args.accuracy:
        raise CliError("--accuracy: --engine contact has a fixed time step (the model file's [contact] time_step_s); "
                       "drop the option")
    if args.engine == "fast":
        used = [o for o, v in (("--html", args.html), ("--accuracy", args.accuracy)) if v]
        if used:
            raise CliError(f"{' and '.join(used)}: only --engine drake has an integrator and a playback; "
                           "use --engine drake, or drop the option")
    for option, suffixes in (("log", ()), ("html", (".html", ".htm"))):
        if getattr(args, option):
            output_file(f"--{option}", getattr(args, option), suffixes)
    if args.plots:
        output_dir("--plots", args.plots)


def _walk_controller(args, mesh=None):
    """--controller as an id, "random" or a policy object (simple, optimal: `analysis.questions.policies`,
    which both walkers take as a `sim.policy.Chooser`)."""
    policy_defaults(args, args.controller if args.controller in ("random", "simple", "optimal") else "fixed")
    if args.controller == "random":
        return "random"
    if args.controller not in ("simple", "optimal"):
        spec = controller_spec(args)
        known = question_ids(args)
        if not spec.isdigit() or int(spec) not in known:
            raise CliError(f"--controller {args.controller!r}: choose one of {', '.join(map(str, known))}, random, "
                           "simple, optimal (or a controller of --controllers FILE by name or id)")
        return int(spec)
    return policy(args, mesh)


def _walk_terrain(args):
    from ..model.terrain import make_terrain
    if args.terrain != "slopes":
        return make_terrain(args.terrain)
    with blame("--mu/--sigma/--seed", f"{args.mu:g}/{args.sigma:g}/{args.seed}"):
        return make_terrain("slopes", mu=args.mu, sigma=args.sigma, seed=args.seed)


def _walk_engine(args, mesh=None):
    """(walker, meshcat or None) for --engine, --accuracy, --html and --plots; the controllers
    are MESH's set, else --controllers'."""
    from ..engines import make_walker
    if args.engine == "fast":
        return make_walker("fast", **walker_kw(args, mesh)), None
    meshcat = None
    if args.html:
        from ..sim.playback import quiet_meshcat
        meshcat = quiet_meshcat()
    if args.engine == "contact":
        return make_walker("contact", meshcat=meshcat, **walker_kw(args, mesh)), meshcat
    from ..sim.walker import WalkerOptions
    accuracy = 1e-4 if args.accuracy is None else args.accuracy
    with blame("--accuracy", accuracy):
        options = WalkerOptions(accuracy=accuracy, record_trajectory=bool(args.plots))
    return make_walker("drake", options=options, meshcat=meshcat, **walker_kw(args, mesh)), meshcat


def _log_meta(args) -> dict:
    """What the per-step log records of the walk's options."""
    meta = {"controller": args.controller, "terrain": args.terrain, "seed": args.seed, "engine": args.engine}
    if args.controller == "simple":
        meta.update(sigma_n_deg=args.sigma_n, band_deg=list(args.band))
    if args.controller == "optimal":
        meta.update(sigma_n_deg=args.sigma_n, mesh=str(args.mesh))
    if args.terrain == "slopes":
        meta.update(mu_deg=args.mu, sigma_deg=args.sigma)
    return meta


def _write_walk(args, log, meshcat, x0, terrain) -> tuple[list, list]:
    """Write --log, --html and --plots; (the paths written, notes to print)."""
    written, notes = [], []
    if args.log:
        path = output_file("--log", args.log)
        path.parent.mkdir(parents=True, exist_ok=True)
        log.to_json(path, **_log_meta(args))
        written.append(path)
    if args.html:
        from ..sim.playback import write_html
        written.append(write_html(meshcat, args.html, log, controller=args.controller, terrain=args.terrain))
    if args.plots:
        from ..plots.figures import write_walk_plots
        step_log, note = _fast_fig3_step(log, x0, terrain) if args.engine in ("fast", "contact") else (None, "")
        written.extend(write_walk_plots(log, args.plots, step_log, note and RESIMULATED))
        notes += [note] if note else []
    return written, notes


RESIMULATED = "walked again on the Drake walker from the fast walk's pre-impact state"


def _fast_fig3_step(log, x0, terrain):
    """(one-step log with trajectory, note): the fast walk's middle step walked again on the
    Drake walker (`sim.resimulate`), for Fig. 3."""
    from ..sim.resimulate import middle_step, resimulate_step
    k = middle_step(log)
    again = resimulate_step(log, x0, terrain, k)
    fast_end = next(r for r in log.records if r.index == k).x_end
    gap = float(np.abs(again.records[0].x_end - fast_end)[:5].max() * DEG)
    note = (f"Fig. 3: step {k} {RESIMULATED} (its end differs from the fast walk's by {gap:.2g} deg at most"
            + (f"; it FAILED there: {again.failure}" if again.failure else "") + ")")
    return again, note
