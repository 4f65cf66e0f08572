"""Option definitions shared by the ``fivelink`` subcommands, and what they load.

One place for each option name and its meaning: MESH (a positional, the mesh artifact),
``--controller``/``--mu``/``--sigma`` (the question), the policies' ``--sigma-n``/``--band``,
``--model``, ``--seed``, ``--quiet``, ``--json``; and the loaders that turn them into objects
with one-line errors: `load_mesh` (checked against the code and its own model), `policy`,
`model_or_none`.
"""
from __future__ import annotations

import os
from pathlib import Path

from .args import EXIT_CODES, CliError, blame, integer, load_model_option, number

positive_int = integer(1)
nonnegative_int = integer(0)
finite_float = number()

POLICY_HELP = ("a controller id of the mesh, random, simple (the paper's switching on a noisy one-step "
               "slope estimate) or optimal (policy iteration on the mesh's chain)")
QUIET_HELP = "no progress bar (there is none unless stderr is a terminal)"
MAKE_TARGETS = {"mesh": "make mesh", "mesh_c1": "make mesh-c1", "mesh_c2": "make mesh-c2",
                "mesh_paper": "make mesh-paper", "mesh_ci": "make demo"}


def examples(*lines) -> str:
    """A subcommand's epilog: its examples and the exit status."""
    return "example:\n" + "\n".join(f"  {line}" for line in lines) + f"\n\n{EXIT_CODES}"


def add_mesh(parser):
    parser.add_argument("mesh", metavar="MESH", help="a mesh artifact (.npz) from `fivelink mesh`")


def add_quiet(parser):
    parser.add_argument("--quiet", action="store_true", help=QUIET_HELP)


def add_json(parser, what="print one JSON object instead of text"):
    parser.add_argument("--json", action="store_true", help=what)


def add_question(parser, extra=""):
    """--controller (with the policies' options), --mu, --sigma: the question `analyze` and
    `montecarlo` answer."""
    parser.add_argument("--controller", default="1", help=POLICY_HELP + extra)
    add_policy_options(parser)
    parser.add_argument("--mu", type=finite_float, default=0.0, help="mean per-step slope (deg, uphill > 0)")
    parser.add_argument("--sigma", type=finite_float, default=1.0, help="std of the per-step slope (deg, >= 0)")


def add_policy_options(p):
    from ..analysis.questions.policies import BAND, SIGMA_N
    p.add_argument("--sigma-n", type=number(0, 30, "deg"), default=SIGMA_N,
                   help="simple/optimal: std of the noise of the one-step slope estimate (deg)")
    p.add_argument("--band", nargs=2, type=finite_float, default=list(BAND), metavar=("LO", "HI"),
                   help="simple: controller 1 when the estimate is within [LO, HI] deg, else controller 2")


def add_executor(parser, default: str, help: str):
    parser.add_argument("--executor", default=default, choices=["serial", "process", "dask"], help=help)
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="processes of --executor process/dask (default: all cores)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="Dask scheduler address, e.g. tcp://HOST:8786 (--executor dask only)")


def policy(args, mesh=None):
    """--controller as a controller id, "random" or a policy object (`policies.make_policy`; the
    mesh's own when a `Mesh` is given)."""
    from ..analysis.questions.policies import make_policy
    with blame("--controller/--sigma-n/--band", f"{args.controller}/{args.sigma_n:g}/{args.band[0]:g},{args.band[1]:g}"):
        if mesh is None:
            return make_policy(args.controller, None, args.mu, args.sigma, args.sigma_n, args.band)
        return mesh.policy(args.controller, args.mu, args.sigma, args.sigma_n, args.band)


def model_or_none(args):
    """--model's ModelSpec, or None when not given (the literal model)."""
    return load_model_option(args) if getattr(args, "model", None) else None


def model_kw(args) -> dict:
    """{"model": spec} for the walkers when --model is given (else the literal model's defaults)."""
    model = model_or_none(args)
    return {} if model is None else {"model": model}


def load_mesh(path, args=None, option="MESH"):
    """The `Mesh` at `path`, checked against the code and its own model (the model file it
    records); with --model, that model must be the mesh's. `option` names the path in the error
    when the file is missing."""
    from ..analysis.questions.mesh import Mesh
    check_mesh_file(option, path)
    mesh = Mesh.load(path)
    if args is not None and getattr(args, "model", None):
        from ..analysis.mesh.artifact import question_model
        with blame("--model", args.model):
            question_model(load_model_option(args), mesh.meta)
    return mesh


def check_mesh_file(option, path):
    """A missing mesh file: say how to build it (the Makefile's target for out/mesh*.npz, and
    `fivelink mesh` with the config its name suggests)."""
    from ..analysis.mesh.config import names
    p = Path(path)
    if p.exists():
        return
    stem = p.name[:-4] if p.name.endswith(".npz") else p.name
    config = stem[5:] if stem.startswith("mesh_") and stem[5:] in names() else "default"
    target = MAKE_TARGETS.get(stem) if os.path.normpath(p.parent) == "out" else None
    how = (f"`{target}` or " if target else "") + f"`fivelink mesh --config {config} --out {path}`"
    raise CliError(f"{option} {path}: does not exist; build it with {how} (see fivelink mesh --help)")


def json_dump(obj):
    import json
    from ..analysis.mesh.artifact import json_ready
    print(json.dumps(json_ready(obj)))

