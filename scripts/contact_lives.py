"""The contact engine's lives beside the rigid engine's on the same question (docs/contact.md, (c)).

Reads checkpoints of ``fivelink montecarlo --engine contact --checkpoint FILE`` (each holds its
question: controller, slopes N(µ, σ), seed, cap, and every finished life), and for each:

* the compiled rigid map's lives with the same seed, hence the same per-life slope streams
  (paired: the mean of the per-life differences, contact − rigid, with its standard error);
* the compiled map on more lives (--fast-lives, seed --fast-seed), continuous slopes;
* the compiled map on 1° slope columns (-10 … 10°, the scoped meshes' columns, eq. 14), which is
  what a chain on those columns is checked against.

Means are those of `chain.lives.LifeTable` (every life to its failure or the cap; with censored
lives the exponential MLE, named). Results print as a table and go to --out (JSON).

    python scripts/contact_lives.py out/contact_mc/*.ckpt.json [--fast-lives 5000] [--out out/contact_mc/compare.json]
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--fast-lives", type=int, default=5000, help="0: the paired rigid lives only")
    p.add_argument("--fast-seed", type=int, default=1)
    p.add_argument("--out", default="out/contact_mc/compare.json")
    return p.parse_args(argv)


def rigid(controller, mu, sigma, lives, seed, cap, columns=None):
    """The compiled map's `LifeTable` of the question (literal model, its failure set), and its
    number of completed steps shorter than `contact_lives.SHORT_STEP_M`."""
    from fivelink_drake.analysis.truth.contact_lives import SHORT_STEP_M
    from fivelink_drake.analysis.truth.montecarlo import question_job, simulate_lives
    from fivelink_drake.analysis.truth.sampling import SlopeSampler
    job = question_job(controller, mu, sigma, lives, max_steps=cap, seed=seed)
    if columns is not None:
        job["slopes"] = SlopeSampler(mu, sigma, tuple(columns))
    short = [0]

    def observe(res):
        short[0] += int(np.sum((res["codes"] == 0) & (res["length"] < SHORT_STEP_M)))
    table = simulate_lives(**job, observe=observe)
    table.short_steps = short[0]
    return table


def table_of(lengths, censored, causes, short_steps):
    from fivelink_drake.analysis.chain.lives import LifeTable
    t = LifeTable(np.asarray(lengths, np.int64), np.asarray(censored, bool), dict(causes))
    mean, half, n = t.mean_ci()
    return {"lives": len(lengths), "mean": mean, "ci95": half, "censored": int(np.sum(censored)),
            "estimator": t.estimator, "causes": dict(sorted(causes.items())), "steps": int(np.sum(lengths)),
            "short_steps": int(short_steps)}


def of(table):
    return table_of(table.lengths, table.censored, table.causes, table.short_steps)


def compare(path, fast_lives, fast_seed):
    data = json.loads(Path(path).read_text())
    q, lives = data["question"], data["lives"]
    mu, sigma = q["slopes"][0], q["slopes"][1]
    n, cap, seed, controller = len(lives), q["max_steps"], q["seed"], q["controller"]
    if sorted(int(k) for k in lives) != list(range(n)):
        raise SystemExit(f"{path}: lives are not 0..{n - 1} (an unfinished run?)")
    rows = [lives[str(i)] for i in range(n)]
    causes = {}
    for r in rows:
        if r[2] is not None:
            causes[r[2]] = causes.get(r[2], 0) + 1
    out = {"checkpoint": str(path), "controller": controller, "mu": mu, "sigma": sigma, "cap": cap, "seed": seed,
           "model": q["model"], "contact": table_of([r[0] for r in rows], [r[1] for r in rows], causes,
                                                   sum(r[5] for r in rows))}
    same = rigid(controller, mu, sigma, n, seed, cap)
    out["rigid_same_seeds"] = of(same)
    d = np.array([r[0] for r in rows], float) - same.lengths
    out["paired_difference"] = {"mean": float(d.mean()), "stderr": float(d.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan,
                                "note": "contact - rigid per life, same slope stream (lengths capped at the cap)"}
    if fast_lives:  # 0: the paired lives only (the rigid map's answer does not depend on the contact keys)
        out["rigid_more_lives"] = of(rigid(controller, mu, sigma, fast_lives, fast_seed, cap))
        out["rigid_1deg_columns"] = of(rigid(controller, mu, sigma, fast_lives, fast_seed, cap,
                                             columns=np.arange(-10.0, 10.5, 1.0)))
    return out


def main(argv=None):
    args = parse_args(argv)
    results = [compare(p, args.fast_lives, args.fast_seed) for p in args.checkpoints]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(results, indent=1))
    fmt = (lambda t: f"{t['mean']:.2f} ± {t['ci95']:.2f} ({t['lives']} lives, {t['censored']} censored, "
                     f"{t['short_steps']} of {t['steps']} steps < 10 cm)")
    for r in results:
        print(f"controller {r['controller']} N({r['mu']:g}, {r['sigma']:g}), model {r['model']}:")
        print(f"  contact        {fmt(r['contact'])}  causes {r['contact']['causes']}")
        print(f"  rigid, paired  {fmt(r['rigid_same_seeds'])}  difference {r['paired_difference']['mean']:+.2f}"
              f" ± {r['paired_difference']['stderr']:.2f} (s.e.)")
        if "rigid_more_lives" in r:
            print(f"  rigid, more    {fmt(r['rigid_more_lives'])}")
            print(f"  rigid, columns {fmt(r['rigid_1deg_columns'])}")
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
