"""`make contact-parity`: the rigid-impact idealization measured against Drake's compliant contact.

Rows: pre-impact states of fast-engine walks of controllers 1 and 2 on slopes N(0, σ_rows)
(seeded), each with the slope of the step that follows it; every row is stepped by the compliant
engine (`sim.contact.ContactWalker`, ``--engine contact``) and by the rigid compiled map
(`fast.walker.FastWalker`, the literal model, no optional failures), and the next pre-impact
states are compared (angles in deg, rates in deg/s, the largest entry of each):

(a) µs = µk = 10 (no slip), point-contact stiffness k over two decades (1e5, 1e6, 1e7 N/m):
    the error against the rigid map per stiffness, and the share of rows both engines walk
    within 1° and 10 °/s; then at the stiffest k with other plant periods (--time-steps) on the
    first --rows-h rows, beside the default period on the same rows;
(b) µs = µk = 0.7 (Table I), k = the model's: how often the stance foot slides (> 1 mm: onset;
    > slip_distance_m = 1 cm: the ``slip`` failure), when in the step, and whether the rigid
    map's friction demand predicts it (slip predicted when max |Ft/Fn| > µs during the swing or
    the impact impulse's |Ft/Fn| > µs);
(d) the slip prediction made discriminating: each row gets its own µs = µk, the row's rigid friction
    demand D (the larger of max |Ft/Fn| during the swing and the impact impulse's |Ft/Fn|) times
    a factor cycling over --factors (some below 1, some above), rounded to 0.05; predicted
    "slides" when D > µ; checked against the contact engine's slide > --slide-mm (1 mm) within the
    step; the confusion table, overall and per factor. The first run (factors 0.5 … 2) slid only
    at factor 0.5 (the compliant walker's own peak |Ft/Fn| is ~20% below the rigid map's, and a
    brief excess slides < 1 mm), so the scaled prediction alpha D > µ with alpha = 0.5 was fixed
    from it and is checked on the second run's factors (0.25 … 1.3);
(c) mean steps before failure of fixed controllers on slopes N(0, σ) from the controller's level
    gait, by the contact engine (µs = 0.7, the literal model's [contact]) and by the fast engine on
    the same slopes (same seeds) and on more lives; every life runs to its failure or to
    --cap steps (censored; the reported mean is the restricted mean of min(T, cap), with the
    number censored).

Everything is written to OUT/parity.json (resumable: finished parts and rows are kept and
skipped when run again) and printed as tables.

    python scripts/contact_parity.py [--rows 200] [--stiffness 1e5 1e6 1e7] [--lives 20] [--cap 150]
                                     [--questions 1:4 2:5] [--parts abc] [--out out/contact_parity]
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

DEG = 180.0 / math.pi
TOL_ANGLE, TOL_RATE = 1.0, 10.0  # deg, deg/s: the targets of docs/contact.md


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", type=int, default=200, help="pre-impact rows, half per controller")
    p.add_argument("--stiffness", type=float, nargs="+", default=[1e5, 1e6, 1e7], help="N/m, part (a)")
    p.add_argument("--time-steps", type=float, nargs="*", default=[0.001],
                   help="s: part (a) again at the stiffest k with these plant periods, on the first --rows-h rows")
    p.add_argument("--rows-h", type=int, default=40)
    p.add_argument("--sigma-rows", type=float, default=1.0, help="deg: slopes of the walks the rows come from")
    p.add_argument("--lives", type=int, default=20, help="contact-engine lives per question, part (c)")
    p.add_argument("--fast-lives", type=int, default=2000, help="fast-engine lives per question, part (c)")
    p.add_argument("--cap", type=int, default=150, help="steps at which a life is censored, part (c)")
    p.add_argument("--questions", nargs="+", default=["1:4", "2:5"],
                   help="part (c): CONTROLLER:SIGMA_DEG, fixed controller on slopes N(0, sigma)")
    p.add_argument("--mu", type=float, default=None, help="part (c): the contact engine's µs = µk (default: the model's, 0.7)")
    p.add_argument("--factors", type=float, nargs="+", default=[0.5, 0.7, 0.9, 1.1, 1.4, 2.0],
                   help="part (d): µ of row i = D_i x factors[i mod len], D_i the rigid demand")
    p.add_argument("--slide-mm", type=float, default=1.0, help="part (d): a slide beyond this (mm) counts as slipping")
    p.add_argument("--alpha", type=float, default=0.5,
                   help="part (d): also predict a slide when alpha D > µ (0.5: fixed from the first run's factors 0.5-2)")
    p.add_argument("--parts", default="abc", help="any of a, b, c, d")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out/contact_parity")
    return p.parse_args(argv)


class Store:
    """parity.json: results kept across runs (resume)."""

    def __init__(self, out):
        self.path = Path(out) / "parity.json"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.data = json.loads(self.path.read_text()) if self.path.is_file() else {}

    def save(self):
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.data, indent=1))
        tmp.replace(self.path)


def model_with(**contact_keys):
    """The literal model with table_i.mu_s and [contact] keys replaced (``mu_s=``, others by name)."""
    from fivelink_drake.model.spec import load_model, patched
    changes = {("table_i." if k == "mu_s" else "contact.") + k: float(v) for k, v in contact_keys.items()}
    return patched(load_model(), changes, "parity") if changes else load_model()


def level_gait(controller, steps=30):
    """The controller's level fixed point by the fast engine (the lives' start)."""
    from fivelink_drake.control.params import CONTROLLERS
    from fivelink_drake.engines import make_walker
    from fivelink_drake.nominal import reference_guess
    return make_walker("fast").walk(reference_guess(CONTROLLERS[controller]), steps, controller).records[-1].x_pre


def make_rows(n, sigma, seed):
    """n rows (x_pre, controller, slope_deg), half per controller, from fast walks on N(0, σ) slopes."""
    from fivelink_drake.engines import make_walker
    from fivelink_drake.model.terrain import RandomSlopes
    fast = make_walker("fast")
    rows = []
    for c in (1, 2):
        x0, k = level_gait(c), 0
        while sum(r[1] == c for r in rows) < n // 2:
            terrain = RandomSlopes(0.0, sigma, seed=1000 * seed + 100 * c + k)
            log = fast.walk(x0, 60, c, terrain)
            for r in log.steps[5:]:
                if sum(q[1] == c for q in rows) < n // 2:
                    rows.append((r.x_pre.tolist(), c, terrain.slope(r.index + 1)))
            k += 1
    return rows


def rigid_steps(rows):
    from fivelink_drake.engines import make_walker
    fast = make_walker("fast")
    return [fast.step(np.array(x), c, s) for x, c, s in rows]


def contact_rows(store, key, rows, model, rigid, log_every=20):
    """Step every row on the contact engine of `model`; per row {ok, angle, rate, slide, onset,
    failure, duration} against the rigid record; kept in store[key] (resumed)."""
    from fivelink_drake.sim.contact import ContactWalker
    done = store.data.setdefault(key, [])
    walker, t0 = ContactWalker(model=model), time.time()
    for i in range(len(done), len(rows)):
        x, c, s = rows[i]
        r, f = walker.step(np.array(x), c, s), rigid[i]
        _, slide, onset = walker.slides[-1]
        both = r.failure is None and f.failure is None
        e = np.abs(r.x_pre - f.x_pre) * DEG if both else np.full(10, np.nan)
        done.append({"controller": c, "slope": s, "failure": r.failure, "rigid_failure": f.failure,
                     "angle": float(e[:5].max()), "rate": float(e[5:].max()), "slide": slide,
                     "onset": onset, "duration": r.diagnostics.duration, "rigid_duration": f.diagnostics.duration})
        if (i + 1) % log_every == 0 or i + 1 == len(rows):
            store.save()
            print(f"  {key}: {i + 1}/{len(rows)} rows, {time.time() - t0:.0f} s", flush=True)
    return done


def summarize_a(res):
    both = [r for r in res if r["failure"] is None and r["rigid_failure"] is None]
    a = np.array([r["angle"] for r in both]) if both else np.zeros(0)
    q = np.array([r["rate"] for r in both]) if both else np.zeros(0)
    ok = float(np.mean((a <= TOL_ANGLE) & (q <= TOL_RATE))) if both else math.nan
    pct = (lambda v, p: float(np.percentile(v, p)) if len(v) else math.nan)
    return {"rows": len(res), "both_walk": len(both), "contact_failures": _count(r["failure"] for r in res),
            "angle_median": pct(a, 50), "angle_p95": pct(a, 95), "angle_max": pct(a, 100),
            "rate_median": pct(q, 50), "rate_p95": pct(q, 95), "rate_max": pct(q, 100), "within_tol": ok}


def _count(names):
    out = {}
    for n in names:
        if n is not None:
            out[n] = out.get(n, 0) + 1
    return out


def summarize_b(res, rigid, mu):
    """Slip frequency and timing, and the rigid map's prediction of it."""
    ratio = np.array([f.diagnostics.max_friction_ratio for f in rigid])
    impulse = np.array([f.diagnostics.impulse_ratio for f in rigid])
    predicted = ~(ratio <= mu) | ~(impulse <= mu)
    out = {}
    for label, slipped in (("slide>1mm", np.array([r["slide"] > 1e-3 for r in res])),
                           ("slip failure", np.array([r["failure"] == "slip" for r in res]))):
        for c in (1, 2):
            m = np.array([r["controller"] == c for r in res])
            if not m.any():
                continue
            out[f"{label} c{c}"] = {"rows": int(m.sum()), "slipped": int(slipped[m].sum()),
                                    "predicted": int(predicted[m].sum()),
                                    "agree": float(np.mean(slipped[m] == predicted[m]))}
        out[f"{label} all"] = {"rows": len(res), "slipped": int(slipped.sum()), "predicted": int(predicted.sum()),
                               "agree": float(np.mean(slipped == predicted))}
    onset = np.array([r["onset"] / r["duration"] for r in res if r["duration"] and not math.isnan(r["onset"])])
    out["onset_fraction_of_step"] = {"n": len(onset), "median": float(np.median(onset)) if len(onset) else math.nan,
                                     "share_in_first_10pct": float(np.mean(onset < 0.1)) if len(onset) else math.nan}
    out["contact_failures"] = _count(r["failure"] for r in res)
    return out


def demand(record):
    """The rigid map's friction demand of a step: max(max |Ft/Fn| in the swing, impulse |Ft/Fn|)."""
    d = record.diagnostics
    return float(np.nanmax([d.max_friction_ratio, d.impulse_ratio]))


def row_mu(D, i, factors):
    """Row i's µ: D x factors[i mod len], rounded to 0.05 (so that walkers are shared), at least 0.05
    (10 where D is not finite: a pulling stance foot, predicted to slide at any µ)."""
    if not math.isfinite(D):
        return 10.0
    return max(0.05, round(D * factors[i % len(factors)] / 0.05) * 0.05)


def part_d(store, rows, rigid, factors, slide_mm, alpha, log_every=20):
    """Per row at its own µ: the contact engine's slide against the prediction D > µ."""
    from fivelink_drake.sim.contact import ContactWalker
    key = "d " + ",".join(f"{f:g}" for f in factors)
    done, walkers, t0 = store.data.setdefault(key, []), {}, time.time()
    for i in range(len(done), len(rows)):
        x, c, s = rows[i]
        D = demand(rigid[i])
        mu = row_mu(D, i, factors)
        if mu not in walkers:
            walkers[mu] = ContactWalker(model=model_with(mu_s=mu))
        w = walkers[mu]
        r = w.step(np.array(x), c, s)
        _, slide, onset = w.slides[-1]
        done.append({"controller": c, "demand": D, "mu": mu, "factor": factors[i % len(factors)],
                     "slide": slide, "onset": onset, "failure": r.failure})
        if (i + 1) % log_every == 0 or i + 1 == len(rows):
            store.save()
            print(f"  {key}: {i + 1}/{len(rows)} rows, {time.time() - t0:.0f} s", flush=True)
    return summarize_d(done, slide_mm, alpha)


def summarize_d(res, slide_mm, alpha=0.5):
    """Confusion of "D > µ" against "slid > slide_mm", overall, per controller and per factor; and
    of the scaled prediction "alpha D > µ" (``scaled_*``; alpha fixed from an earlier run, module docstring)."""
    def confusion(pred, slid, prefix=""):
        return {prefix + "predicted_and_slid": int(np.sum(pred & slid)), prefix + "predicted_not_slid": int(np.sum(pred & ~slid)),
                prefix + "not_predicted_slid": int(np.sum(~pred & slid)),
                prefix + "not_predicted_not_slid": int(np.sum(~pred & ~slid)),
                prefix + "agree": float(np.mean(pred == slid)) if len(pred) else math.nan}

    def table(sel):
        pred = np.array([r["demand"] > r["mu"] for r in sel], bool)
        scaled = np.array([alpha * r["demand"] > r["mu"] for r in sel], bool)
        slid = np.array([r["slide"] > slide_mm * 1e-3 for r in sel], bool)
        return {"rows": len(sel), **confusion(pred, slid), **confusion(scaled, slid, f"scaled {alpha:g}: "),
                "slide_mm_median": float(np.median([r["slide"] * 1e3 for r in sel])) if sel else math.nan,
                "slide_mm_max": float(np.max([r["slide"] * 1e3 for r in sel])) if sel else math.nan,
                "slip_failures": int(sum(r["failure"] == "slip" for r in sel))}
    out = {"slide_mm": slide_mm, "alpha": alpha, "all": table(res)}
    for c in (1, 2):
        out[f"c{c}"] = table([r for r in res if r["controller"] == c])
    for f in sorted({r["factor"] for r in res}):
        out[f"factor {f:g}"] = table([r for r in res if r["factor"] == f])
    return out


def lives(engine_walker, x0, c, sigma, seeds, cap):
    """Steps walked before failure (censored at cap) and the failure names, one life per seed."""
    from fivelink_drake.model.terrain import RandomSlopes
    T, names = [], []
    for seed in seeds:
        log = engine_walker.walk(x0, cap, c, RandomSlopes(0.0, sigma, seed=seed))
        T.append(len(log.steps))
        names.append(log.failure)
    return T, names


def life_summary(T, names, cap):
    T = np.array(T, float)
    n = len(T)
    return {"lives": n, "restricted_mean": float(T.mean()) if n else math.nan,
            "stderr": float(T.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan,
            "censored": int(np.sum([f is None for f in names])), "cap": cap, "failures": _count(names)}


def part_c(store, args):
    from fivelink_drake.engines import make_walker
    from fivelink_drake.sim.contact import ContactWalker
    res = store.data.setdefault("c", {})
    fast = make_walker("fast")
    for question in args.questions:
        c, sigma = int(question.split(":")[0]), float(question.split(":")[1])
        key = f"c{c} sigma{sigma:g}" + ("" if args.mu is None else f" mu{args.mu:g}")
        if key in res and res[key]["contact"]["lives"] >= args.lives:
            continue
        x0, t0 = level_gait(c), time.time()
        seeds = [10_000 + i for i in range(args.lives)]
        model = model_with() if args.mu is None else model_with(mu_s=args.mu)
        Tc, nc = lives(ContactWalker(model=model), x0, c, sigma, seeds, args.cap)
        Tf, nf = lives(fast, x0, c, sigma, seeds, args.cap)
        Tm, nm = lives(fast, x0, c, sigma, range(20_000, 20_000 + args.fast_lives), args.cap)
        res[key] = {"contact": life_summary(Tc, nc, args.cap), "fast_same_seeds": life_summary(Tf, nf, args.cap),
                    "fast_more_lives": life_summary(Tm, nm, args.cap), "contact_steps": int(sum(Tc)),
                    "contact_wall_s": time.time() - t0}
        store.save()
        print(f"  (c) {key}: {json.dumps(res[key])}", flush=True)


def main(argv=None):
    args = parse_args(argv)
    store = Store(args.out)
    t0 = time.time()
    if "rows" not in store.data or len(store.data["rows"]) != args.rows:
        store.data = {"rows": make_rows(args.rows, args.sigma_rows, args.seed)}
        store.save()
    rows = [(np.array(x), c, s) for x, c, s in store.data["rows"]]
    rigid = rigid_steps(rows)
    print(f"rows: {len(rows)} ({sum(r[1] == 1 for r in rows)} of controller 1); rigid map: "
          f"{sum(f.failure is None for f in rigid)} walk", flush=True)
    if "a" in args.parts:
        table = {}
        for k in args.stiffness:
            res = contact_rows(store, f"a k={k:g}", rows, model_with(mu_s=10.0, stiffness_N_m=k), rigid)
            table[f"{k:g}"] = summarize_a(res)
        k, n = max(args.stiffness), args.rows_h
        for h in args.time_steps:
            res = contact_rows(store, f"a k={k:g} h={h:g}", rows[:n], model_with(mu_s=10.0, stiffness_N_m=k, time_step_s=h),
                               rigid[:n])
            table[f"{k:g}, h = {h:g} s, first {n} rows"] = summarize_a(res)
            table[f"{k:g}, h = default, first {n} rows"] = summarize_a(store.data[f"a k={k:g}"][:n])
        store.data["summary_a"] = table
        store.save()
        print("(a) mu = 10: next pre-impact state, contact vs rigid (deg, deg/s)")
        for k, v in table.items():
            print(f"  k = {k:>6} N/m: {json.dumps(v)}")
    if "b" in args.parts:
        res = contact_rows(store, "b mu=0.7", rows, model_with(mu_s=0.7), rigid)
        store.data["summary_b"] = summarize_b(res, rigid, 0.7)
        store.save()
        print("(b) mu_s = mu_k = 0.7:", json.dumps(store.data["summary_b"], indent=1))
    if "d" in args.parts:
        store.data["summary_d"] = part_d(store, rows, rigid, args.factors, args.slide_mm, args.alpha)
        store.save()
        print("(d) per-row mu around the rigid demand:", json.dumps(store.data["summary_d"], indent=1))
    if "c" in args.parts:
        part_c(store, args)
    print(f"done in {time.time() - t0:.0f} s; {store.path}")


if __name__ == "__main__":
    main()
