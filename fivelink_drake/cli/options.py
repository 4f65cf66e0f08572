"""Option definitions shared by the ``fivelink`` subcommands, and what they load.

One place for each option name and its meaning (MESH, the positional mesh, is `meshes`):
``--controller``/``--mu``/``--sigma`` (the question), the policies' ``--sigma-n``/``--band``,
``--model``, ``--controllers`` (every command, `add_controllers_option`), ``--seed``,
``--quiet``, ``--json``; and the loaders that turn them into objects with one-line errors:
`load_mesh` (checked against the code, its own model and its controller set), `policy`,
`controller_spec`, `controller_set`, `question_model`, `question_set`. The model is always a
`model.spec.ModelSpec` and the set a `control.sets.ControllerSet` (the model's own when
--controllers is not given), resolved here once and passed down.
"""
from __future__ import annotations

import argparse

from .args import EXIT_CODES, CliError, blame, integer, load_model_option, number
from .meshes import check_mesh_file  # noqa: F401 (mesh, validate)

positive_int = integer(1)
nonnegative_int = integer(0)
finite_float = number()

SIMPLE_HELP = ("simple (the paper's switching on a noisy one-step slope estimate; over more than two controllers "
               "the best fixed controller for the estimate)")
POLICY_HELP = ("a controller of the mesh or of --controllers, by id or name (e.g. 2, c3), random, " + SIMPLE_HELP +
               ", optimal (policy iteration on the mesh's chain) or footstep (--gaps)")
CONTROLLERS_HELP = ("controller-set file: a name in configs/controllers/ ({names}) or a path to a .toml "
                    "(docs/controllers.md); every controller must walk on level ground (default: the mesh's "
                    "set for a mesh command, else the model's own two controllers, = paper)")
POLICY_NAMES = ("random", "simple", "optimal", "footstep")  # footstep: with --gaps (`gaps`)
QUIET_HELP = "no progress on stderr (else: a bar on a terminal, a plain line every ~10 s into a log or a pipe)"


def examples(*lines) -> str:
    """A subcommand's epilog: its examples and the exit status."""
    return "example:\n" + "\n".join(f"  {line}" for line in lines) + f"\n\n{EXIT_CODES}"


def add_quiet(parser):
    parser.add_argument("--quiet", action="store_true", help=QUIET_HELP)


def add_json(parser, what="print one JSON object instead of text"):
    parser.add_argument("--json", action="store_true", help=what)


def add_question(parser, extra="", policies=POLICY_HELP):
    """--controller (with the policies' options), --mu, --sigma: the question `analyze` and
    `montecarlo` answer (`policies`: the help of --controller, without a mesh: `sensitivity`)."""
    parser.add_argument("--controller", default="1", help=policies + extra)
    add_policy_options(parser)
    from ..model.terrain import CLIP_DEG
    parser.add_argument("--mu", type=number(-CLIP_DEG, CLIP_DEG, "deg"), default=0.0,
                        help=f"mean per-step slope (deg, uphill > 0, within ±{CLIP_DEG:g})")
    parser.add_argument("--sigma", type=number(0, CLIP_DEG, "deg"), default=1.0, help="std of the per-step slope (deg, >= 0)")


def add_policy_options(p):
    from ..analysis.questions.policies import BAND, SIGMA_N
    p.add_argument("--sigma-n", type=number(0, 30, "deg"), default=None,
                   help=f"simple/optimal only: std of the noise of the one-step slope estimate (deg; default {SIGMA_N:g})")
    p.add_argument("--band", nargs=2, type=finite_float, default=None, metavar=("LO", "HI"),
                   help="simple only: controller 1 when the estimate is within [LO, HI] deg, else controller 2 "
                        f"(default {BAND[0]:g} {BAND[1]:g})")
    p.add_argument("--among", default=None, metavar="C1,C2,...",
                   help="simple/optimal on a mesh: choose only among these controllers (ids or names, two or more; "
                        "default: every controller of the mesh); simple is then the best fixed controller for the "
                        "estimated slope among them")


def policy(args, mesh=None):
    """--controller as a controller id, "random" or a policy object (`policies.make_policy`; the
    mesh's own when a `Mesh` is given); a name is resolved in the controller set (`controller_spec`)."""
    from ..analysis.questions.policies import make_policy
    from .gaps import footstep_policy
    policy_defaults(args, controller_spec(args, mesh))
    gaps = footstep_policy(args, mesh, controller_spec, among_ids)
    if gaps is not None:
        return gaps
    spec = controller_spec(args, mesh)
    if spec == "simple" and mesh is None and not own_set(args):
        cset = question_set(args)  # the band policy is the paper's pair's; a set's is `policies.BestFixed`
        raise CliError(f"--controller simple: over the {len(cset)} controllers of set {cset.name} it is the best "
                       "fixed controller for the estimated slope, chosen on a mesh's chain: give a mesh "
                       "(montecarlo MESH, walk MESH) or choose a controller")
    among = among_ids(args, mesh, spec)
    with blame("--controller/--sigma-n/--band", f"{args.controller}/{args.sigma_n:g}/{args.band[0]:g},{args.band[1]:g}"):
        if mesh is None:
            return make_policy(spec, None, args.mu, args.sigma, args.sigma_n, args.band)
        return mesh.policy(spec, args.mu, args.sigma, args.sigma_n, args.band, among)


def policy_defaults(args, spec):
    """--sigma-n and --band: refused where the policy does not use them (a fixed controller, random;
    --band: all but simple), else their defaults filled in."""
    from ..analysis.questions.policies import BAND, SIGMA_N
    if getattr(args, "_policy_checked", False):  # checked once (walk checks before it builds the policy)
        return
    args._policy_checked = True
    uses = {"--sigma-n": ("simple", "optimal"), "--band": ("simple",)}
    for option, value in (("--sigma-n", args.sigma_n), ("--band", args.band)):
        if value is not None and spec not in uses[option]:
            shown = " ".join(f"{v:g}" for v in value) if isinstance(value, list) else f"{value:g}"
            raise CliError(f"{option} {shown}: only --controller {' or '.join(uses[option])} uses it "
                           f"(--controller {args.controller} does not); drop {option}")
    args.sigma_n = SIGMA_N if args.sigma_n is None else args.sigma_n
    args.band = list(BAND) if args.band is None else args.band


def among_ids(args, mesh, spec):
    """--among as two or more distinct controller ids of the mesh (None when not given), each
    resolved like --controller; only with a mesh and the simple or optimal policy."""
    text = getattr(args, "among", None)
    if text is None:
        return None
    if spec not in ("simple", "optimal") or mesh is None:
        raise CliError(f"--among {text}: only for --controller simple or optimal on a mesh (analyze MESH, ...)")
    ids = set()
    for name in [t.strip() for t in text.split(",") if t.strip()]:
        try:
            cid = controller_spec(argparse.Namespace(controller=name, controllers=None), mesh)
        except CliError:
            cid = ""
        if not cid.isdigit() or int(cid) not in mesh.controllers:
            known = ", ".join(f"{c} = {mesh.controller_name(c)}" for c in mesh.controllers)
            raise CliError(f"--among {text}: {name} is not a controller of the mesh ({known})")
        ids.add(int(cid))
    if len(ids) < 2:
        raise CliError(f"--among {text}: a switching policy needs two or more distinct controllers")
    return tuple(sorted(ids))


def controller_spec(args, mesh=None) -> str:
    """--controller as "random", "simple", "optimal" or a controller id (digits): a name (or id)
    is resolved in the mesh's controller set, else in --controllers' set; in the model's own set,
    ``cN`` names controller N (an id is passed on as given and checked where it is used)."""
    text = str(args.controller)
    if text in POLICY_NAMES:
        return text
    if own_set(args, mesh):
        return text[1:] if text[:1] == "c" and text[1:].isdigit() else text
    from ..control.sets import ControllerSetError
    try:
        return str(question_set(args, mesh).resolve(text))
    except ControllerSetError as err:
        raise CliError(f"--controller {text}: {err}; or random, simple, optimal") from None


def controller_name(args, mesh=None, cid=None):
    """The name of controller id `cid` (default: --controller's) in the question's set, or None
    when that set is the model's own (its controllers are named by id) or the choice is a policy."""
    spec = controller_spec(args, mesh) if cid is None else str(cid)
    return None if own_set(args, mesh) or not spec.isdigit() else question_set(args, mesh).name_of(int(spec))


def question_ids(args, mesh=None) -> tuple:
    """The ids a command may name: the mesh's, else those of --controllers' set or the model's own (1..K)."""
    if mesh is not None:
        return tuple(mesh.controllers)
    return tuple(range(1, len(question_set(args)) + 1))


def add_controllers_option(parser):
    """--controllers FILE|NAME: the controller set every simulation and mesh of the command uses."""
    from ..control.sets import available_controller_sets
    parser.add_argument("--controllers", default=None, metavar="FILE|NAME",
                        help=CONTROLLERS_HELP.format(names=", ".join(available_controller_sets())))


def controller_set(args, model):
    """--controllers' `ControllerSet`, read under `model` (a ModelSpec) and checked to walk on
    level ground (`gaits.load_walking_set`), or the model's own set when not given
    (`control.sets.model_controllers`). A bad file, or a controller that cannot walk: CliError of
    one line (the message names the file)."""
    from ..control.sets import ControllerSetError, model_controllers
    name = getattr(args, "controllers", None)
    if not name:
        return model_controllers(model)
    key = (name, model.digest())
    cached = getattr(args, "_controller_set", None)
    if cached is not None and cached[0] == key:
        return cached[1]
    from ..gaits import load_walking_set
    try:
        cset, _ = load_walking_set(name, model=model)
    except ControllerSetError as err:
        raise CliError(str(err)) from None
    args._controller_set = (key, cset)
    return cset


def question_model(args, mesh=None):
    """The question's `ModelSpec`: the mesh's (`load_mesh` checked --model against it), else
    --model's (the literal model when not given)."""
    return mesh.model if mesh is not None else load_model_option(args)


def question_set(args, mesh=None):
    """The question's `ControllerSet`: the mesh's (`load_mesh` checked --controllers against it),
    else --controllers' read under --model (the model's own when not given)."""
    return mesh.controller_set if mesh is not None else controller_set(args, load_model_option(args))


def own_set(args, mesh=None) -> bool:
    """Whether the question's set is its model's own (`control.sets.is_model_set`): its controllers
    are then named by id and answers name no set."""
    if mesh is not None:
        return mesh.own_controllers
    from ..control.sets import is_model_set
    return is_model_set(question_set(args), question_model(args))


def walker_kw(args, mesh=None) -> dict:
    """{"model": ..., "controllers": ...} for `engines.make_walker`: the question's model and set."""
    return {"model": question_model(args, mesh), "controllers": question_set(args, mesh)}


def load_mesh(path, args=None, option="MESH"):
    """The `Mesh` at `path`, checked against the code, its own model (the model file it records)
    and its controller set; with --model, that model must be the mesh's, and with --controllers
    that set (read under the mesh's model). `option` names the path in the error when the file
    is missing."""
    from ..analysis.questions.mesh import Mesh
    check_mesh_file(option, path)
    mesh = Mesh.load(path)
    if args is not None and getattr(args, "model", None):
        from ..analysis.mesh.artifact import check_mesh_model
        with blame("--model", args.model):
            check_mesh_model(load_model_option(args), mesh.meta)
    if args is not None and getattr(args, "controllers", None):
        from ..analysis.mesh.artifact import check_mesh_controllers
        cset = controller_set(args, mesh.model)
        with blame("--controllers", args.controllers):
            check_mesh_controllers(cset, mesh.meta)
    return mesh


def json_dump(obj):
    import json
    from ..analysis.mesh.artifact import json_ready
    print(json.dumps(json_ready(obj)))

