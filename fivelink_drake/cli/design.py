"""``fivelink design``: CMA-ES over a controller's references and gains (`analysis.design`)."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from .args import CliError, finite, load_model_option
from .options import add_json, add_quiet, examples, nonnegative_int, positive_int
from .workers import add_executor


def _terrain(text):
    from ..analysis.design.objective import WeightedTerrain
    try:
        w, mu, sigma = (float(v) for v in text.split(":"))
    except ValueError:
        raise CliError(f"--terrain {text!r}: give WEIGHT:MU:SIGMA (deg), e.g. 0.5:4:2") from None
    if not (w > 0 and math.isfinite(mu) and sigma >= 0 and math.isfinite(sigma)):
        raise CliError(f"--terrain {text!r}: the weight must be > 0, mu finite and sigma >= 0 (deg)")
    return WeightedTerrain(mu, sigma, w)


def _fraction(text):
    v = float(text)
    if not 0 <= v < 0.5:
        raise ValueError
    return v


def _nonnegative(text):
    v = float(text)
    if not (v >= 0 and math.isfinite(v)):
        raise ValueError
    return v


def add(sub):
    p = sub.add_parser(
        "design", help="design a controller's references and gains by CMA-ES for steps before failure",
        description="CMA-ES (the cma package) over a controller's five references and twelve gains (or\n"
                    "--params) in a normalized box (docs/design.md gives the bounds), maximizing the mean\n"
                    "steps before failure on a terrain under a model. A candidate whose level-ground gait\n"
                    "is missing or breaks the model's limits scores below every walking one, graded by how\n"
                    "far it misses. Each candidate walks --lives lives capped at --horizon steps from its\n"
                    "own nominal state, all candidates of a generation on the same slopes; the score is the\n"
                    "geometric MLE T/(F+1). A checkpoint is written every generation (--resume). The winner\n"
                    "is re-measured on fresh seeds (--remeasure-lives) and written as a controller-set file.",
        epilog=examples("fivelink design --model limits --mu 0 --sigma 2 --name level --out out/design/level.toml",
                        "fivelink design --model limits --mu 0 --sigma 2 --name level --out out/design/level.toml --resume",
                        "fivelink design --model limits --terrain 0.5:4:2 --terrain 0.5:-4:1.5 --params references"))
    p.add_argument("--mu", type=float, default=0.0, help="mean slope (deg)")
    p.add_argument("--sigma", type=float, default=2.0, help="slope standard deviation (deg)")
    p.add_argument("--terrain", action="append", metavar="W:MU:SIGMA",
                   help="a weighted terrain (deg), repeatable; replaces --mu/--sigma")
    p.add_argument("--start", default="1", help="the start controller: a name or id of --controllers "
                                                "(default set: the model's Table III)")
    p.add_argument("--params", default="all", help="searched parameters: all, references, gains, tau, k, alpha, "
                                                   "or names such as q2_ref,k_q3")
    p.add_argument("--name", default="designed", help="the designed controller's name")
    p.add_argument("--popsize", type=positive_int, default=12, help="candidates per generation (CMA's lambda)")
    p.add_argument("--generations", type=positive_int, default=40, help="generations")
    p.add_argument("--lives", type=positive_int, default=16, help="lives per candidate and terrain")
    p.add_argument("--horizon", type=positive_int, default=200, help="cap of a candidate's life (steps)")
    p.add_argument("--sigma0", type=float, default=0.06, help="CMA's initial step size (box units, 0..1)")
    p.add_argument("--margin", type=_fraction, default=0.03,
                   help="admissibility margin: the nominal step within (1 - margin) of the torque and friction limits")
    p.add_argument("--impact-margin", type=_fraction, default=None,
                   help="the nominal impact impulse's |Pt/Pn| within (1 - this) of the friction limit (default --margin)")
    p.add_argument("--cot-weight", type=_nonnegative, default=0.0, metavar="W",
                   help="weigh the nominal step's cost of transport c: score = life score / (1 + W c) "
                        "(docs/design.md; 0: the life score alone)")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="seeds CMA and the slopes")
    p.add_argument("--out", default=None, help="the output controller-set file (default out/design/NAME.toml)")
    p.add_argument("--checkpoint", default=None, help="checkpoint file (default OUT with .ckpt)")
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint")
    p.add_argument("--figure", default=None, help="convergence figure (default OUT with .png; 'none': no figure)")
    p.add_argument("--remeasure-lives", type=nonnegative_int, default=1000,
                   help="lives of the winner's re-measure on fresh seeds (0: none)")
    p.add_argument("--remeasure-cap", type=positive_int, default=5000,
                   help="cap of a re-measured life (steps; censored lives enter the geometric MLE)")
    add_executor(p, "process", "where candidates run: serial (this process), process, dask (same result)")
    add_json(p, "print the result as one JSON object")
    add_quiet(p)
    p.set_defaults(func=run)


def _start(args, model):
    """(ControllerSet to start from, its description)."""
    from ..control.sets import controller_set_from_data, load_controller_set
    if args.controllers:
        cset = load_controller_set(args.controllers, model=model)
    else:
        cset = controller_set_from_data({"name": model.name, "controllers": {
            f"c{c}": dict(r) for c, r in sorted(model.table_iii.items())}}, f"model {model.name}", model)
    return cset


def run(args):
    from ..analysis.design import output, search, space
    from ..analysis.design.checkpoint import CheckpointError
    from ..analysis.design.objective import WeightedTerrain
    from ..analysis.mesh.executors import make_executor
    model = load_model_option(args)
    if not (0 < args.sigma0 <= 1):
        raise CliError(f"--sigma0 {args.sigma0}: must lie in (0, 1] (box units)")
    terrains = tuple(_terrain(t) for t in args.terrain) if args.terrain else (WeightedTerrain(args.mu, args.sigma),)
    if not args.terrain and not (math.isfinite(args.mu) and math.isfinite(args.sigma) and args.sigma >= 0):
        raise CliError("--mu must be finite and --sigma >= 0 (deg)")
    from ..control.sets import ControllerSetError
    try:
        params = space.parse_params(args.params)
        cset = _start(args, model)
        box, u0 = space.start_box(cset, args.start, params)
    except (space.DesignError, ControllerSetError) as err:
        raise CliError(str(err)) from None
    if len(params) < 2:
        raise CliError("--params: CMA-ES needs at least 2 parameters")
    out = Path(args.out or f"out/design/{args.name}.toml")
    ckpt = Path(args.checkpoint) if args.checkpoint else out.with_suffix(".ckpt")
    start = f"{cset.name}:{cset.name_of(cset.resolve(args.start))}"
    config = search.DesignConfig(name=args.name, params=params, terrains=terrains, lives=args.lives,
                                 horizon=args.horizon, popsize=args.popsize, generations=args.generations,
                                 sigma0=args.sigma0, seed=args.seed, margin=args.margin,
                                 cot_weight=args.cot_weight, impact_margin=args.impact_margin)
    executor = make_executor(args.executor, args.workers, args.scheduler)
    try:
        try:
            state = search.design(box, u0, model, config, executor, ckpt, args.resume, progress=not args.quiet)
        except CheckpointError as err:
            raise CliError(str(err)) from None
        best, remeasured = state["best"], []
        if best["lives"] is None:
            print(f"fivelink design: no admissible candidate found; the best misses by {-best['score']:.4g} "
                  f"({best['check']['reason']})", file=sys.stderr)
        elif args.remeasure_lives:
            show = not args.quiet and sys.stderr.isatty()
            remeasured = search.remeasure(best, model, config, args.remeasure_lives, args.remeasure_cap, executor, show)
    finally:
        executor.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(output.design_toml(state, model, config, start, remeasured))
    result = {"out": str(out), "checkpoint": str(ckpt), "best": {k: best[k] for k in ("score", "entry", "generation")},
              "nominal": best["check"]["diagnostics"], "reason": best["check"]["reason"],
              "history": state["history"], "remeasured": remeasured, "config": config.record(),
              "model": model.summary()}
    Path(out.with_suffix(".json")).write_text(json.dumps(result | {"evaluated": state["evaluated"]}, indent=1))
    if args.figure != "none":
        from ..plots.design import design_figure
        result["figure"] = design_figure(state, args.figure or out.with_suffix(".png"), config.name)
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    print(f"designed {config.name!r}: {out} (search best {finite(best['score'], '.5g')}, "
          f"generation {best['generation'] + 1}; {best['check']['reason']})")
    for r in remeasured:
        print(f"  re-measured on fresh seeds, {r['terrain']} deg: mean life {finite(r['mean'], '.5g', 'unbounded')} "
              f"steps, 95% [{finite(r['ci95'][0], '.5g')}, {finite(r['ci95'][1], '.5g', 'inf')}] "
              f"({r['lives']} lives capped at {r['cap']}, {r['failures']} failures, {r['estimator']})")
    return 0
