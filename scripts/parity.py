"""`make parity`: the compiled step map against the Drake diagram (`Walker.step`) on real rows.

Rows (pre-impact state, controller, slope) come from walks of the fast map: walkers start at
the nominal gaits, take a random controller each step on slopes from N(0, 3°) (clipped to
±10°), and restart from a nominal state when they fall. Both engines step every row (Drake at
`--accuracy`, default 1e-6, on a pool of 2 processes); the table gives success/failure
agreement and the max / median pre-impact differences (angles in deg, rates in deg/s) per
controller; disagreements are listed with their distance to a failure threshold (the smallest
clearance of a knee, the hip or the torso top over the step, and the step time vs the 3 s
timeout, from a re-run of the fast engine at h/4 and a dense RK4 trace of the guards, and
whether that re-run flips the outcome).

With ``--drake FILE`` the rows and the Drake side are kept in FILE (npz: X, C, S, outcomes,
x_end, the arguments that made them): written by the first run, read by later runs with the
same arguments, so two versions of the compiled map are compared on the same rows against the
same Drake steps (the Drake side is most of parity's time).

    python scripts/parity.py [--rows 500] [--accuracy 1e-6] [--seed 0] [--workers 2] [--drake FILE]
"""
from __future__ import annotations

import argparse
import time
from multiprocessing import Pool

import numpy as np

DEG = 180 / np.pi
TOL_ANGLE, TOL_RATE = 2e-3, 2e-2
_walker = None


def _init(accuracy):
    global _walker
    from fivelink_drake.sim.walker import Walker, WalkerOptions
    _walker = Walker(options=WalkerOptions(accuracy=accuracy))


def _drake(args):
    x, c, s = args
    try:
        r = _walker.step(x, int(c), float(s))
        return r.failure or "ok", r.x_end, r.diagnostics.duration
    except Exception as err:  # noqa: BLE001 - report, do not abort the table
        return f"error: {err}", np.full(10, np.nan), np.nan


def min_clearances(fast_h, x, c, s, n_sub=4):
    """(min clearance over the step of stance_knee, swing_knee, hip, torso_top (m), outcome code,
    duration) from a re-run of the default method at h/n_sub, the clearances sampled along an RK4
    trace (step min(h/n_sub, 5e-4) s) by stepping the kernels."""
    from fivelink_drake.fast import kernels as kn
    from fivelink_drake.fast.stepmap import FastStepMap
    f = FastStepMap(h=fast_h / n_sub)
    r = f.step_batch(x[None], [c], [s])
    # trajectory: integrate the same way with a record of guards (coarse: reuse the end state)
    K, cp = f.K, f.CP[f.ids.index(int(c))]
    tan_s = np.tan(np.radians(s))
    xp, _, _ = kn.impact_alloc(K, x)
    phase = 1 if xp[1] >= xp[0] else 0
    armed = kn.swing_foot_x(xp, K) > 0
    gv = np.empty(kn.NG)
    h = min(fast_h / n_sub, 5e-4)
    y = xp.copy()
    mins = np.full(4, np.inf)
    t = 0.0
    k = [np.empty(10) for _ in range(5)]
    aux = np.empty(6)
    out = np.empty(10)
    while t < min(float(r.duration[0]), 3.0):
        kn.guards(y, K, tan_s, phase, armed, gv)
        mins = np.minimum(mins, gv[kn.G_SKNEE:kn.G_TOP + 1])
        if not phase and y[1] >= y[0]:
            phase = 1
        if not armed and kn.swing_foot_x(y, K) > 0:
            armed = True
        kn.closed_loop(y, K, cp, phase, k[0], aux, False)
        kn.rk4(y, h, K, cp, phase, out, k[0], k[1], k[2], k[3], k[4], aux)
        y = out.copy()
        t += h
        if not np.all(np.isfinite(y)):
            break
    return mins, int(r.codes[0]), float(r.duration[0])


def _load_drake(path, key):
    """(X, C, S, Drake outcomes, Drake x_end) kept in `path` for these arguments, or None."""
    import os
    if not path or not os.path.exists(path):
        return None
    with np.load(path) as d:
        if not np.array_equal(d["key"], key):
            raise SystemExit(f"{path} holds rows for other arguments (rows, accuracy, sigma, seed = {d['key']})")
        return d["X"], d["C"], d["S"], d["outcomes"], d["x_end"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=500)
    ap.add_argument("--accuracy", type=float, default=1e-6, help="Drake integrator accuracy (default 1e-6)")
    ap.add_argument("--sigma", type=float, default=3.0, help="slope std (deg) of the walks (default 3)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--drake", metavar="FILE", help="keep the rows and Drake's steps in FILE (npz; module docstring)")
    a = ap.parse_args(argv)
    if a.rows < 1:
        ap.error("--rows must be positive")

    from fivelink_drake.fast.stepmap import FAILURE_NAMES, FastStepMap, walk_rows
    fast = FastStepMap()
    key = np.array([a.rows, a.accuracy, a.sigma, a.seed])
    kept = _load_drake(a.drake, key)
    if kept is None:
        X, C, S = walk_rows(a.rows, fast, seed=a.seed, sigma_deg=a.sigma, walkers=min(64, a.rows))
    else:
        X, C, S, d_out, d_x = kept
    t = time.perf_counter()
    fr = fast.step_batch(X, C, S)
    t_fast = time.perf_counter() - t
    t = time.perf_counter()
    if kept is None:
        with Pool(a.workers, initializer=_init, initargs=(a.accuracy,)) as pool:
            dr = pool.map(_drake, list(zip(X, C, S)), chunksize=4)
        d_out = np.array([o for o, _, _ in dr])
        d_x = np.array([x for _, x, _ in dr])
        if a.drake:
            np.savez(a.drake, key=key, X=X, C=C, S=S, outcomes=d_out, x_end=d_x)
    t_drake = time.perf_counter() - t
    if kept is not None:
        print(f"rows and Drake steps read from {a.drake}")
    f_out = np.array([FAILURE_NAMES[c] for c in fr.codes])
    agree = d_out == f_out
    both_ok = agree & (f_out == "ok")
    diff = (fr.x_end - d_x) * DEG

    print(f"{a.rows} rows from walks (slopes N(0, {a.sigma}°), random controllers); Drake accuracy {a.accuracy:g}; "
          f"fast {t_fast:.2f} s, Drake {t_drake:.0f} s on {a.workers} processes")
    hdr = (f"{'controller':>10s} {'rows':>5s} {'agree':>6s} {'both ok':>8s} {'fail both':>9s} "
           f"{'max deg':>9s} {'med deg':>9s} {'max deg/s':>10s} {'med deg/s':>10s} {'within tol':>10s}")
    print(hdr)
    print("-" * len(hdr))
    for cid in sorted(set(C.tolist())) + ["all"]:
        m = np.ones(len(C), bool) if cid == "all" else (C == cid)
        ok = both_ok & m
        if ok.any():
            ang, rate = np.abs(diff[ok, :5]).max(1), np.abs(diff[ok, 5:]).max(1)
            within = int(np.sum((ang <= TOL_ANGLE) & (rate <= TOL_RATE)))
            stats = f"{ang.max():9.1e} {np.median(ang):9.1e} {rate.max():10.1e} {np.median(rate):10.1e} {within:>6d}/{ok.sum()}"
        else:
            stats = "-"
        print(f"{cid!s:>10s} {m.sum():5d} {int((agree & m).sum()):6d} {int(ok.sum()):8d} "
              f"{int((agree & m & (f_out != 'ok')).sum()):9d} {stats}")
    fails = {}
    for o in f_out[agree & (f_out != "ok")]:
        fails[str(o)] = fails.get(str(o), 0) + 1
    print(f"agreed failures by cause: {fails or 'none'}")

    bad = np.flatnonzero(~agree)
    print(f"\noutcome disagreements: {len(bad)}")
    for i in bad:
        mins, code_fine, dur = min_clearances(fast.h[fast.ids.index(int(C[i]))], X[i], int(C[i]), float(S[i]))
        print(f"  row {i}: controller {C[i]}, slope {S[i]:+.2f}°: fast {f_out[i]}, drake {d_out[i]}; "
              f"fast at h/4: {FAILURE_NAMES[code_fine]}; min clearance (m) stance_knee {mins[0]:.2e}, "
              f"swing_knee {mins[1]:.2e}, hip {mins[2]:.2e}, torso_top {mins[3]:.2e}; "
              f"duration {dur:.4f} s (timeout at 3 s)")
    off = np.flatnonzero(both_ok & ((np.abs(diff[:, :5]).max(1) > TOL_ANGLE) | (np.abs(diff[:, 5:]).max(1) > TOL_RATE)))
    print(f"state differences beyond ({TOL_ANGLE}°, {TOL_RATE}°/s): {len(off)}")
    for i in off[:20]:
        print(f"  row {i}: controller {C[i]}, slope {S[i]:+.2f}°: max |Δq| {np.abs(diff[i, :5]).max():.2e}°, "
              f"max |Δq̇| {np.abs(diff[i, 5:]).max():.2e}°/s")


if __name__ == "__main__":
    main()
