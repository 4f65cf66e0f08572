"""``fivelink mesh`` (grow a mesh of the reachable pre-impact states) and ``fivelink
mesh-info`` (its size, closure, failures, model and quasi-2-D structure)."""
from __future__ import annotations

import argparse
import os

import numpy as np

from .args import CliError, blame, load_model_option, output_dir, output_file, show_progress
from .options import add_quiet, check_mesh_file, controller_set, examples


def config_help() -> str:
    from ..analysis.mesh.config import names
    return ("a config of configs/ by name, " + ", ".join(names()) + " (c1, c2: scoped to controller 1 or 2; "
            "paper: the paper's recipe; ci: a small mesh in seconds), or a TOML file")
from .meshes import add_mesh
from .workers import add_executor, executor_of


def add(sub):
    mesh = sub.add_parser(
        "mesh", help="mesh the reachable pre-impact states (Section IV-B)",
        description="Mesh the reachable pre-impact states into the Markov chain of Section IV-B;\n"
                    "checkpointed, so an interrupted run continues with --resume.",
        epilog=examples("fivelink mesh --config ci --out out/mesh_ci.npz --executor serial",
                         "fivelink mesh --config paper --out out/mesh_paper.npz --resume",
                         "fivelink mesh --config ci --controllers family4 --out out/mesh_ci4.npz --executor serial",
                         "(with --controllers, a config naming controllers [1, 2], as the shipped two-controller "
                         "configs do, meshes every controller of the set; any other list is a subset by id)"))
    mesh.add_argument("--out", required=True, metavar="FILE", help="the mesh artifact (.npz); checkpoints go to FILE.ckpt/")
    mesh.add_argument("--config", default="default", help=config_help())
    add_executor(mesh, "process", "where the steps run: this process, local processes, or a Dask cluster")
    mesh.add_argument("--resume", action="store_true", help="continue from FILE.ckpt")
    add_quiet(mesh)
    mesh.set_defaults(func=run)

    info = sub.add_parser("mesh-info", help="size, closure, failures, model and quasi-2-D structure of a mesh",
                          description="Print a mesh's size, closure, failures by cause, model and controller set,\n"
                                      "and the quasi-2-D structure of its points.",
                          epilog=examples("fivelink mesh-info out/mesh_ci.npz"))
    add_mesh(info, aliases={"--mesh": {}})
    info.set_defaults(func=run_info)


def run(args):
    from ..analysis.mesh.config import MeshConfig
    from ..analysis.mesh.build import build_mesh

    with blame("--config", args.config):
        config = MeshConfig.named(args.config)
    model = load_model_option(args)
    cset = controller_set(args, model)
    config = _set_config(config, cset, args)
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
    with executor_of(args) as executor:
        result = build_mesh(config, args.out, executor, resume=args.resume, progress=show_progress(args),
                            model=model, controllers=cset)
    print(result.summary())
    print(f"wrote {result.path}")
    return 0


def _set_config(config, cset, args):
    """The config for --controllers' set: controllers [1, 2] (the paper's pair, as the shipped
    configs name it) become every controller of the set, 1..K; another list is a subset by id,
    checked against the set."""
    import dataclasses
    if not args.controllers:  # the model's own set: the config's ids as they are (model_hash checks them)
        return config
    ids = tuple(range(1, len(cset) + 1))
    if config.controllers == (1, 2):
        return dataclasses.replace(config, controllers=ids)
    missing = [c for c in config.controllers if c not in ids]
    if missing:
        raise CliError(f"--config {args.config}: controllers {list(config.controllers)} name ids {missing} that "
                       f"--controllers {args.controllers} does not have (ids 1..{len(cset)}: {', '.join(cset.names)})")
    return config


def run_info(args):
    from ..analysis.mesh.artifact import check_mesh_model, load_mesh, mesh_model
    from ..analysis.mesh.structure import format_table, quasi_2d_spread
    from ..control.sets import is_model_set

    path = args.mesh
    check_mesh_file("MESH", path)
    arrays, meta = load_mesh(path)
    built = mesh_model(meta)
    if getattr(args, "model", None):
        with blame("--model", args.model):
            check_mesh_model(load_model_option(args), meta)
    cset = _mesh_set(args, meta)  # checked against --controllers before anything is printed
    names = meta["failure_names"]
    cause = arrays["cause"]
    codes, counts = np.unique(cause[cause > 0], return_counts=True)
    print(f"{path}: {len(arrays['P'])} points, {arrays['M'].shape[1]} columns, "
          f"{'closed' if meta['closed'] else 'NOT closed'}; points per iteration: "
          + " ".join(str(int(v)) for v in arrays["iter_points"]))
    print(f"model: {built.name} ({built.digest()})")
    if not is_model_set(cset, built):
        print(f"controller set: {cset.name} ({cset.digest()}): " + ", ".join(
            f"{n} (id {i})" for i, n in enumerate(cset.names, start=1)))
    print("failed transitions: " + (", ".join(f"{names[c]} {k}" for c, k in zip(codes, counts)) or "none"))
    if "borrowed_from" in arrays:
        borrowed = int(np.sum(arrays["borrowed_from"] >= 0))
        print(f"borrowed transitions (column selection, never stepped): {borrowed} of {cause.size} "
              f"({100 * borrowed / cause.size:.1f}%)")
    print("quasi-2-D structure (deg, deg/s): spread and residual after a quadratic fit over (q1, qd4)")
    print(format_table(quasi_2d_spread(arrays)))
    return 0


def _mesh_set(args, meta):
    """The mesh's controller set, checked against --controllers."""
    from ..analysis.mesh.artifact import check_mesh_controllers, mesh_controller_set, mesh_model
    cset = mesh_controller_set(meta)  # ArtifactError (a ValueError: one line) if its record is damaged
    if getattr(args, "controllers", None):
        given = controller_set(args, mesh_model(meta))
        with blame("--controllers", args.controllers):
            check_mesh_controllers(given, meta)
    return cset
