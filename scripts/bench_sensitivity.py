"""`make bench` (part 2): the time of `fivelink sensitivity` on the issue's target question.

One parameter, 2,000 lives per variant, controller 2 on N(4°, 2°) (mean life ≈ 50 steps on the
literal model): the three variants' simulations and the paired bootstrap, timed as one call of
`analysis.truth.sensitivity.sensitivity` after a warm-up (numba compiled, URDF plants cached), with
the machine's load average (a shared machine's timings are noisy). Target: ≤ 3 min on 2 cores.

    python scripts/bench_sensitivity.py [--lives 2000] [--param p_tip]
"""
from __future__ import annotations

import argparse
import os
import time

from fivelink_drake.analysis.truth.sensitivity import sensitivity
from fivelink_drake.model.spec import load_model


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lives", type=int, default=2000)
    ap.add_argument("--param", default="p_tip")
    args = ap.parse_args()
    model = load_model()
    sensitivity(model, "2", 4.0, 2.0, [args.param], 0.05, 20)  # warm-up: compile, cache the variants' plants
    t0 = time.perf_counter()
    r = sensitivity(model, "2", 4.0, 2.0, [args.param], 0.05, args.lives)
    wall = time.perf_counter() - t0
    e = r["parameters"][args.param]
    print(f"sensitivity of the mean life to {args.param}: controller 2, N(4, 2), {args.lives} lives per variant")
    print(f"  base {r['question']['base']['mean']:.4g}, -5% {e['mean_minus']:.4g}, +5% {e['mean_plus']:.4g}; "
          f"elasticity {e['elasticity']:.3g} (95% {e['elasticity_ci95'][0]:.3g} … {e['elasticity_ci95'][1]:.3g})")
    print(f"  wall {wall:.1f} s (target 180 s); load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
