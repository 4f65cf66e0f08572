"""The mesh a command reads: always the positional ``MESH`` (docs/cli.md, "Conventions").

Required where the command needs a mesh (analyze, safety, report, validate, mesh-info),
optional (``[MESH]``) where it changes what the command does (walk: the mesh its optimal or
set-wide simple policy is computed on; montecarlo: simulate on the mesh's slope columns and
failure set, or walk its chain with ``--chain``). The former spellings (``walk --mesh``,
``montecarlo --discrete``/``--mesh``, ``mesh-info --mesh``) are hidden, deprecated aliases:
`resolve_aliases` (run by `cli.main` on every command) moves them to ``args.mesh`` with one
warning line.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .args import CliError

MESH_HELP = "a mesh artifact (.npz) from `fivelink mesh`"
MAKE_TARGETS = {"mesh": "make mesh", "mesh_ci": "make demo", **{f"mesh_{n}": f"make mesh-{n}" for n in
                                                                ("c1", "c2", "paper", "family4", "family8")}}


def add_mesh(parser, optional: str | None = None, aliases: dict | None = None):
    """The positional MESH (`optional`: the words saying what giving it does; then it may be
    left out). `aliases`: {former option: {attribute: value it also sets}}."""
    if optional is None and not aliases:
        parser.add_argument("mesh", metavar="MESH", help=MESH_HELP)
    else:  # with aliases, argparse must not require it: `resolve_aliases` checks it is there
        parser.add_argument("mesh", nargs="?", metavar="MESH", help=MESH_HELP + (f": {optional}" if optional else ""))
    for option in aliases or {}:
        parser.add_argument(option, dest="mesh_alias", metavar="MESH", type=lambda v, o=option: (o, v),
                            help=argparse.SUPPRESS)
    parser.set_defaults(mesh_alias=None, _mesh_alias_sets=dict(aliases or {}), _mesh_required=optional is None)


def resolve_aliases(args):
    """A former spelling of the mesh (``--discrete MESH``...) moved to ``args.mesh``, with one
    warning line on stderr; CliError when the mesh is given twice."""
    alias = getattr(args, "mesh_alias", None)
    if not alias:
        if getattr(args, "_mesh_required", False) and not args.mesh:
            raise CliError(f"{args.command} needs MESH, {MESH_HELP}: fivelink {args.command} out/mesh_ci.npz")
        return
    option, path = alias
    if getattr(args, "mesh", None) and args.mesh != path:
        raise CliError(f"{option} {path}: give the mesh once, as the positional MESH (got also {args.mesh})")
    args.mesh = path
    for name, value in args._mesh_alias_sets.get(option, {}).items():
        setattr(args, name, value)
    sets = "".join(f" --{k.replace('_', '-')}" for k in args._mesh_alias_sets.get(option, {}))
    print(f"fivelink: warning: {option} MESH is deprecated: give the mesh as the positional MESH{sets} "
          f"(fivelink {args.command} MESH{sets} ...)", file=sys.stderr)


def check_mesh_file(option, path):
    """A missing mesh file: say how to build it (out/mesh*.npz's make target; `fivelink mesh`, the config named)."""
    from ..analysis.mesh.config import names
    p = Path(path)
    if p.is_dir():
        raise CliError(f"{option} {path}: is a directory; give a mesh file (.npz), e.g. {p / 'mesh.npz'}")
    if p.exists():
        return
    stem = p.name[:-4] if p.name.endswith(".npz") else p.name
    config = stem[5:] if stem.startswith("mesh_") and stem[5:] in names() else "default"
    target = MAKE_TARGETS.get(stem) if os.path.normpath(p.parent) == "out" else None
    how = (f"`{target}` or " if target else "") + f"`fivelink mesh --config {config} --out {path}`"
    raise CliError(f"{option} {path}: does not exist; build it with {how} (see fivelink mesh --help)")
