"""The answers a refactor of the analysis layer must keep, as one JSON document.

    python scripts/answers.py MESH [--model NAME] > answers.json

Runs the command line on MESH (so the same script serves before and after a change of the
Python API): `analyze --json` on six questions (controllers 1 and 2, random, simple, optimal),
`safety --json`, the chain Monte Carlo (`montecarlo --mesh`), and a short validation reusing
nothing; wall-clock fields are dropped. Compare two runs with `diff`.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

QUESTIONS = [("1", 0, 3), ("2", 5, 1.5), ("2", -4, 2), ("random", 0, 2), ("simple", 4, 2), ("optimal", 4, 2)]
TIMING = {"solve_s", "wall_s", "steps_per_s", "seconds", "elapsed_s", "time_s"}


def fivelink(*args) -> dict:
    r = subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *args], capture_output=True, text=True)
    if r.returncode not in (0, 1):
        raise SystemExit(f"fivelink {' '.join(args)}: exit {r.returncode}\n{r.stderr}")
    return json.loads(r.stdout) if r.stdout.strip().startswith("{") else {"text": r.stdout}


def untimed(obj):
    if isinstance(obj, dict):
        return {k: untimed(v) for k, v in obj.items() if k not in TIMING}
    if isinstance(obj, list):
        return [untimed(v) for v in obj]
    return obj


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh")
    ap.add_argument("--model", default=None)
    ap.add_argument("--validate", default="2:5:1.5,1:0:3", help="cases of the short validation ('' to skip)")
    args = ap.parse_args()
    model = ["--model", args.model] if args.model else []
    out = {}
    for c, mu, sg in QUESTIONS:
        q = ["--controller", c, "--mu", str(mu), "--sigma", str(sg)]
        out[f"analyze {c} {mu} {sg}"] = fivelink("analyze", args.mesh, *q, "--json", *model)
        out[f"chain mc {c} {mu} {sg}"] = fivelink("montecarlo", "--mesh", args.mesh, *q, "--lives", "200",
                                                 "--max-steps", "20000", "--json", *model)
    out["safety"] = fivelink("safety", args.mesh, "--json", *model)
    if args.validate:
        with tempfile.TemporaryDirectory() as d:
            fivelink("validate", args.mesh, "--out", d, "--cases", args.validate, "--budget", "20000",
                     "--no-continuous", *model)
            out["validate"] = json.loads((Path(d) / "validation.json").read_text())
    json.dump(untimed(out), sys.stdout, indent=1, sort_keys=True)
    print()


if __name__ == "__main__":
    main()
