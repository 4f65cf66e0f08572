"""Search the open choices for the model that satisfies the most of the paper's claims.

A grid over the leg COM offsets (from each link's proximal joint, m), kept within the
physically plausible range that the readings span: the femur's from Table I's literal 0.11
through the recalled 0.163 to the distal reading's 0.29, the tip's from the recalled 0.128 to the
literal 0.24 (the inertias, masses and lengths stay Table I's); crossed with the
discrete choices given by --discrete (variant names of `model.variants`, applied on top).
Each point is screened on the claims that discriminate between variants in the full study
(Table V's four rows and "controller 1 outlives controller 2 near level ground"), with fewer
lives; the score is the number of those claims passed, ties broken by the summed |log ratio|
of the Table V rows to the paper's. Writes OUT/search.json (resumable) and prints a table.

    python scripts/fidelity_search.py --out out/fidelity_search [--lives 60] [--max-steps 600]
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from pathlib import Path

from fivelink_drake.analysis.mesh.artifact import atomic_write_text, json_ready
from fivelink_drake.analysis.truth.fidelity import TABLE_V, evaluate
from fivelink_drake.model.variants import VARIANTS
from fivelink_drake.model.spec import load_model, patched

FEMUR = (0.11, 0.163, 0.2, 0.29)
TIP = (0.128, 0.18, 0.24)
SCREEN = (*TABLE_V, "c1_level")


def point_model(p_femur, p_tip, discrete):
    base = load_model()
    changes = {"table_i.c_femur": p_femur, "table_i.c_tip": p_tip}
    for name in discrete:
        changes.update(VARIANTS[name][0])
    changes.pop("com_from.tip", None), changes.pop("com_from.femur", None)
    tag = "+".join(discrete) or "com"
    return patched(base, changes, f"{tag}_f{p_femur:g}_t{p_tip:g}")


def score(result):
    rows = result["rows"]
    passed = sum(rows[c]["pass"] for c in SCREEN)
    miss = sum(abs(math.log(rows[c]["value"] / TABLE_V[c][3])) for c in TABLE_V if rows[c]["value"])
    return passed, miss


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/fidelity_search")
    ap.add_argument("--lives", type=int, default=60)
    ap.add_argument("--max-steps", type=int, default=600)
    ap.add_argument("--discrete", default="", help="comma list of variant names applied on top (e.g. q4_foot_passes)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "search.json"
    done = json.loads(path.read_text()) if path.exists() else {}
    discrete = [d for d in args.discrete.split(",") if d]
    t0 = time.time()
    for pf, pt in itertools.product(FEMUR, TIP):
        model = point_model(pf, pt, discrete)
        if model.name in done:
            continue
        print(f"[{time.time() - t0:7.1f} s] {model.name}", file=sys.stderr, flush=True)
        skip = {"simple_wins", "c1_faster", "clearance", "friction", "fig4_ranges", "safe_bounds"}
        stub = {"rows": {c: {"pass": False, "value": None, "text": "not screened"} for c in skip}}
        r = evaluate(model, args.lives, args.max_steps, only=set(SCREEN), previous=stub)
        done[model.name] = {"p_femur": pf, "p_tip": pt, "discrete": discrete, "rows": {c: r["rows"][c] for c in SCREEN},
                            "digest": r["model"]["digest"]}
        atomic_write_text(path, json.dumps(json_ready(done), indent=1))
    ranked = sorted(done.items(), key=lambda kv: (-score(kv[1])[0], score(kv[1])[1]))
    print("| point | p_femur | p_tip | claims (of 5) | Σ|log ratio| Table V | " + " | ".join(SCREEN) + " |")
    print("|---|---|---|---|---|" + "---|" * len(SCREEN))
    for name, r in ranked:
        p, miss = score(r)
        print(f"| {name} | {r['p_femur']:g} | {r['p_tip']:g} | {p} | {miss:.2f} | "
              + " | ".join(("✓ " if r["rows"][c]["pass"] else "✗ ") + r["rows"][c]["text"] for c in SCREEN) + " |")


if __name__ == "__main__":
    main()
