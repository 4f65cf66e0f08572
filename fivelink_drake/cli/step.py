"""``fivelink step``: one step of the Poincaré map per row of a file (parsing and printing
only; the rows are stepped by `engines.step_rows`)."""
from __future__ import annotations

import sys

import numpy as np

from .args import blame, output_file, show_progress
from .options import examples, question_model, question_set



def add(sub):
    step = sub.add_parser(
        "step", help="one step of the Poincare map per row of a file",
        description="One step of the step-to-step (Poincare) map per row: from a pre-impact state,\n"
                    "through the impact and one swing phase on a ramp, to the next pre-impact state.",
        epilog=examples("fivelink step --in rows.csv --out results.csv",
                         "rows.csv: controller,slope_deg,q1,q2,q3,q4,q5,qd1,qd2,qd3,qd4,qd5 (deg, deg/s)",
                         "          1,0,212.73,267.5,0,0,-60.1,-130.8,0,0.24,0.05,0.5"))
    step.add_argument("--engine", default="fast", choices=["fast", "drake", "contact"],
                      help="fast (compiled, batched), drake (reference, about 1 row a second) or contact "
                           "(compliant contact, about 2 rows a second; the model file's [contact] keys)")
    step.add_argument("--in", dest="rows", required=True, metavar="ROWS",
                      help="CSV or .npy rows: controller, slope_deg, q1..q5 (deg), qd1..qd5 (deg/s)")
    step.add_argument("--out", dest="results", required=True, metavar="RESULTS",
                      help="results file, .csv or .npy (columns: README, fast/rows.py)")
    step.set_defaults(func=run)


def run(args):
    from tqdm import tqdm

    from ..analysis.mesh.executors import step_map
    from ..engines import step_rows
    from ..fast.rows import read_rows, write_results
    from ..fast.failures import failure_names

    results = output_file("--out", args.results, (".csv", ".npy"))
    model, cset = question_model(args), question_set(args)  # the rows' controller ids are ids of the set
    with blame("--in"):  # the rows read, and their controller ids and slopes checked before any work
        X, controllers, slopes = read_rows(args.rows)
        step_map(model, cset).validate(X, controllers, slopes)
    from ..sim.plausible import far_rows_warning  # rows far from every walking state (radians for degrees?)
    far = far_rows_warning(X, model)
    if far:
        print(f"fivelink: warning: {far}", file=sys.stderr)
    bar = tqdm(total=len(X), unit="row", desc="rows (drake)", disable=args.engine == "fast" or not show_progress(args),
               file=sys.stderr)
    result = step_rows(args.engine, X, controllers, slopes, progress=bar.update, model=model,
                       controller_set=cset)
    bar.close()
    results.parent.mkdir(parents=True, exist_ok=True)
    write_results(results, result)
    names, counts = np.unique([failure_names()[c] for c in result.codes], return_counts=True)
    print(f"{len(X)} rows: " + ", ".join(f"{n} {k}" for n, k in zip(names, counts)) + f"; wrote {args.results}")
    return 0
