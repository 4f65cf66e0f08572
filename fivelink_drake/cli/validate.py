"""``fivelink validate``: the chain's answers against full simulation on a set of cases."""
from __future__ import annotations

from .args import CliError, output_dir, show_progress
from .meshes import add_mesh
from .options import add_quiet, check_mesh_file, examples, load_mesh, nonnegative_int, positive_int
from .workers import add_executor, executor_of


def add(sub):
    val = sub.add_parser(
        "validate", help="the chain's answers against full simulation on a set of cases",
        description="For each case (controller, mu, sigma): eq. 15, the exact solve and the mesh Monte\n"
                    "Carlo beside full simulation on the mesh's slope columns and failure set (from the\n"
                    "nominal state, and the residual life after 10 steps), with 95% intervals.",
        epilog=examples("fivelink validate out/mesh.npz --out out/validate",
                         "fivelink validate out/mesh.npz --out out/v --cases 2:5:1,1:0:3 --budget 50000"))
    add_mesh(val)
    val.add_argument("--out", required=True, metavar="DIR", help="writes validation.json, .md and .png here")
    val.add_argument("--budget", type=positive_int, default=200_000,
                     help="simulated steps per case at most: lives = min(budget / predicted mean, enough for ±5%% on the "
                          "mean and the residual life, 8000)")
    val.add_argument("--cases", default="all",
                     help="all, table5, or a list like 2:5:1,1:0:3 (controller:mu:sigma; a controller by id or, "
                          "on a mesh of a controller set, by name: c3:0:2)")
    val.add_argument("--no-continuous", action="store_true", help="skip the continuous-slope runs of Table V's cases")
    val.add_argument("--seed", type=nonnegative_int, default=0,
                     help="seed of the simulations: life i draws from the generator [seed, i] (continuous runs: seed + 1)")
    val.add_argument("--truth", metavar="JSON",
                     help="reuse the simulations of an earlier validation.json for the same slope columns, "
                          "failure set, seed and burn-in (e.g. to validate another resolution)")
    val.add_argument("--convergence", nargs="+", metavar="OTHER_MESH", default=[],
                     help="also answer the cases on these meshes (other resolutions of the same slopes and "
                          "failure set) against the same simulations: convergence.{md,json,png}")
    add_executor(val, "process", "where the simulations run (the same lives and answers on each): process (default): "
                                 "every case's lives as one pool of single-threaded worker processes, so the cores stay "
                                 "busy through the long cases' last lives; serial: this process, all cores through the "
                                 "compiled map's threads")
    add_quiet(val)
    val.set_defaults(func=run)


def _cases(text):
    from ..analysis.truth.validation import CASES, TABLE_V
    if text == "all":
        return CASES
    if text == "table5":
        return list(TABLE_V)
    try:
        return [(c, float(m), float(sg)) for c, m, sg in (item.split(":") for item in text.split(","))]
    except ValueError:
        raise CliError(f"--cases must be all, table5 or controller:mu:sigma[,...], got {text!r}") from None


def _named(controller, mesh):
    """A case's controller: a name of the mesh's controller set as its id (text)."""
    from ..control.sets import ControllerSetError
    if mesh.own_controllers or controller in ("random", "simple", "optimal"):
        return controller
    try:
        return str(mesh.controller_set.resolve(controller))
    except ControllerSetError as err:
        raise CliError(f"--cases: {err}") from None


def run(args):
    from pathlib import Path
    from ..analysis.truth.validation import run_validation
    output_dir("--out", args.out)
    cases = _cases(args.cases)
    mesh = load_mesh(args.mesh, args)
    cases = [(_named(c, mesh), m, sg) for c, m, sg in cases]
    for other in args.convergence:
        check_mesh_file("--convergence", other)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    from ..analysis.truth.validation import load_truth
    truth = load_truth(args.truth) if args.truth else None
    with executor_of(args) as executor:
        rows = run_validation(mesh, args.out, cases, budget_steps=args.budget, seed=args.seed,
                              continuous=not args.no_continuous, progress=show_progress(args), truth=truth,
                              executor=executor)
    print((Path(args.out) / "validation.md").read_text())
    if args.convergence:
        import json
        from ..analysis.truth.validation import convergence, convergence_markdown, plot_convergence
        meshes = {p: load_mesh(p, option="--convergence") for p in [args.mesh, *args.convergence]}
        table = sorted(convergence(meshes, rows), key=lambda t: t["points"])
        (Path(args.out) / "convergence.json").write_text(json.dumps(table, indent=1))
        (Path(args.out) / "convergence.md").write_text(convergence_markdown(table))
        plot_convergence(table, Path(args.out) / "convergence.png")
        print(convergence_markdown(table))
    print(f"wrote {args.out}/validation.json, validation.md, validation.png ({len(rows)} cases)")
    return 0
