"""`fivelink design` (analysis.design): the box, the graded admissibility, the estimator, common
random numbers, the output file, and a design killed with SIGKILL and resumed."""
import dataclasses
import math
import os
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np
import pytest

from fivelink_drake.analysis.design import objective, search, space
from fivelink_drake.analysis.design.objective import WeightedTerrain, geometric_mle, nominal_check, violation
from fivelink_drake.analysis.design.search import DesignConfig, evaluate
from fivelink_drake.analysis.mesh.executors import SerialExecutor
from fivelink_drake.control.sets import load_controller_set
from fivelink_drake.model.spec import MODELS_DIR, load_model

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def limits_model(tmp_path_factory):
    """models/limits.toml if shipped, else a local copy of the literal model with the limits
    (±100 N m, friction µs 0.7 in the step and at impact, scuffing, lift-off)."""
    if (MODELS_DIR / "limits.toml").is_file():
        return load_model("limits")
    text = (MODELS_DIR / "literal.toml").read_text()
    for old, new in (('name = "literal"', 'name = "limits_local"'), ("torque_limit = inf", "torque_limit = 100.0"),
                     ("friction = false", "friction = true"), ("impact_friction = false", "impact_friction = true"),
                     ("scuff = false", "scuff = true"), ("liftoff = false", "liftoff = true")):
        assert old in text
        text = text.replace(old, new, 1)
    path = tmp_path_factory.mktemp("models") / "limits_local.toml"
    path.write_text(text)
    return load_model(path)


@pytest.fixture(scope="module")
def paper_box():
    literal = load_model("literal")
    cset = load_controller_set("paper", model=literal)
    return space.start_box(cset, "c1", space.PARAMETERS)


# --- the box ------------------------------------------------------------------------------------
def test_box_round_trip_and_bounds(paper_box):
    box, u0 = paper_box
    assert box.dim == 17 and np.all((u0 > 0) & (u0 < 1))
    assert box.values(u0) == pytest.approx(box.base, rel=1e-12)
    rng = np.random.default_rng(1)
    for u in rng.random((20, 17)):
        v = box.values(u)
        assert box.to_unit(v) == pytest.approx(u, abs=1e-12)
        for p, (lo, hi, _) in space.BOUNDS.items():
            assert lo <= v[p] <= hi
    assert box.values(np.full(17, 2.0))["k_q2"] == space.BOUNDS["k_q2"][1]  # clipped to the box
    mid = box.values(np.full(17, 0.5))
    assert mid["tau_q2"] == pytest.approx(math.sqrt(0.02 * 0.6))  # tau and k on log axes
    assert mid["q2_ref"] == pytest.approx(245.0)


def test_params_subsets_and_errors():
    assert space.parse_params("references") == space.REFERENCES
    assert space.parse_params("k,q5_ref") == ("q5_ref", "k_q2", "k_q3", "k_q4", "k_q5")
    with pytest.raises(space.DesignError, match="unknown parameter 'kq2'"):
        space.parse_params("kq2")
    box = space.Box(("q2_ref",), {**space.Box(space.PARAMETERS, {}).base, "q2_ref": 300.0})
    with pytest.raises(space.DesignError, match="q2_ref = 300 lies outside"):
        box.to_unit(box.base)


def test_candidate_entry_is_the_start_controller(paper_box):
    box, u0 = paper_box
    literal = load_model("literal")
    mine = space.candidate_set(box.entry(u0), "d", literal).params[0]
    c1 = load_controller_set("paper", model=literal).params[0]
    assert np.allclose(mine.as_array(), c1.as_array(), atol=1e-8)
    sub = space.Box(("q2_ref", "k_q3"), box.base)
    e = sub.entry([0.0, 1.0])
    assert e["q2_ref"] == 200.0 and e["k_q3"] == 200.0 and e["q5_ref"] == -60.0 and e["k_q2"] == 50.0


# --- admissibility ------------------------------------------------------------------------------
def _diag(peak=50.0, ratio=0.3, impulse=0.3, scuff=0.0, fn=100.0, lift=0.5):
    return types.SimpleNamespace(peak_torque=np.array([peak, 1.0, -2.0, 3.0]), max_friction_ratio=ratio,
                                 impulse_ratio=impulse, scuff_depth=scuff, min_normal_force=fn, liftoff_velocity=lift)


def test_violation_is_zero_inside_and_grows_with_the_excess(limits_model):
    assert violation(_diag(), limits_model, 0.03)[0] == 0.0
    terms = violation(_diag(peak=-194.0, ratio=1.358, scuff=0.02), limits_model, 0.03)[1]
    assert terms["torque"] == pytest.approx(1.0) and terms["friction"] == pytest.approx(1.0)
    assert terms["scuff"] == pytest.approx(2.0, abs=1e-3) and terms["impact_friction"] == 0.0  # less a 1 µm tolerance
    vs = [violation(_diag(ratio=r), limits_model, 0.03)[0] for r in (0.6, 0.8, 1.0, 2.0)]
    assert vs[0] == 0 and 0 < vs[1] < vs[2] < vs[3]
    assert violation(_diag(fn=-5.0), limits_model, 0.0)[1]["stance_liftoff"] >= 1
    assert violation(_diag(ratio=math.nan), limits_model, 0.0)[0] == objective.NO_GAIT
    # the literal model has no limits: nothing to violate but its knees/hip/torso
    assert violation(_diag(peak=400.0, ratio=3.0, scuff=0.05), load_model("literal"), 0.03)[0] == 0.0


def test_paper_controller_is_inadmissible_under_the_limits(paper_box, limits_model):
    box, u0 = paper_box
    c = nominal_check(box.entry(u0), "d", limits_model, 0.03)
    assert c["x"] is not None and 0 < c["violation"] < objective.NO_GAIT
    d = c["diagnostics"]  # issue 34's probe: 427 N m, |Ft/Fn| 2.79 on controller 1's level step
    assert d["peak_torque"] == pytest.approx(427, rel=0.03) and d["max_friction_ratio"] == pytest.approx(2.79, rel=0.03)
    assert c["terms"]["torque"] > 2 and c["terms"]["friction"] > 2
    assert nominal_check(box.entry(u0), "d", load_model("literal"), 0.03)["violation"] == 0.0
    falls = nominal_check(box.entry(np.r_[u0[:4], 1.0, u0[5:]]), "d", limits_model, 0.03)  # torso leaning back
    assert falls["x"] is None and falls["violation"] >= objective.NO_GAIT and "no level-ground gait" in falls["reason"]


def test_impact_margin_is_its_own(limits_model):
    """--impact-margin tightens only the impact impulse's bound: 0.5 |Pt/Pn| passes 3 % of µs 0.7,
    fails 30 %, and the step's friction ratio keeps the general margin."""
    assert violation(_diag(impulse=0.5), limits_model, 0.03)[0] == 0.0
    terms = violation(_diag(impulse=0.5, ratio=0.6), limits_model, 0.03, impact_margin=0.3)[1]
    assert terms["impact_friction"] == pytest.approx(0.5 / 0.49 - 1) and terms["friction"] == 0.0
    assert "impact_margin" not in DesignConfig().record() and DesignConfig(impact_margin=0.0).record()["impact_margin"] == 0.0


def test_energy_score_weighs_the_cost_of_transport():
    """S / (1 + w c): the life score at w = 0, lower for the costlier gait of two equal lives,
    and a ratio (a gait twice as costly needs more than twice the life at a large w)."""
    es = objective.energy_score
    assert es(300.0, 0.5, 0.0) == 300.0 and es(300.0, math.nan, 2.0) == 300.0
    assert es(300.0, 0.3, 2.0) > es(300.0, 0.6, 2.0) > 0
    assert es(300.0, 0.3, 1e6) / es(300.0, 0.6, 1e6) == pytest.approx(2.0, rel=1e-5)
    assert es(1.0, 10.0, 100.0) > 0  # an admissible candidate stays above every inadmissible one (-V < 0)
    assert "cot_weight" not in DesignConfig().record() and DesignConfig(cot_weight=0.5).record()["cot_weight"] == 0.5


def test_pareto_front_of_life_and_cost():
    from fivelink_drake.plots.design import pareto_front
    cost, life = np.array([0.3, 0.2, 0.5, 0.25, 0.45]), np.array([10.0, 5.0, 20.0, 4.0, 12.0])
    assert pareto_front(cost, life).tolist() == [1, 0, 4, 2]  # (0.25, 4) is dominated by (0.2, 5)


# --- the estimator and common random numbers --------------------------------------------------------
def test_geometric_mle_and_interval():
    r = geometric_mle(1000, 10)
    assert r["mean"] == 100 and r["ci95"][0] < 100 < r["ci95"][1]
    assert r["ci95"] == pytest.approx([54.4, 208.5], rel=0.01)  # 2T/chi2: (0.975; 22) = 36.78, (0.025; 20) = 9.59
    z = geometric_mle(500, 0)
    assert z["mean"] == math.inf and z["ci95"][1] == math.inf and z["ci95"][0] == pytest.approx(500 / 3.689, rel=1e-3)


def test_a_generation_shares_its_slopes(paper_box):
    """Two equal candidates of one generation walk the same lives (common random numbers); the
    next generation draws new slopes; an inadmissible candidate scores below both."""
    box, u0 = paper_box
    literal = load_model("literal")
    cfg = DesignConfig(lives=3, horizon=12, terrains=(WeightedTerrain(0.0, 4.0),))
    bad = np.r_[u0[:4], 1.0, u0[5:]]
    recs = evaluate(np.array([u0, u0, bad]), box, literal, cfg, 0, SerialExecutor())
    assert recs[0]["lives"] == recs[1]["lives"] and recs[0]["score"] == recs[1]["score"] >= 1
    assert recs[2]["lives"] is None and recs[2]["score"] < 0
    assert objective.generation_seed(0, 0, 0) != objective.generation_seed(0, 1, 0)
    rows = [search.evaluated_row(0, r) for r in recs]  # the record of every candidate (the trade-off figure)
    assert rows[0]["admissible"] and rows[0]["life"] == rows[0]["score"] and rows[0]["cot"] > 0
    assert rows[0]["peak_torque"] > 0 and rows[0]["impulse_ratio"] > 0 and rows[0]["violation"] == 0.0
    assert not rows[2]["admissible"] and rows[2]["life"] is None and rows[2]["violation"] > 0
    weighted = evaluate(np.array([u0]), box, literal, dataclasses.replace(cfg, cot_weight=2.0), 0, SerialExecutor())[0]
    assert weighted["life"] == recs[0]["score"]  # same lives (same generation's slopes), the score divided
    assert weighted["score"] == pytest.approx(recs[0]["score"] / (1 + 2.0 * rows[0]["cot"]))


# --- the command: output, bad input, kill -9 and resume -----------------------------------------
def _design(out, *extra, executor="serial"):
    return [sys.executable, "-m", "fivelink_drake.cli", "design", "--popsize", "4", "--generations", "3",
            "--lives", "3", "--horizon", "12", "--sigma0", "0.05", "--remeasure-lives", "4", "--remeasure-cap", "20",
            "--figure", "none", "--quiet", "--out", str(out), "--executor", executor, *extra]


def test_killed_design_resumes_to_the_same_result(tmp_path):
    """Uninterrupted (3 generations, on the process executor) and killed with SIGKILL after its
    first checkpoint, then resumed (serial) and extended from 2 to 3 generations: the same output
    file, byte for byte."""
    whole = subprocess.run(_design(tmp_path / "whole.toml", "--workers", "2", executor="process"), cwd=ROOT,
                           capture_output=True, text=True, timeout=900)
    assert whole.returncode == 0, whole.stderr
    ckpt = tmp_path / "cut.ckpt"
    proc = subprocess.Popen(_design(tmp_path / "cut.toml") + ["--generations", "2"], cwd=ROOT,
                            stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
    t0 = time.time()
    while not ckpt.exists() and proc.poll() is None and time.time() - t0 < 600:
        time.sleep(0.05)
    assert proc.poll() is None, "the design ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "cut.toml").exists()
    resumed = subprocess.run(_design(tmp_path / "cut.toml", "--resume"), cwd=ROOT, capture_output=True, text=True,
                             timeout=900)
    assert resumed.returncode == 0, resumed.stderr
    text = (tmp_path / "whole.toml").read_text()
    assert (tmp_path / "cut.toml").read_text() == text
    assert "objective history" in text and "re-measured on fresh seeds" in text
    cset = load_controller_set(tmp_path / "whole.toml")
    assert cset.names == ("designed",) and set(cset.gains[0]) == set(space.PARAMETERS[5:])


def test_bad_input_is_one_line(tmp_path):
    bad = subprocess.run(_design(tmp_path / "x.toml", "--params", "kq9"), cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown parameter 'kq9'" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    (tmp_path / "y.ckpt").write_bytes(b"not a pickle")
    bad = subprocess.run(_design(tmp_path / "y.toml", "--resume"), cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and "cannot be read" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_nominal_row_and_cost_of_transport(limits_model):
    """The table's row of the paper's controller 1: inadmissible under the limits, its commanded
    torque (not the clipped one) and a positive finite cost of transport."""
    from fivelink_drake.analysis.design.measure import nominal_row
    row = nominal_row(load_controller_set("paper", model=limits_model), "c1", limits_model)
    assert not row["admissible"] and row["peak_torque"] > 300 and row["friction"] > 2
    assert 0 < row["cot"] < 10 and row["speed"] == pytest.approx(0.874, rel=0.03)


def test_combine_takes_one_controller_of_a_set(tmp_path):
    """output.combine: FILE:NAME takes controller NAME of FILE and its own header section only."""
    from fivelink_drake.analysis.design.output import combine
    starts = ROOT / "configs" / "controllers" / "design_starts.toml"
    text = combine(tmp_path / "one.toml", [f"{starts}:down"], name="one")
    cset = load_controller_set(tmp_path / "one.toml")
    whole = load_controller_set(starts)
    i = whole.names.index("down")
    assert cset.names == ("down",) and cset.references[0] == whole.references[i] and cset.gains[0] == whole.gains[i]
    assert "controller 'down'" in text and "controller 'level'" not in text
