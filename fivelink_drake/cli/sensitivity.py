"""``fivelink sensitivity``: the elasticity of the mean life to model parameters (parsing and
printing only; the work is `analysis.truth.sensitivity`)."""
from __future__ import annotations

import sys

from .args import EXIT_CODES, CliError, blame, finite, integer, load_model_option, number, output_file
from .options import SIMPLE_HELP, add_json, add_question, controller_set, controller_spec, json_dump, policy

EPILOG = """\
examples:
  fivelink sensitivity --controller 1 --mu 0 --sigma 3 --param p_tip --rel 0.05 --lives 2000
  fivelink sensitivity --controller 2 --mu 4 --sigma 2 --param p_femur,m_torso,q5_ref --json
  fivelink sensitivity --controller 2 --mu 5 --sigma 1 --all --lives 500 --plot out/tornado.png

NAME is a field of the model file: Table I (m_torso m_femur m_tip I_torso I_femur I_tip l_torso
l_femur l_tip p_torso p_femur p_tip g; p_* from each link's proximal joint, the others held), mu_s,
Table II's gains tau_q2..tau_q5, k_q2..k_q5, alpha_q2..alpha_q5 (shared by the controllers),
Table III's q2_ref q3_ref q4_ref1 q4_ref2 q5_ref (deg, of --controller only) and torque_limit.

""" + EXIT_CODES + "\n"


def add(sub):
    p = sub.add_parser(
        "sensitivity", help="elasticity of the mean life to model parameters, by paired simulation",
        description="For each parameter p, simulate the mean steps before failure at p(1-R) and p(1+R)\n"
                    "(each variant from its own nominal state, the same slopes for life i in every variant)\n"
                    "and report the elasticity ln(N+/N-)/ln((1+R)/(1-R)) with a paired-bootstrap 95% interval.",
        epilog=EPILOG)
    add_question(p, " (optimal and footstep are not available: they need a mesh per variant)",
                 policies="a controller of --controllers (default: the model's own two), by id or name (e.g. 2, "
                          "c3), random or " + SIMPLE_HELP)
    p.add_argument("--param", metavar="NAME[,NAME...]", help="the parameters to perturb (see below)")
    p.add_argument("--all", action="store_true", help="every parameter that a relative change can move")
    p.add_argument("--rel", type=number(1e-4, 0.5), default=0.05, help="the relative change R")
    p.add_argument("--lives", type=integer(2), default=2000, help="lives per variant, each run to failure or --max-steps")
    p.add_argument("--max-steps", type=integer(1), default=100_000,
                   help="censor a life here (then the exponential MLE is used and named)")
    p.add_argument("--seed", type=integer(0), default=0, help="life i draws from the generator [seed, i] in every variant")
    p.add_argument("--plot", metavar="PNG", help="write the tornado plot here")
    add_json(p)
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)
    return p


def run(args):
    from ..analysis.truth import sensitivity as sens
    model = load_model_option(args)
    if args.controller == "optimal":
        raise CliError("--controller optimal: the optimal policy needs a mesh per variant; use 1, 2, random or simple")
    cset = controller_set(args, model)
    spec = controller_spec(args)
    names = _names(args, model, spec, cset)
    plot = output_file("--plot", args.plot, (".png",)) if args.plot else None
    controller = _controller(args, spec)
    say = None if args.quiet else (lambda text: print(f"fivelink sensitivity: {text} ({args.lives} lives)",
                                                      file=sys.stderr, flush=True))
    with blame("--param", ",".join(names)):
        result = sens.sensitivity(model, controller, args.mu, args.sigma, names, args.rel, args.lives,
                                  seed=args.seed, max_steps=args.max_steps, progress=say, controller_set=cset)
    if args.all:
        result["skipped"] = sens.all_parameters(model, spec, cset)[1]
    if plot:
        from ..plots.tornado import tornado
        plot.parent.mkdir(parents=True, exist_ok=True)
        tornado(result, plot)
    if args.json:
        json_dump(result)
    else:
        _print(result)
    if plot:
        print(f"wrote {plot}", file=sys.stderr)
    return 0


def _names(args, model, spec, cset):
    from ..analysis.truth.sensitivity import REFERENCES, all_parameters, perturbable
    from ..control.sets import is_model_set
    if bool(args.param) == bool(args.all):
        raise CliError("give --param NAME[,NAME...] or --all (one of the two)")
    if args.all:
        return all_parameters(model, spec, cset)[0]
    names = [n.strip() for n in args.param.split(",") if n.strip()]
    for name in names:
        with blame("--param", name):
            why = ("with --controllers the Table III references are the controller file's: edit the file instead"
                   if name in REFERENCES and not is_model_set(cset, model) else
                   perturbable(model, name, spec if spec.isdigit() else None))
        if why:
            raise CliError(f"--param {name}: {why}")
    return names


def _controller(args, spec):
    if spec in ("random",) or spec.isdigit():
        return spec
    return policy(args, None)


def _mean(value, q) -> str:
    return finite(value, ".4g", f"unbounded (no life failed within --max-steps {q.get('max_steps', 'N')})")


def _interval(ci) -> str:
    lo, hi = ci
    ok = finite(lo, "g", "") and finite(hi, "g", "")
    return f"95% {lo:.4g}…{hi:.4g}" if ok else "95% interval unbounded: too few failures"


def _print(result):
    q = result["question"]
    base = q["base"]
    print(f"controller {q['controller']}, slopes ~ N({q['mu_deg']:g}, {q['sigma_deg']:g}) deg, model {q['model']['name']} "
          f"({q['model']['digest']}), {q['lives']} lives per variant, R = {q['rel']:g}")
    if "error" in base:
        print(f"base model: {base['error']}")
    else:
        print(f"base mean steps before failure {_mean(base['mean'], q)} ({_interval(base['ci95'])}"
              f"{', %d censored' % base['censored'] if base['censored'] else ''})")
    print(f"{'parameter':<12} {'value':>10} {'mean -R':>10} {'mean +R':>10} {'elasticity':>11}  95% (paired bootstrap)")
    for name, e in result["parameters"].items():
        def m(side):
            entry = e[side]
            return f"{finite(entry['mean'], '10.4g', 'no fall'):>10}" if "mean" in entry else f"{'no gait':>10}"
        if e["elasticity"] is not None:
            lo, hi = e["elasticity_ci95"]
            el = (f"{finite(e['elasticity'], '11.3g', 'undefined'):>11}  "
                  + (f"{lo:.3g} … {hi:.3g}" if finite(lo, 'g', '') and finite(hi, 'g', '') else
                     "no interval (a variant's lives did not fail)"))
        else:
            el = f"{'-':>11}  " + "; ".join(e[s]["error"] for s in ("minus", "plus") if "error" in e[s])
        print(f"{name:<12} {e['value']:10.4g} {m('minus')} {m('plus')} {el}")
    if any(e.get(side, {}).get("mean") == float("inf") for e in result["parameters"].values()
           for side in ("minus", "plus")):
        print(f"no fall: no life of that variant failed within --max-steps {q.get('max_steps', 'N')}, so its mean is "
              "unbounded")
    if result.get("skipped"):
        print("skipped: " + "; ".join(f"{k} ({v})" for k, v in result["skipped"].items()))
