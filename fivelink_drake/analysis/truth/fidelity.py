"""The fidelity study: the paper's checkable claims, measured on model variants.

Saglam & Byl (ICRA 2013) make claims that a reproduction can check by simulation alone. Each
claim is a row; `evaluate(model)` measures every row on one model variant with the compiled
map (full simulation, never the chain), and `study(variants)` tabulates many variants.

Claims (`CLAIMS`; a row passes when its test holds):

* ``table5_*`` — Table V's four full-simulation means (mean steps before failure from the
  controller's nominal state, slopes ~ N(µ, σ)) within a factor of 2 of the paper's;
* ``c1_level`` — controller 1 outlives controller 2 near level ground (N(0°, 2°));
* ``simple_wins`` — the simple switching (controller 1 when the noisy one-step slope estimate
  lies in the band, else controller 2; σn = 1°) outlives both fixed controllers, its 95%
  interval above the better one's mean, at some mean slope of Fig. 9's σ = 2° panel
  (µ ∈ {−6°, −4°, 0°, 4°, 6°}, where both fixed controllers fail within the cap; bands (−1°, 0°)
  and (−2°, 2°));
* ``c1_faster`` — controller 1's nominal level gait is the faster (step length / duration);
* ``clearance`` — the swing foot never goes below the ground before touchdown is armed, on
  level ground and on ±5° steps from each nominal state (scuff depth 0);
* ``friction`` — the stance foot's peak |Ft/Fn| on the nominal level steps is within µs (0.7);
* ``fig4_ranges`` — both nominal pre-impact states inside Fig. 4's ranges (q1 195°–215°,
  q̇1 −150…−90 °/s);
* ``safe_bounds`` — Figs. 7–8's bounds, checked by simulation as a necessary condition: no fall
  in `SAFE_LIVES` lives of `SAFE_STEPS` steps from the nominal state with slopes uniform on the
  paper's bounds (controller 1 −7°…4°, controller 2 −10°…3°, random switching −5°…3°). The paper's
  claim is a safe *set* for every sequence; random sequences can refute it, not prove it.

Means use every launched life to its failure or to `max_steps`, then the exponential MLE
(Σ lengths / failures, `LifeTable`), which each entry names. A variant whose controller cannot
settle on level ground fails every row that needs it, with the reason.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .montecarlo import SlopeSampler, simulate_lives

TABLE_V = {"table5_c1_m4": (1, -4.0, 1.5, 871.75), "table5_c1_0": (1, 0.0, 3.0, 87.32),
           "table5_c2_4": (2, 4.0, 2.0, 18.88), "table5_c2_5": (2, 5.0, 1.0, 9.693)}
FIG9_SIGMA, FIG9_MUS = 2.0, (-6.0, -4.0, 0.0, 4.0, 6.0)
BANDS = ((-1.0, 0.0), (-2.0, 2.0))
SIGMA_N = 1.0
FIG4 = {"q1_deg": (195.0, 215.0), "qd1_deg_s": (-150.0, -90.0)}
SAFE = {"1": (-7.0, 4.0), "2": (-10.0, 3.0), "random": (-5.0, 3.0)}
SAFE_LIVES, SAFE_STEPS = 50, 200
CLEARANCE_SLOPES = (-5.0, 0.0, 5.0)
CLAIMS = (*TABLE_V, "c1_level", "simple_wins", "c1_faster", "clearance", "friction", "fig4_ranges", "safe_bounds")
DEG = 180 / math.pi


@dataclasses.dataclass(frozen=True)
class UniformSlopes:
    """Per-step slopes uniform on [lo, hi] deg (the bounded noise of Figs. 7–8)."""

    lo: float
    hi: float

    def draw(self, rng, n: int = 1):
        return rng.uniform(self.lo, self.hi, n)


class Study:
    """One variant's measurements, each simulated once (`mean`, `gait` memoize)."""

    def __init__(self, model, lives: int = 200, max_steps: int = 2000, seed: int = 0):
        from ...control.sets import model_controllers
        from ..executors import step_map
        self.model, self.lives, self.max_steps, self.seed = model, lives, max_steps, seed
        self.fast = step_map(model, model_controllers(model))
        self._means, self._nominal = {}, {}

    def nominal(self, cid: int):
        """(state, None) or (None, why): the controller's settled level-ground state."""
        if cid not in self._nominal:
            from ...nominal import nominal_state
            try:
                self._nominal[cid] = (nominal_state(cid, self.fast.step, self.fast.controllers), None)
            except (RuntimeError, ValueError) as err:  # it falls, or its reference guess is no state at all
                self._nominal[cid] = (None, f"controller {cid} has no level-ground gait: {err}")
        return self._nominal[cid]

    def mean(self, controller, slopes, lives=None, max_steps=None) -> dict:
        """{mean, ci95, censored, lives} of `controller` ("1", "2", "random" or a policy) on
        `slopes`, from controller 1's nominal state for a policy, else the controller's."""
        key = (str(controller), repr(slopes), lives, max_steps)
        if key not in self._means:
            start = int(controller) if str(controller).isdigit() else 1
            x0, why = self.nominal(start)
            if x0 is None:
                self._means[key] = {"error": why}
            else:
                t = simulate_lives(x0, lives or self.lives, slopes, controller, ids=self.model.controller_ids,
                                   max_steps=max_steps or self.max_steps, seed=self.seed, model=self.model)
                m, hw, _ = t.mean_ci()
                self._means[key] = {"mean": m, "ci95": [m - hw, m + hw], "censored": int(t.censored.sum()),
                                    "lives": len(t.lengths), "estimator": t.estimator, "causes": dict(t.causes)}
        return self._means[key]

    def gait(self, cid: int) -> dict:
        """The nominal level step's numbers (deg, deg/s, m/s, m) and the ±5° steps' scuffing."""
        x0, why = self.nominal(cid)
        if x0 is None:
            return {"error": why}
        r = self.fast.step_batch(np.repeat(x0[None], len(CLEARANCE_SLOPES), 0), cid, list(CLEARANCE_SLOPES))
        level = CLEARANCE_SLOPES.index(0.0)
        return {"q1_deg": float(x0[0] * DEG), "qd1_deg_s": float(x0[5] * DEG),
                "speed_m_s": float(r.length[level] / r.duration[level]), "step_m": float(r.length[level]),
                "friction_ratio": float(r.max_friction_ratio[level]),
                "peak_torque_nm": r.peak_torque[level].round(1).tolist(),
                "scuff_cm": {f"{s:g}": float(d * 100) for s, d in zip(CLEARANCE_SLOPES, r.scuff_depth)},
                "codes": r.codes.tolist()}


def _row(value, passed, text, **extra):
    return {"value": value, "pass": bool(passed), "text": text, **extra}


def _fails(why):
    return _row(None, False, f"not measurable: {why}")


def evaluate(model, lives: int = 200, max_steps: int = 2000, seed: int = 0, progress=None, only=None,
             previous=None) -> dict:
    """Every claim of `CLAIMS` measured on `model` (module docstring): {claim: row}, plus
    ``gait`` (both nominal steps), ``measurements`` (every simulated mean) and ``score`` (rows
    passed). only: measure just these claims and keep the rest from `previous` (an earlier
    result of the same model and settings)."""
    say = progress or (lambda text: None)
    st = Study(model, lives, max_steps, seed)
    rows = dict(previous["rows"]) if previous else {}
    todo = [c for c in CLAIMS if only is None or c in only or c not in rows]
    for key, (cid, mu, sigma, paper) in TABLE_V.items():
        if key in todo:
            say(f"{model.name}: {key}")
            rows[key] = _table_v(st.mean(str(cid), SlopeSampler(mu, sigma)), paper)
    if "c1_level" in todo:
        say(f"{model.name}: c1_level")
        rows["c1_level"] = _c1_level(st)
    if "simple_wins" in todo:
        say(f"{model.name}: simple_wins")
        rows["simple_wins"] = _simple_wins(st)
    gaits = {c: st.gait(c) for c in (1, 2)}
    rows.update({k: v for k, v in _gait_rows(gaits, model.mu_s).items() if k in todo})
    if "safe_bounds" in todo:
        say(f"{model.name}: safe_bounds")
        rows["safe_bounds"] = _safe_bounds(st)
    rows = {c: rows[c] for c in CLAIMS}
    measured = dict(previous.get("measurements", {})) if previous else {}
    measured.update({" ".join(k[:2]): v for k, v in st._means.items()})
    return {"model": model.summary(), "rows": rows, "gait": gaits, "score": sum(r["pass"] for r in rows.values()),
            "settings": {"lives": lives, "max_steps": max_steps, "seed": seed}, "measurements": measured}


def _table_v(m, paper):
    if "error" in m:
        return _fails(m["error"])
    return _row(m["mean"], 0.5 <= m["mean"] / paper <= 2.0, f"{m['mean']:.4g} vs paper {paper:g} ({m['mean'] / paper:.2f}x)"
                + (f", {m['censored']} of {m['lives']} censored" if m["censored"] else ""),
                ci95=m["ci95"], censored=m["censored"], paper=paper)


def _c1_level(st):
    level = {c: st.mean(c, SlopeSampler(0.0, FIG9_SIGMA)) for c in ("1", "2")}
    if any("error" in m for m in level.values()):
        return _fails("; ".join(m["error"] for m in level.values() if "error" in m))
    a, b = level["1"]["mean"], level["2"]["mean"]
    if math.isinf(a) and math.isinf(b):
        return _fails(f"neither controller failed in {st.lives} lives of {st.max_steps} steps on N(0,2)")
    cens = ", ".join(f"C{c} {m['censored']} censored" for c, m in level.items() if m["censored"])
    return _row(a / b, a > b, f"N(0,2): C1 {a:.4g} vs C2 {b:.4g}" + (f" ({cens})" if cens else ""))


def _gait_rows(gaits, mu_s) -> dict:
    bad = "; ".join(g["error"] for g in gaits.values() if "error" in g)
    if bad:
        return {key: _fails(bad) for key in ("c1_faster", "clearance", "friction", "fig4_ranges")}
    v1, v2 = gaits[1]["speed_m_s"], gaits[2]["speed_m_s"]
    depth = max(max(g["scuff_cm"].values()) for g in gaits.values())
    ratio = max(g["friction_ratio"] for g in gaits.values())
    inside = all(FIG4["q1_deg"][0] <= g["q1_deg"] <= FIG4["q1_deg"][1]
                 and FIG4["qd1_deg_s"][0] <= g["qd1_deg_s"] <= FIG4["qd1_deg_s"][1] for g in gaits.values())
    return {"c1_faster": _row(v1 / v2, v1 > v2, f"C1 {v1:.2f} m/s vs C2 {v2:.2f} m/s"),
            "clearance": _row(depth, depth <= 0.0, f"deepest swing foot before arming {depth:.2f} cm (level, ±5°)"),
            "friction": _row(ratio, ratio <= mu_s, f"peak |Ft/Fn| {ratio:.2f} vs µs {mu_s:g}"),
            "fig4_ranges": _row(inside, inside, "; ".join(
                f"C{c} q1 {g['q1_deg']:.1f}°, q̇1 {g['qd1_deg_s']:.0f}°/s" for c, g in gaits.items()))}


def _simple_wins(st: Study) -> dict:
    """The largest ratio simple / best fixed controller over Fig. 9's σ = 2 panel's `FIG9_MUS`,
    where both fixed controllers failed at least once (an uncensored comparison)."""
    from ..questions.policies import SimpleSwitching
    best, unresolved = None, []
    for mu in FIG9_MUS:
        fixed = [st.mean(c, SlopeSampler(mu, FIG9_SIGMA)) for c in ("1", "2")]
        if any("error" in m for m in fixed):
            return _fails("; ".join(m["error"] for m in fixed if "error" in m))
        top = max(m["mean"] for m in fixed)
        if math.isinf(top):
            unresolved.append(mu)
            continue
        for band in BANDS:
            s = st.mean(SimpleSwitching(SIGMA_N, band), SlopeSampler(mu, FIG9_SIGMA))
            gain = s["mean"] / top
            if best is None or gain > best[0]:
                best = (gain, mu, band, s["mean"], top, s["ci95"][0] > top)
    skipped = f"; µ {', '.join(f'{m:g}' for m in unresolved)} unresolved (no fall in the cap)" if unresolved else ""
    if best is None:
        return _fails("every µ unresolved" + skipped)
    gain, mu, band, simple, top, clear = best
    return _row(gain, clear, f"best: µ {mu:g}, band {band[0]:g}…{band[1]:g}: simple {simple:.4g} vs best fixed "
                             f"{top:.4g} ({gain:.2f}x{', its 95% interval above' if clear else ''}){skipped}")


def _safe_bounds(st: Study) -> dict:
    falls = {}
    for c, (lo, hi) in SAFE.items():
        m = st.mean(c, UniformSlopes(lo, hi), lives=SAFE_LIVES, max_steps=SAFE_STEPS)
        if "error" in m:
            return _fails(m["error"])
        falls[c] = SAFE_LIVES - m["censored"]
    ok = not any(falls.values())
    return _row(falls, ok, "lives that fell (of %d, %d steps): " % (SAFE_LIVES, SAFE_STEPS)
                + ", ".join(f"C{c} {n}" if c.isdigit() else f"{c} {n}" for c, n in falls.items()))


# --- many variants: the table ---------------------------------------------------------------------
CLAIM_TITLES = {"table5_c1_m4": "Table V: C1 N(−4, 1.5) ≈ 871.75 (±2×)", "table5_c1_0": "Table V: C1 N(0, 3) ≈ 87.32 (±2×)",
                "table5_c2_4": "Table V: C2 N(4, 2) ≈ 18.88 (±2×)", "table5_c2_5": "Table V: C2 N(5, 1) ≈ 9.693 (±2×)",
                "c1_level": "C1 outlives C2 near level ground, N(0, 2)",
                "simple_wins": "simple switching beats both (Fig. 9, σ = 2)", "c1_faster": "C1 walks faster",
                "clearance": "swing foot never below ground before arming", "friction": "friction within µs = 0.7",
                "fig4_ranges": "Fig. 4 ranges (q1 195–215°, q̇1 −150…−90 °/s)",
                "safe_bounds": "Figs. 7–8 bounds walked without a fall (simulation proxy)"}


def study(names, path, lives=200, max_steps=2000, seed=0, progress=None, base=None, refresh=None) -> dict:
    """`evaluate` each variant of `names` (`model.variants`), saving the JSON at `path` after
    each one (a rerun skips the variants already there with the same settings: resumable;
    `refresh`: claims to measure again on those)."""
    import json
    from pathlib import Path

    from ..mesh.artifact import atomic_write_text, json_ready
    from ...model.spec import variant_model
    path = Path(path)
    done = json.loads(path.read_text()) if path.exists() else {}
    settings = {"lives": lives, "max_steps": max_steps, "seed": seed}
    for name in names:
        model = variant_model(name, base)
        old = done.get(name)
        same = old is not None and old.get("settings") == settings and old["model"]["digest"] == model.digest()
        if same and not refresh:
            continue
        done[name] = evaluate(model, lives, max_steps, seed, progress, only=refresh if same else None,
                              previous=old if same else None)
        atomic_write_text(path, json.dumps(json_ready(done), indent=1))
    return done


SHORT_TITLES = {"table5_c1_m4": "V: C1 N(−4,1.5)", "table5_c1_0": "V: C1 N(0,3)", "table5_c2_4": "V: C2 N(4,2)",
                "table5_c2_5": "V: C2 N(5,1)", "c1_level": "C1 > C2 level", "simple_wins": "simple wins",
                "c1_faster": "C1 faster", "clearance": "clearance", "friction": "friction", "fig4_ranges": "Fig. 4",
                "safe_bounds": "Figs. 7–8"}
