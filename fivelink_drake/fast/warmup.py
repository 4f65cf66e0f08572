"""Compile the step map's kernels once, into numba's on-disk cache (`make venv` runs this).

numba compiles a kernel at its first call (~1.5 min of CPU for the step map on this project's
2-core machine) and caches it (cache=True) in the package's ``__pycache__``, keyed by each
source file's path and modification time (and by `fast._drop_stale_cache`'s digest of all of
the package's sources). Running the public entry points once at install time, on the same
argument types as every later call, writes that cache, so a fresh install's first walk, mesh
or Monte Carlo loads the compiled code (seconds) instead of compiling it.

Entry points warmed (each with the types its callers pass):

* `FastStepMap.step_batch` (`kernels.step_batch`, parallel: the mesh, Monte Carlo, bench);
* `FastWalker.walk` (`kernels.step_one`, `points`; on eq. 11's sine terrain: `fivelink walk`),
  with and without the lift-off check (`impact_alloc`);
* `kernels.swing_foot_x_rows`, `closed_loop_rhs`, `closed_loop_sat_rhs` (references, tests).

Usage: ``python -m fivelink_drake.fast.warmup`` (prints the seconds it took); running it
again with the cache current takes a few seconds.
"""
from __future__ import annotations

import time

import numpy as np


def warm() -> float:
    """Call every entry point above once (a few rows, a few steps); returns the seconds taken."""
    t0 = time.perf_counter()
    from ..model.terrain import SineTerrain
    from ..sim.nominal import reference_guess
    from . import kernels as kn
    from .guards import swing_foot_x_rows
    from .stepmap import FastStepMap
    from .walker import FastWalker

    fast = FastStepMap()
    x0 = reference_guess(fast.controllers[fast.ids[0]])
    X = np.repeat(x0[None], 2, 0)
    fast.step_batch(X, [fast.ids[0], fast.ids[-1]], [0.0, 1.0])
    for check in (False, True):
        FastWalker(fast=fast, check_liftoff=check).walk(x0, 2, fast.ids[0], SineTerrain())
    swing_foot_x_rows(X, fast.K)
    cp = fast.CP[0]
    kn.closed_loop_rhs(x0, fast.K, cp, 0)
    kn.closed_loop_sat_rhs(x0, fast.K, cp, 0)
    return time.perf_counter() - t0


if __name__ == "__main__":
    print(f"fivelink_drake.fast: kernels compiled and cached in {warm():.1f} s")
