"""`make bench`: steps/s of the Drake diagram and of the compiled step map, with accuracy.

One table, for controller 1, controller 2 and a mixed batch (random controller per row), all
on slopes uniform in -10…10° from realistic pre-impact states (walks of the fast map on slopes
from N(0, 3°)): (a) `Walker.step` (the Drake diagram, default accuracy 1e-4, a few steps),
(b) the compiled map on one core, (c) on all cores, each for the default multirate integrator
and for the previous fixed-step RK4 (`FastStepMap(method="rk4")`) in the same run: steps/s (wall)
and CPU-µs a step (process CPU time over all threads / rows, less sensitive to other load than
wall time), and the multirate path's ratio to RK4's in both. Errors are the largest pre-impact
differences (angles in deg, rates in deg/s) against `reference_step` (scipy DOP853,
rtol = atol = 1e-12, the same right-hand side and events) on a few rows per case — that
reference is slow (~20 s a step: the |σ|^0.5 law makes explicit integrators take tiny steps),
so it runs on a process pool after the timings. Also: first-compile and warm-start times of the
numba cache (fresh processes), the projected time of an 800,000-step mesh, and the machine's
load average (timings on a shared machine are noisy). Last, the compliant-contact engine
(`sim.contact`, ``--engine contact``): walking steps per second of a level walk of each
controller, by wall time and by process CPU time (``--contact-only`` runs just that line).

    python scripts/bench.py [--rows 4000] [--drake-steps 3] [--ref-rows 2] [--no-compile-times]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from multiprocessing import Pool

import numpy as np

MESH_STEPS = 800_000
DEG = 180 / np.pi

_COMPILE_SNIPPET = """
import time; t0 = time.perf_counter()
import numpy as np
from fivelink_drake.fast.stepmap import FastStepMap
f = FastStepMap(); t1 = time.perf_counter()
x = np.deg2rad([212.73, 267.5, 0, 0, -60.1, -130.8, 0, 0.24, 0.05, 0.5])
f.step_batch(np.array([x, x]), [1, 2], [0.0, 1.0]); t2 = time.perf_counter()
print(t1 - t0, t2 - t1, t2 - t0)
"""


def compile_times():
    """(cold, warm) seconds from process start to a first finished batch."""
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for _ in range(2):
            r = subprocess.run([sys.executable, "-c", _COMPILE_SNIPPET], env=env, capture_output=True, text=True,
                               check=True)
            out.append([float(v) for v in r.stdout.split()])
    return out


METHODS = ("multirate", "rk4")


def _ref(args):
    from fivelink_drake.fast.stepmap import FastStepMap, reference_step
    x, c, s = args
    f = FastStepMap()
    code, xe, _ = reference_step(x, f.CP[f.ids.index(int(c))], float(s), f.K)
    return code, xe


def err(a, b):
    d = (np.asarray(a) - np.asarray(b)) * DEG
    d = d.reshape(-1, 10)
    return np.nanmax(np.abs(d[:, :5])), np.nanmax(np.abs(d[:, 5:]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=4000, help="rows per batch case (default 4000)")
    ap.add_argument("--drake-steps", type=int, default=3, help="Drake steps per case (default 3)")
    ap.add_argument("--ref-rows", type=int, default=2, help="reference rows per case (default 2; ~20 s each)")
    ap.add_argument("--no-compile-times", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--contact-steps", type=int, default=10, help="steps per contact-engine walk (default 10)")
    ap.add_argument("--contact-only", action="store_true")
    a = ap.parse_args(argv)
    if a.contact_only:
        return contact_bench(a.contact_steps)

    import numba
    from fivelink_drake.fast.stepmap import FastStepMap, walk_rows
    from fivelink_drake.sim.walker import Walker

    if not a.no_compile_times:
        (c0, c1, ct), (w0, w1, wt) = compile_times()
        print(f"numba cache: first compile {ct:.1f} s (construct {c0:.1f} s + first batch {c1:.1f} s); "
              f"warm start {wt:.2f} s (construct {w0:.2f} s + first batch {w1:.2f} s)")

    fast = FastStepMap()
    rng = np.random.default_rng(a.seed)
    X, _, _ = walk_rows(a.rows, fast, seed=a.seed)
    cases = {}
    for name in ("controller 1", "controller 2", "mixed"):
        if name == "mixed":
            C = rng.integers(1, 3, a.rows)
        else:
            C = np.full(a.rows, int(name[-1]))
        S = rng.uniform(-10, 10, a.rows)
        cases[name] = (X[rng.permutation(a.rows)], C, S)

    ncores = numba.config.NUMBA_NUM_THREADS
    maps = {m: FastStepMap(method=m) for m in METHODS}
    results = {}
    for name, (Xc, C, S) in cases.items():
        row = {}
        for m, fm in maps.items():
            for threads in (1, ncores):
                numba.set_num_threads(threads)
                fm.step_batch(Xc[:8], C[:8], S[:8])  # warm
                t, cpu = time.perf_counter(), time.process_time()
                r = fm.step_batch(Xc, C, S)
                row[m, threads] = a.rows / (time.perf_counter() - t)
                row[m, threads, "cpu_us"] = 1e6 * (time.process_time() - cpu) / a.rows
            numba.set_num_threads(ncores)
            row[m, "fail_frac"] = float(np.mean(r.codes != 0))
            row[m, "rhs"] = float(np.mean(r.rhs_evals))
        results[name] = row

    walker = Walker()
    drake_rows = {}
    for name, (Xc, C, S) in cases.items():
        idx = np.arange(max(a.drake_steps, a.ref_rows))
        recs, t, cpu = [], time.perf_counter(), time.process_time()
        for i in idx[:a.drake_steps]:
            recs.append(walker.step(Xc[i], int(C[i]), float(S[i])))
        results[name]["drake"] = a.drake_steps / (time.perf_counter() - t)
        results[name]["drake_cpu_us"] = 1e6 * (time.process_time() - cpu) / a.drake_steps
        for i in idx[a.drake_steps:a.ref_rows]:
            recs.append(walker.step(Xc[i], int(C[i]), float(S[i])))
        drake_rows[name] = recs

    jobs = [(cases[n][0][i], cases[n][1][i], cases[n][2][i]) for n in cases for i in range(a.ref_rows)]
    t = time.perf_counter()
    with Pool(2) as pool:
        refs = pool.map(_ref, jobs)
    print(f"(reference: {len(jobs)} rows in {time.perf_counter() - t:.0f} s)")
    k = 0
    for name, (Xc, C, S) in cases.items():
        ref = refs[k:k + a.ref_rows]
        k += a.ref_rows
        xe_ref = np.array([x for _, x in ref])
        for m, fm in maps.items():
            fr = fm.step_batch(Xc[:a.ref_rows], C[:a.ref_rows], S[:a.ref_rows])
            same = np.array([c for c, _ in ref]) == fr.codes
            results[name][m, "err"] = err(fr.x_end[same], xe_ref[same]) if same.any() else (np.nan, np.nan)
            results[name][m, "agree"] = f"{int(same.sum())}/{a.ref_rows}"
        dr = drake_rows[name][:a.ref_rows]
        xd = np.array([r.x_end for r in dr])
        results[name]["drake_err"] = err(xd, xe_ref)

    hdr = (f"{'case':14s} {'engine':24s} {'steps/s':>10s} {'CPU us/st':>10s} {'x drake':>9s} {'800k mesh':>11s} "
           f"{'err deg':>9s} {'err deg/s':>10s}")
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    print(f"\nslopes uniform -10..10 deg, {a.rows} rows per batch, {ncores} cores (load average {load}); "
          f"errors vs DOP853 rtol 1e-12 on {a.ref_rows} rows per case")
    print(hdr)
    print("-" * len(hdr))
    for name, r in results.items():
        lines = [("drake (acc 1e-4)", r["drake"], r["drake_cpu_us"], r["drake_err"])]
        for m, fm in maps.items():
            label = f"{m} h={fm.h[0]:g}"
            lines += [(f"{label}, {n} core" + ("s" if n > 1 else ""), r[m, n], r[m, n, "cpu_us"], r[m, "err"])
                      for n in sorted({1, ncores})]
        for label, sps, cpu_us, e in lines:
            mesh = MESH_STEPS / sps
            mesh_s = f"{mesh / 3600:.1f} h" if mesh > 3600 else f"{mesh / 60:.1f} min"
            print(f"{name:14s} {label:24s} {sps:10.1f} {cpu_us:10.1f} {sps / r['drake']:9.0f} {mesh_s:>11s} "
                  f"{e[0]:9.1e} {e[1]:10.1e}")
        for n in sorted({1, ncores}):
            print(f"{'':14s} (multirate / rk4 on {n} core{'s' if n > 1 else ''}, same run: "
                  f"{r['multirate', n] / r['rk4', n]:.2f}x the steps/s, "
                  f"{r['rk4', n, 'cpu_us'] / r['multirate', n, 'cpu_us']:.2f}x fewer CPU-us a step)")
        for m in maps:
            print(f"{'':14s} ({m}: {r[m, 'rhs']:.0f} RHS evals/step, {100 * r[m, 'fail_frac']:.1f}% of rows fail; "
                  f"reference agrees on outcome {r[m, 'agree']})")
    contact_bench(a.contact_steps)
    print(design_cost())


def contact_bench(steps):
    """Walking steps/s of the contact engine (wall and CPU), a level walk per controller (mu = 10)."""
    from fivelink_drake.control.params import CONTROLLERS
    from fivelink_drake.model.spec import load_model, patched
    from fivelink_drake.sim.contact import ContactWalker
    from fivelink_drake.nominal import reference_guess
    walker = ContactWalker(model=patched(load_model(), {"table_i.mu_s": 10.0}, "bench"))
    c = walker.contact
    for cid in (1, 2):
        t, cpu = time.perf_counter(), time.process_time()
        log = walker.walk(reference_guess(CONTROLLERS[cid]), steps, cid)
        wall, cpu = time.perf_counter() - t, time.process_time() - cpu
        n = len(log.records)
        load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
        print(f"contact engine, controller {cid} (h = {c.time_step_s * 1e3:g} ms, k = {c.stiffness_N_m:g} N/m, SAP): "
              f"{n / wall:.2f} walking steps/s wall, {n / cpu:.2f} per CPU s, "
              f"{log.records[-1].t_end / n / c.time_step_s:.0f} plant steps per walking step (load average {load})")


def design_cost() -> str:
    """`fivelink design`'s cost per candidate: the nominal check of an inadmissible one (the
    paper's controller 1 under --model limits) and of an admissible one (designed.toml's level)
    with the default 16 lives capped at 200 steps on N(0, 2) deg under the model as shipped."""
    from fivelink_drake.analysis.design.objective import WeightedTerrain, life_job, nominal_check
    from fivelink_drake.analysis.design.space import PARAMETERS, start_box
    from fivelink_drake.analysis.truth.montecarlo import simulate_lives
    from fivelink_drake.control.sets import load_controller_set
    from fivelink_drake.model.spec import load_model
    model = load_model("limits")
    times = []
    for name, cid in (("paper", "c1"), ("designed", "level")):
        box, u0 = start_box(load_controller_set(name, model=model), cid, PARAMETERS)
        t = time.perf_counter()
        check = nominal_check(box.entry(u0), "x", model, 0.03)
        times.append(time.perf_counter() - t)
    job = life_job(check["x"], box.entry(u0), "x", model, WeightedTerrain(0.0, 2.0), 16, 200, 0)
    t = time.perf_counter()
    table = simulate_lives(**job)
    lives = time.perf_counter() - t
    return (f"design, one candidate: nominal check {times[0]:.2f} s (paper c1, inadmissible); {times[1]:.2f} s + "
            f"16 lives capped at 200 on N(0, 2) {lives:.1f} s ({table.steps} steps, designed level, admissible)")


if __name__ == "__main__":
    main()
