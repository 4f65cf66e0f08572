"""Record every output of the compiled step map on a fixed, diverse row set, or compare two records.

For changes to `fivelink_drake/fast/` that must leave results unchanged (a faster kernel, a
refactor): record before the change, record after it, compare. Equal means bit for bit
(NaNs equal), on every array: x_next, x_end, codes, every diagnostic and the evaluation
counts, for

* walk: 2,000 rows from walks of the map (`walk_rows(2000, seed=1)`, both controllers);
* perturbed: those states perturbed (0.03 rad, 0.3 rad/s) on slopes uniform in ±12° (failures);
* rk4: `method="rk4"`; limit: a 150 N m torque limit (the saturated RK4 re-run);
* swing: the swing-foot q4 switch; sine, sine_z: eq. 11's sine terrain, with ground offsets.

The rows themselves come from the map, so a record is a fingerprint of the map on this
machine's libraries (another machine's libm may differ in the last bits: compare records made
on one machine). About 1 min once the map is compiled.

    python scripts/map_bits.py record before.npz
    python scripts/map_bits.py compare before.npz after.npz     # exit 1 if any array differs
"""
from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

NAMES = ("x_next", "x_end", "codes", "duration", "length", "peak_torque", "max_friction_ratio",
         "min_normal_force", "impulse_ratio", "liftoff_velocity", "scuff_depth", "rhs_evals")
SATURATION_LIMIT = 150.0  # N m, below most walking steps' peak torque
SUBSET = 300


def record(path: str) -> None:
    from fivelink_drake.control.params import CONTROLLERS
    from fivelink_drake.fast.stepmap import FastStepMap, walk_rows
    from fivelink_drake.model.terrain import SINE_TERMS
    out = {}

    def keep(tag, result):
        for name in NAMES:
            out[f"{tag}/{name}"] = np.asarray(getattr(result, name))

    def options(**kw):
        return FastStepMap(controllers={c: dataclasses.replace(p, **kw) for c, p in CONTROLLERS.items()})

    fast = FastStepMap()
    X, C, S = walk_rows(2000, fast, seed=1)
    keep("walk", fast.step_batch(X, C, S))
    rng = np.random.default_rng(5)
    Xp = X + rng.normal(0.0, 1.0, X.shape) * np.r_[np.full(5, 0.03), np.full(5, 0.3)]
    keep("perturbed", fast.step_batch(Xp, C, rng.uniform(-12.0, 12.0, len(X))))
    n = SUBSET
    x, c, s = X[:n], C[:n], S[:n]
    keep("rk4", FastStepMap(method="rk4").step_batch(x, c, s))
    keep("limit", options(torque_limit=SATURATION_LIMIT).step_batch(x[:200], c[:200], s[:200]))
    keep("swing", options(q4_switch="swing_foot_passes").step_batch(x, c, s))
    foot = np.column_stack([rng.uniform(-3.0, 3.0, n), np.zeros(n)])
    terms = np.array(SINE_TERMS)
    keep("sine", fast.step_batch(x, c, np.zeros(n), foot_world=foot, sine_terms=terms))
    keep("sine_z", fast.step_batch(x, c, s, foot_world=foot, sine_terms=terms, ground_z=rng.normal(0.0, 3e-3, n)))
    np.savez(path, **out)
    print(f"recorded {len(out)} arrays in {path}")


def compare(a_path: str, b_path: str) -> int:
    a, b = np.load(a_path), np.load(b_path)
    if set(a.files) != set(b.files):
        print(f"the records hold different arrays: {sorted(set(a.files) ^ set(b.files))}")
        return 1
    differ = [k for k in a.files if not np.array_equal(a[k], b[k], equal_nan=True)]
    for k in differ:
        d = np.abs(a[k].astype(float) - b[k].astype(float))
        print(f"{k}: differs, max |Δ| {np.nanmax(d) if np.any(np.isfinite(d)) else 'nan'}")
    print("identical" if not differ else f"{len(differ)} of {len(a.files)} arrays differ",
          f"({len(a.files)} arrays)")
    return 1 if differ else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("record").add_argument("out")
    cp = sub.add_parser("compare")
    cp.add_argument("a")
    cp.add_argument("b")
    args = ap.parse_args(argv)
    if args.cmd == "record":
        record(args.out)
        return 0
    return compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())
