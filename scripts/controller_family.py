"""Choose the shipped controller families (configs/controllers/family4.toml, family8.toml).

    .venv/bin/python scripts/controller_family.py [--pool 240] [--seed 0] [--write]

1. Candidates: a Latin hypercube (`control.family.lhs_family`, seeded) of `--pool` reference sets
   over q2_ref 235…275°, q5_ref −65…−35°, q4_ref1 −60…−30° (q3_ref = q4_ref2 = 0), rounded to
   0.5°, plus the paper's two controllers (configs/controllers/paper.toml).
2. Each is settled on level ground (`gaits.settle_family`: no fall and a fixed point within
   100 steps); the others are dropped, one line each.
3. Measured with the compiled map, each from its own level-ground fixed point:
   * its nominal step length (m) and time (s);
   * its constant-slope band: the slopes (whole degrees, −25…+12) on which it walks `BAND_STEPS`
     steps, the interval around 0 reported as [lo, hi];
   * its mean steps (capped at `CAP`) over `LIVES` lives on slopes ~ N(−8°, 2°) and N(+4°, 2°) (N(−4°, 2°) is too easy to tell them apart),
     the same slope sequences for every candidate (common random numbers, `--seed`).
4. Chosen, nested (family8 ⊇ family4 ⊇ paper), after the paper's two: robust candidates only
   (band ⊇ [−4, +3] and a mean life ≥ `MIN_LIFE` on one of the two terrains), first those no
   other candidate of nearly the same step length (±0.025 m) beats on both lives and both band
   ends, then the rest; each time the one farthest (max–min distance) from those already chosen
   in (step length / 0.025 m, downhill life / 25, uphill life / 25): distinct step lengths and
   slope preferences. Ties go to the earlier candidate.

`--write` writes the two files, each with a header saying how it was made and every chosen
controller's measured numbers; without it the script only prints the pool and the choice.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from fivelink_drake.control.family import DEFAULT_RANGES, lhs_family
from fivelink_drake.control.sets import SETS_DIR, controller_set_from_data, load_controller_set
from fivelink_drake.gaits import settle_family, step_map
from fivelink_drake.model.spec import load_model

RANGES = DEFAULT_RANGES  # q2_ref 235..275, q5_ref -65..-35, q4_ref1 -60..-30 deg
BAND_SLOPES = np.arange(-25.0, 13.0)
BAND_STEPS = 30
TERRAINS = {"down": (-8.0, 2.0), "up": (4.0, 2.0)}  # (mu, sigma) deg
LIVES, CAP = 16, 100
MIN_LIFE = 30
SCALES = {"step_length": 0.025, "down": CAP / 4, "up": CAP / 4}  # m, mean steps
SAME_STEP = 0.025  # m


def measure(cset, gaits, seed):
    """{name: {step_length, step_time, band: (lo, hi), down, up}} (m, s, deg, mean steps)."""
    fast = step_map(cset, load_model())  # the family is read under the literal model
    ids = np.arange(1, len(cset) + 1)
    x0 = np.array([gaits[n].x for n in cset.names])
    m = {n: {"step_length": gaits[n].step_length, "step_time": gaits[n].step_time} for n in cset.names}
    # constant-slope band: every (controller, slope) pair walked BAND_STEPS steps in one batch
    walked = _walk(fast, np.repeat(x0, len(BAND_SLOPES), 0), np.repeat(ids, len(BAND_SLOPES)),
                   lambda k: np.tile(BAND_SLOPES, len(ids)), BAND_STEPS).reshape(len(ids), -1)
    for i, n in enumerate(cset.names):
        ok = set(BAND_SLOPES[walked[i] == BAND_STEPS].tolist())
        lo = hi = 0.0
        if 0.0 in ok:
            while lo - 1 in ok:
                lo -= 1
            while hi + 1 in ok:
                hi += 1
        m[n]["band"] = (lo, hi)
    for t, (mu, sigma) in TERRAINS.items():
        slopes = np.random.default_rng(seed).normal(mu, sigma, (CAP, LIVES))  # life j meets column j
        steps = _walk(fast, np.repeat(x0, LIVES, 0), np.repeat(ids, LIVES),
                      lambda k: np.tile(slopes[k], len(ids)), CAP).reshape(len(ids), LIVES)
        for i, n in enumerate(cset.names):
            m[n][t] = float(steps[i].mean())
    return m


def _walk(fast, X, C, slopes_at, steps):
    """Steps survived (≤ steps) per row; slopes_at(k) gives step k's slopes (deg) of every row."""
    X = X.copy()
    alive = np.ones(len(C), bool)
    done = np.zeros(len(C), int)
    for k in range(steps):
        idx = np.flatnonzero(alive)
        if not len(idx):
            break
        r = fast.step_batch(X[idx], C[idx], slopes_at(k)[idx])
        ok = r.codes == 0
        X[idx[ok]] = r.x_next[ok]
        done[idx[ok]] += 1
        alive[idx[~ok]] = False
    return done


def choose(names, m, first, k):
    """`first`, then greedily the candidate farthest (max-min distance in `SCALES` units) from
    those chosen, up to k in all: first among the robust candidates no other beats, then among
    the other robust ones (`robust`, `beaten`)."""
    robust = [n for n in names if m[n]["band"][0] <= -4 and m[n]["band"][1] >= 3
              and max(m[n]["down"], m[n]["up"]) >= MIN_LIFE]
    feat = {n: np.array([m[n][f] / s for f, s in SCALES.items()]) for n in names}
    best = [n for n in robust if n not in first and not beaten(n, robust, names, m)]
    rest = [n for n in robust if n not in first and n not in best]
    chosen = list(first)
    for pool in (best, rest):
        while len(chosen) < k and pool:
            d = [min(np.linalg.norm(feat[n] - feat[c]) for c in chosen) for n in pool]
            chosen.append(pool.pop(int(np.argmax(d))))
    return chosen


def beaten(n, robust, names, m):
    """Whether another robust candidate within `SAME_STEP` m of n's step length is at least as
    good on both lives and both band ends, and better on one (or equal and earlier)."""
    score = lambda c: np.array([m[c]["down"], m[c]["up"], -m[c]["band"][0], m[c]["band"][1]])  # noqa: E731
    for o in robust:
        if o != n and abs(m[o]["step_length"] - m[n]["step_length"]) <= SAME_STEP:
            a, b = score(n), score(o)
            if np.all(b >= a) and (np.any(b > a) or names.index(o) < names.index(n)):
                return True
    return False


def row(name, refs, mm):
    r = refs
    return (f"{name:4s} ({r['q2_ref']:5.1f}, {r['q3_ref']:g}, {r['q4_ref1']:5.1f}, {r['q4_ref2']:g}, {r['q5_ref']:5.1f})  "
            f"{mm['step_length']:.3f} m  {mm['step_time']:.3f} s  [{mm['band'][0]:+.0f}, {mm['band'][1]:+.0f}]  "
            f"{mm['down']:5.1f}  {mm['up']:5.1f}")


HEAD = "name (q2, q3, q4_1, q4_2, q5)_ref deg        step      time     band     N(-8,2) N(+4,2)"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pool", type=int, default=240, help="Latin-hypercube candidates (default 240)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the hypercube and the slopes (default 0)")
    ap.add_argument("--write", action="store_true", help="write configs/controllers/family4.toml, family8.toml")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    paper = load_controller_set("paper")
    lhs = lhs_family(RANGES, args.pool, seed=args.seed)
    pool = controller_set_from_data({"name": "pool", "controllers": {
        **{n: paper.references[i] for i, n in enumerate(paper.names)},
        **{n: lhs.references[i] for i, n in enumerate(lhs.names)}}}, "pool")
    kept, gaits, dropped = settle_family(pool, load_model())
    print(f"{len(pool)} candidates, {len(kept)} walk on level ground, {len(dropped)} dropped "
          f"({time.perf_counter() - t0:.0f} s), e.g.:")
    for line in dropped[:5]:
        print("  " + line)
    m = measure(kept, gaits, args.seed)
    print(f"measured in {time.perf_counter() - t0:.0f} s\n{HEAD}")
    refs = {n: kept.references[i] for i, n in enumerate(kept.names)}
    for n in kept.names:
        print(row(n, refs[n], m[n]))
    order = choose(kept.names, m, list(paper.names), 8)
    new = {n: f"c{i + 1}" for i, n in enumerate(order)}
    print(f"\nchosen (family8 ⊇ family4 ⊇ paper), {time.perf_counter() - t0:.0f} s in all:\n{HEAD}")
    for n in order:
        print(row(new[n], refs[n], m[n]) + f"   (candidate {n})")
    if args.write:
        for k in (4, 8):
            names = order[:k]
            cset = controller_set_from_data({
                "name": f"family{k}", "description": f"{k} controllers: the paper's two and {k - 2} chosen for distinct "
                                                    "step lengths and slope preferences (scripts/controller_family.py)",
                "controllers": {new[n]: refs[n] for n in names}}, f"family{k}")
            header = [f"family{k}: {k} controllers, generated by `python scripts/controller_family.py --pool {args.pool} "
                      f"--seed {args.seed} --write`", "(docs/controllers.md). c1, c2 are the paper's (controller ids 1, 2);"
                      " family8 starts with family4's four.", "",
                      f"Candidates: a Latin hypercube of {args.pool} (seed {args.seed}) over q2_ref 235..275, q5_ref -65..-35,",
                      "q4_ref1 -60..-30 deg (q3_ref = q4_ref2 = 0), plus the paper's two; kept if settled on level ground",
                      f"({len(kept)} of {len(pool)}). Measured with the compiled map from each controller's level fixed point:",
                      "the nominal step; the constant-slope band (slopes it walks " f"{BAND_STEPS} steps on, from level ground);",
                      f"mean steps (capped at {CAP}) of {LIVES} lives on N(-8, 2) and N(+4, 2) deg.",
                      "Chosen greedily after the paper's two: the farthest (in step length / 0.025 m and the two lives / 25)",
                      f"from those chosen, among robust candidates (band covering -4..+3 deg, a life >= {MIN_LIFE} on one",
                      "terrain), first those no candidate of nearly the same step (+-0.025 m) beats on lives and band.",
                      "", HEAD]
            header += [row(new[n], refs[n], m[n]) for n in names]
            path = SETS_DIR / f"family{k}.toml"
            path.write_text(cset.to_toml("\n".join(header)))
            print(f"wrote {path}")


if __name__ == "__main__":
    main()
