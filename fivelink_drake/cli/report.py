"""``fivelink report``: one HTML page with the paper's results computed on a mesh (`report`)."""
from __future__ import annotations

import sys

import numpy as np

from .args import CliError, number, output_dir
from .meshes import add_mesh
from .options import examples, load_mesh, nonnegative_int
from .workers import add_workers



def add(sub):
    rep = sub.add_parser(
        "report", help="one HTML page with Figs. 4-9, Table V, the safe bounds and the mesh statistics",
        description="Compute the paper's results on a mesh and write DIR/index.html with its PNGs, each\n"
                    "result beside the paper's value with a short note where they differ.",
        epilog=examples("fivelink report out/mesh.npz --out out/report",
                         "fivelink report out/mesh.npz --out out/r --mu-step 4 --no-optimal --budget 0"))
    add_mesh(rep)
    rep.add_argument("--out", required=True, metavar="DIR", help="writes index.html and the PNGs here")
    rep.add_argument("--mu-step", type=number(0.5, 20, "deg"), default=2.0, help="Fig. 9: mean slopes -10..10 in these steps")
    rep.add_argument("--no-optimal", action="store_true", help="Fig. 9 without the optimal policy (faster)")
    rep.add_argument("--budget", type=nonnegative_int, default=3000,
                     help="simulated steps per simulation point (Fig. 9, Table V); 0 skips full simulation")
    rep.add_argument("--validation", metavar="DIR", help="a `fivelink validate` output folder to include")
    rep.add_argument("--seed", type=nonnegative_int, default=0,
                     help="seed of the simulations: Fig. 4's walk, Fig. 9's and Table V's lives")
    rep.add_argument("--fidelity", metavar="JSON",
                     help="a fidelity study (scripts/fidelity.py's fidelity.json) for its section "
                          "(default: the study shipped in docs/fidelity.json)")
    rep.add_argument("--how-many", metavar="JSON",
                     help="a how-many-controllers study (scripts/how_many.py's how_many.json) for its section "
                          "(default: the study shipped in docs/how_many_family8.json)")
    rep.add_argument("--design-table", metavar="JSON",
                     help="Table V's terrains for the paper's and the designed controllers (the output of "
                          "`scripts/design_table.py ... --json FILE`; default: the table shipped in docs/design_table.json)")
    rep.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    add_workers(rep, "Fig. 9's four σ, forked beside the other sections")
    rep.set_defaults(func=run)


def run(args):
    from pathlib import Path
    from ..report import build_report
    out = output_dir("--out", args.out)
    if args.validation and not (Path(args.validation) / "validation.json").is_file():
        raise CliError(f"--validation {args.validation}: no validation.json there; run `fivelink validate MESH --out DIR`")
    mesh = load_mesh(args.mesh, args)
    s = mesh.slopes
    mus = [float(m) for m in np.arange(-10, 10 + 1e-9, args.mu_step) if s[0] <= m <= s[-1]]
    if args.fidelity and not Path(args.fidelity).is_file():
        raise CliError(f"--fidelity {args.fidelity}: no such file; run `python scripts/fidelity.py --out DIR`")
    if args.how_many and not Path(args.how_many).is_file():
        raise CliError(f"--how-many {args.how_many}: no such file; run `make how-many` (scripts/how_many.py)")
    if args.design_table and not Path(args.design_table).is_file():
        raise CliError(f"--design-table {args.design_table}: no such file; run `python scripts/design_table.py ... --json FILE`")
    say = None if args.quiet else (lambda text: print(f"fivelink report: {text}", file=sys.stderr, flush=True))
    say and say(f"{mesh.points:,} points; writing {out}/index.html")
    path = build_report(mesh, out, Path(args.mesh).name, mus, not args.no_optimal, args.budget, args.seed,
                        args.validation, args.fidelity, progress=say, workers=args.workers, how_many=args.how_many,
                        design_table=args.design_table)
    print(f"wrote {path}")
    return 0
