"""Run the fidelity study (`fivelink_drake.analysis.truth.fidelity`) on model variants and write the table.

    python scripts/fidelity.py --out out/fidelity [--variants a,b,...] [--lives 200] [--max-steps 2000]

Writes OUT/fidelity.json (resumable: finished variants are kept) and OUT/fidelity.md.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from fivelink_drake.analysis.truth.fidelity import study
from fivelink_drake.analysis.truth.fidelity_table import markdown_table
from fivelink_drake.model.variants import VARIANTS


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/fidelity")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--lives", type=int, default=200)
    ap.add_argument("--max-steps", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--refresh", default="", help="claims to measure again on variants already done (comma list)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    say = lambda text: print(f"[{time.time() - t0:7.1f} s] {text}", file=sys.stderr, flush=True)  # noqa: E731
    names = [n for n in args.variants.split(",") if n]
    refresh = [c for c in args.refresh.split(",") if c] or None
    results = study(names, out / "fidelity.json", args.lives, args.max_steps, args.seed, say, refresh=refresh)
    table = markdown_table({n: results[n] for n in names})
    (out / "fidelity.md").write_text(table + "\n")
    print(table)


if __name__ == "__main__":
    main()
