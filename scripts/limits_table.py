"""Measure controllers against the physical limits, by full simulation (`analysis.truth.admissibility`).

    python scripts/limits_table.py --model limits --controllers paper \
        --terrain c1:-4:1.5 --terrain c1:0:3 --terrain c2:4:2 --terrain c2:5:1 \
        [--lives 200] [--cap 1000] [--seed 0] [--json out/limits_table.json]

Each --terrain is CONTROLLER:MU:SIGMA (deg); without one, Table V's four rows of Saglam & Byl
(2013) for `paper`'s controllers. Prints two markdown tables: the nominal level step of each
controller named (peak |Ft/Fn| swing / impact, least clearance before arming, peak commanded and
applied torque, speed, cost of transport, the failure set's verdict), and per terrain the mean
life (lives to the cap, the exponential MLE when some are censored; 95% interval) with the
same quantities over the steps walked.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

from fivelink_drake.analysis.truth.admissibility import TerrainCase, limits_table
from fivelink_drake.control.sets import load_controller_set
from fivelink_drake.model.spec import load_model

TABLE_V = ("c1:-4:1.5", "c1:0:3", "c2:4:2", "c2:5:1")


def terrain(text: str) -> TerrainCase:
    try:
        name, mu, sigma = text.split(":")
        return TerrainCase(name, float(mu), float(sigma))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--terrain {text!r}: give CONTROLLER:MU:SIGMA, e.g. c1:-4:1.5") from None


def _f(v, fmt=".3g"):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def markdown(out: dict) -> str:
    lines = [f"model `{out['model']['name']}` ({out['model']['digest']}), controllers `{out['controllers']['name']}`", "",
             "| nominal level step | start | verdict | \\|Ft/Fn\\| swing | \\|Ft/Fn\\| impact | least clearance (cm) "
             "| peak commanded torque (N m) | peak applied (N m) | speed (m/s) | CoT |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in out["nominal"]:
        lines.append(f"| {r['controller']} | {r['start']} | {r['failure'] or 'admissible'} | {_f(r['friction_ratio'])} "
                     f"| {_f(r['impact_ratio'])} | {_f(100 * r['least_clearance_m'], '.2f')} "
                     f"| {_f(r['peak_commanded_torque'], '.0f')} | {_f(r['peak_torque'], '.0f')} "
                     f"| {_f(r['speed_m_s'])} | {_f(r['cost_of_transport'])} |")
    lines += ["", "| controller, terrain | mean life (95%) | lives, cap, censored | causes | CoT | \\|Ft/Fn\\| swing "
              "| \\|Ft/Fn\\| impact | least clearance (cm) | peak torque (N m) | speed (m/s) |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in out["terrains"]:
        lo, hi = r["ci95"]
        causes = ", ".join(f"{k} {v}" for k, v in sorted(r["causes"].items(), key=lambda kv: -kv[1]))
        lines.append(f"| {r['controller']} N({r['mu']:g}°, {r['sigma']:g}°) | {_f(r['mean_life'], '.4g')} "
                     f"({_f(lo, '.4g')}–{_f(hi, '.4g')}) | {r['lives']}, {r['cap']}, {r['censored']} | {causes} "
                     f"| {_f(r['cost_of_transport'])} | {_f(r['friction_ratio'])} | {_f(r['impact_ratio'])} "
                     f"| {_f(100 * r['least_clearance_m'], '.2f')} | {_f(r['peak_torque'], '.0f')} | {_f(r['speed_m_s'])} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default="limits")
    ap.add_argument("--controllers", default="paper")
    ap.add_argument("--terrain", action="append", type=terrain, help="CONTROLLER:MU:SIGMA (deg), repeatable")
    ap.add_argument("--lives", type=int, default=200)
    ap.add_argument("--cap", type=int, default=1000, help="steps after which a life is censored")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="also write the rows here")
    args = ap.parse_args(argv)
    try:
        model = load_model(args.model)
        cset = load_controller_set(args.controllers, model=model)
        terrains = [TerrainCase(cset.name_of(cset.resolve(t.controller)), t.mu, t.sigma)
                    for t in (args.terrain or [terrain(t) for t in TABLE_V])]
    except ValueError as err:
        print(f"limits_table: {err}", file=sys.stderr)
        return 2
    t0 = time.time()
    out = limits_table(model, cset, terrains, args.lives, args.cap, args.seed,
                       progress=lambda r: print(f"[{time.time() - t0:6.0f} s] {r['controller']} N({r['mu']:g}, "
                                                f"{r['sigma']:g}): {r['mean_life']:.4g}", file=sys.stderr, flush=True))
    out["command"] = "python scripts/limits_table.py " + " ".join(sys.argv[1:] if argv is None else argv)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1, default=float)
    print(markdown(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
