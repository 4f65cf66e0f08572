"""Table V's terrains, controller sets side by side: `scripts/limits_table.py` outputs joined.

    python scripts/design_table.py out/limits_paper_literal.json out/limits_paper_limits.json \
        out/limits_designed.json [--label "paper, paper's failure set" ...] [--json docs/design_table.json]

Each JSON is one `limits_table.py --json` run (a model and a controller set, rows per
controller and terrain: full simulation). Prints one markdown table, a row per (terrain, run):
the controller, mean life (95% interval; the sample mean when no life was censored, else the
exponential maximum-likelihood mean), lives / cap / censored, cost of transport, peak |Ft/Fn|
(swing, impact), least clearance before arming, peak applied torque and speed over the steps
walked (docs/design.md); then each run's command and model digest. ``--json``: the joined runs
({"runs": [{"label", "model", "controllers", "command", "nominal", "terrains"}]}), the file
`fivelink report`'s designed-set section reads (docs/design_table.json is shipped).
"""
from __future__ import annotations

import argparse
import json
import math
import sys


def _f(v, fmt=".3g"):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v) and v != math.inf) else format(v, fmt)


def rows_by_terrain(runs: list) -> dict:
    """{(mu, sigma): [(label, row)]} over the runs' terrain rows, in the runs' order."""
    out = {}
    for label, run in runs:
        for r in run["terrains"]:
            out.setdefault((r["mu"], r["sigma"]), []).append((label, r))
    return out


def markdown(runs: list) -> str:
    lines = ["| terrain | run | controller | mean life (95%) | lives, cap, censored | CoT | \\|Ft/Fn\\| swing / impact "
             "| least clearance (cm) | peak torque (N m) | speed (m/s) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for (mu, sigma), rows in rows_by_terrain(runs).items():
        for label, r in rows:
            lo, hi = r["ci95"]
            lines.append(f"| N({mu:g}°, {sigma:g}°) | {label} | {r['controller']} | {_f(r['mean_life'], '.4g')} "
                         f"({_f(max(lo, 0.0), '.4g')}–{_f(hi, '.4g')}) | {r['lives']}, {r['cap']}, {r['censored']} "
                         f"| {_f(r['cost_of_transport'])} | {_f(r['friction_ratio'])} / {_f(r['impact_ratio'])} "
                         f"| {_f(100 * r['least_clearance_m'], '.2f')} | {_f(r['peak_torque'], '.0f')} "
                         f"| {_f(r['speed_m_s'])} |")
    lines.append("")
    for label, run in runs:
        lines.append(f"* {label}: model `{run['model']['name']}` ({run['model']['digest']}), controllers "
                     f"`{run['controllers']['name']}`: `{run.get('command', '?')}`")
    return "\n".join(lines)


def _portable(run: dict) -> dict:
    """A run without the file paths its model and set were read from (machine-specific)."""
    for key in ("model", "controllers"):
        run[key] = {k: v for k, v in run[key].items() if k != "source"}
    return run


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", metavar="JSON", help="limits_table.py --json outputs")
    ap.add_argument("--label", action="append", default=[], help="a label per JSON, in order (default: model, set)")
    ap.add_argument("--json", help="also write the joined runs here")
    args = ap.parse_args(argv)
    runs = []
    for k, path in enumerate(args.runs):
        try:
            with open(path) as f:
                run = json.load(f)
            run["terrains"], run["model"]["name"]  # noqa: B018 - the fields this script reads
        except (OSError, ValueError, KeyError, TypeError) as err:
            print(f"design_table: {path}: not a limits_table.py --json output ({err})", file=sys.stderr)
            return 2
        label = args.label[k] if k < len(args.label) else f"{run['controllers']['name']}, {run['model']['name']}"
        runs.append((label, run))
    print(markdown(runs))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"runs": [_portable(dict(run, label=label)) for label, run in runs]}, f, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
