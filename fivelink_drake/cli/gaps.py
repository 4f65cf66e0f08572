"""The footstep task's options (``--gaps W,LO,HI``, ``--sigma-g S``) of ``analyze`` and
``montecarlo``, and the policy they make (`analysis.questions.footstep`)."""
from __future__ import annotations

import argparse

from .args import CliError, number

GAPS_HELP = ("the footstep task (docs/controllers.md): on every step a gap W m wide, its near edge uniform in "
             "LO..HI m ahead of the stance foot; a step that lands in it fails. With --controller footstep the "
             "controller whose step most likely lands clear (of the mesh's, or --among); with a controller id "
             "that controller under the gaps. Needs a mesh")


def gaps_type(text):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"--gaps is W,LO,HI in metres (e.g. 0.1,0.3,0.9), got {text!r}")
    return tuple(values)


def add_gap_options(parser):
    parser.add_argument("--gaps", type=gaps_type, default=None, metavar="W,LO,HI", help=GAPS_HELP)
    parser.add_argument("--sigma-g", type=number(0, 1, "m"), default=0.0,
                        help="with --gaps: std of the one-step estimate of the gap's near edge (m)")


def footstep_policy(args, mesh, controller_spec, among_ids):
    """The `Footstep` policy of --gaps on `mesh` (None without --gaps); one-line refusals."""
    gaps, controller = getattr(args, "gaps", None), str(getattr(args, "controller", ""))
    if gaps is None:
        if controller == "footstep":
            raise CliError("--controller footstep: give the gaps, --gaps W,LO,HI (m)")
        if getattr(args, "sigma_g", 0.0):
            raise CliError("--sigma-g: only with --gaps W,LO,HI")
        return None
    if mesh is None:
        raise CliError("--gaps: the footstep task is asked on a mesh (analyze MESH, montecarlo MESH [--chain])")
    from ..analysis.questions.footstep import Footstep, GapTask
    spec = controller if controller == "footstep" else controller_spec(args, mesh)
    if not (spec == "footstep" or spec.isdigit()):
        raise CliError(f"--gaps: choose --controller footstep or a controller of the mesh, not {spec}")
    among = among_ids(args, mesh, "optimal") if spec == "footstep" else (int(spec),)
    if spec.isdigit() and getattr(args, "among", None):
        raise CliError(f"--among: only with --controller footstep (or simple, optimal), not {spec}")
    try:
        return Footstep(mesh, GapTask(*gaps, args.sigma_g), args.mu, args.sigma, among)
    except ValueError as err:
        raise CliError(f"--gaps {','.join(f'{v:g}' for v in gaps)}: {err}") from None
