"""Controller sets as data (control.sets, control.family, gaits): the file format, its one-line
errors, the generator and the shipped families."""
import dataclasses

import numpy as np
import pytest

from fivelink_drake.control.family import DEFAULT_RANGES, grid_family, lhs_family
from fivelink_drake.control.params import CONTROLLERS, controllers_digest, controllers_from_model
from fivelink_drake.control.sets import (ControllerSetError, available_controller_sets, load_controller_set,
                                         parse_controller_set)
from fivelink_drake.gaits import check_level_gaits, load_walking_set, settle_family, step_map
from fivelink_drake.model.spec import load_model

C3 = """
[controllers.c3]
q2_ref = 255.0
q3_ref = 0.0
q4_ref1 = -45.0
q4_ref2 = 0.0
q5_ref = -50.0
"""
C7_FALLS = C3.replace("c3", "c7").replace("255.0", "250.0").replace("-50.0", "-55.0")


@pytest.fixture(scope="module")
def paper():
    return load_controller_set("paper")


# --- paper.toml is today's controllers, bit for bit ------------------------------------------------
def test_paper_set_is_table_iii_bit_for_bit(paper):
    assert paper.names == ("c1", "c2") and paper.by_id().keys() == {1, 2}
    for cid, p in paper.by_id().items():
        assert np.array_equal(p.digest_array(), CONTROLLERS[cid].digest_array())
        assert np.array_equal(p.as_array(), CONTROLLERS[cid].as_array())
        assert dataclasses.replace(p, name=CONTROLLERS[cid].name) == CONTROLLERS[cid]
    assert paper.digest() == controllers_digest(CONTROLLERS)
    literal = controllers_from_model(load_model("literal"))
    assert load_controller_set("paper", model=load_model("literal")).digest() == controllers_digest(literal)


@pytest.mark.parametrize("variant", ["torso_cw", "knee_cw", "gains_reversed"])
def test_a_set_is_read_like_the_models_table_iii(variant):
    model = load_model(variant)
    assert model.table_iii == load_model("literal").table_iii
    s = load_controller_set("paper", model=model)
    ref = controllers_from_model(model)
    for cid, p in s.by_id().items():
        assert np.array_equal(p.as_array(), ref[cid].as_array())


def test_step_map_of_the_set_is_the_default_bit_for_bit(paper):
    from fivelink_drake.fast.stepmap import FastStepMap
    default, ours = FastStepMap(), step_map(paper, load_model())
    rng = np.random.default_rng(3)
    base = np.array([[3.7128, 4.6688, 0.0, 0.0, -1.049, -2.283, 0.0, 0.004, 0.001, 0.009],
                     [3.5179, 4.1884, -0.012, -0.013, -0.705, -2.110, 0.006, 0.061, 0.165, 0.036]])
    X = np.repeat(base, 6, 0) + rng.normal(0, 0.01, (12, 10))
    C = np.tile([1, 2], 6)
    S = rng.uniform(-6, 6, 12)
    a, b = default.step_batch(X, C, S), ours.step_batch(X, C, S)
    for f in ("x_next", "x_end", "codes", "duration", "length", "peak_torque"):
        assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), f
    assert a.ok.sum() >= 6


# --- the file format ---------------------------------------------------------------------------------
def test_degrees_in_the_file_radians_inside():
    s = parse_controller_set(C3 + "tau = [0.1, 0.2, 0.1, 0.2]\nalpha = [0.6, 0.7, 0.8, 0.9]\n", "x.toml")
    p = s["c3"]
    assert np.allclose(np.rad2deg(p.q_ref), [255, 0, -45, -50]) and p.q4_ref2 == 0
    assert p.tau == (0.1, 0.2, 0.1, 0.2) and p.alpha == (0.6, 0.7, 0.8, 0.9) and p.k == CONTROLLERS[1].k
    assert s.name == "x" and s.id_of("c3") == 1 and s.name_of(1) == "c3"
    assert s.resolve("c3") == s.resolve("1") == 1
    assert parse_controller_set(s.to_toml("a header"), "x.toml") == s


@pytest.mark.parametrize("text, key, what", [
    (C3.replace("q5_ref = -50.0\n", ""), "controllers.c3.q5_ref", "missing"),
    (C3 + "alpha = [0.75, 0.75, 1.2, 0.75]\n", "controllers.c3.alpha", "[0.5, 1)"),
    (C3 + "alpha = [0.4, 0.75, 0.75, 0.75]\n", "controllers.c3.alpha", "[0.5, 1)"),
    (C3 + "gain = 3\n", "controllers.c3.gain", "unknown key"),
    (C3.replace("-50.0", "nan"), "controllers.c3.q5_ref", "finite"),
    (C3.replace("-50.0", "inf"), "controllers.c3.q5_ref", "finite"),
    (C3.replace("-50.0", '"-50"'), "controllers.c3.q5_ref", "finite number"),
    (C3.replace("-50.0", "-250.0"), "controllers.c3.q5_ref", "outside"),
    (C3 + "tau = [0.1, 0.2]\n", "controllers.c3.tau", "4 finite numbers"),
    (C3 + "k = [0, 50, 50, 25]\n", "controllers.c3.k", "> 0"),
    (C3 + C3.replace("c3", "c4"), "controllers.c4", "the same controller as c3"),
    (C3 + C3.replace("c3", "C3").replace("255.0", "256.0"), "controllers.C3", "a second controller"),
    (C3.replace("c3", "random"), "controllers.random", "not one of"),
    (C3.replace("c3", "3"), "controllers.3", "starts with a letter"),
    ("name = 'x'\n", "controllers", "at least one controller"),
    ("[controllers]\n", "controllers", "at least one controller"),
    ("colour = 1\n" + C3, "colour", "unknown key"),
    ("[controllers.c3\n", "not valid TOML", ""),
])
def test_bad_files_give_one_line_naming_file_and_key(tmp_path, text, key, what):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ControllerSetError) as err:
        load_controller_set(str(path))
    msg = str(err.value)
    assert "\n" not in msg and isinstance(err.value, ValueError)
    assert msg.startswith(f"controller file {path}: ") and key in msg and what in msg, msg


def test_unknown_set_and_unknown_name(paper):
    with pytest.raises(ControllerSetError, match="not found.*paper"):
        load_controller_set("no_such_set")
    with pytest.raises(ControllerSetError, match="no controller 'c9': choose one of c1, c2"):
        paper.resolve("c9")
    assert {"paper", "family4", "family8"} <= set(available_controller_sets())


# --- level-ground gaits ------------------------------------------------------------------------------
def test_a_controller_that_cannot_walk_is_refused_in_one_line(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(C3 + C7_FALLS)
    cset = load_controller_set(str(path))  # the file itself is well formed
    with pytest.raises(ControllerSetError) as err:
        load_walking_set(str(path), load_model())
    assert str(err.value) == f"controller file {path}: c7: no level-ground gait: falls at step 3 (swing_knee)"
    gaits = check_level_gaits(cset.subset(["c3"]), load_model())
    assert gaits["c3"].step_length == pytest.approx(0.671, abs=5e-4)  # the issue's data point
    assert gaits["c3"].step_time == pytest.approx(0.673, abs=5e-4)
    kept, _, dropped = settle_family(cset, load_model())
    assert kept.names == ("c3",) and dropped == ["c7: no level-ground gait: falls at step 3 (swing_knee)"]


def test_paper_gaits(paper):
    _, gaits = load_walking_set("paper", load_model())
    assert gaits["c1"].step_length == pytest.approx(0.736, abs=1e-3) and gaits["c1"].step_time == pytest.approx(0.842, abs=1e-3)
    assert gaits["c2"].step_length == pytest.approx(0.526, abs=1e-3) and gaits["c2"].step_time == pytest.approx(0.432, abs=1e-3)
    assert all(g.converged for g in gaits.values())


# --- the generator -----------------------------------------------------------------------------------
def test_latin_hypercube_is_reproducible_and_stratified():
    a, b = lhs_family(DEFAULT_RANGES, 20, seed=4), lhs_family(DEFAULT_RANGES, 20, seed=4)
    assert a == b and a.digest() == b.digest()
    assert lhs_family(DEFAULT_RANGES, 20, seed=5).digest() != a.digest()
    assert len(a) == 20 and a.names[0] == "h1"
    exact = lhs_family(DEFAULT_RANGES, 20, seed=4, step=0)  # unrounded: one point per stratum
    for key, (lo, hi) in DEFAULT_RANGES.items():
        v = np.array([r[key] for r in a.references])
        assert lo <= v.min() and v.max() <= hi and np.all(v * 2 == np.round(v * 2))  # rounded to 0.5 deg
        u = np.array([r[key] for r in exact.references])
        assert sorted(np.floor((u - lo) / (hi - lo) * 20).astype(int)) == list(range(20))
    assert all(r["q3_ref"] == 0 and r["q4_ref2"] == 0 for r in a.references)


def test_grid_family():
    g = grid_family({"q2_ref": (250, 260), "q5_ref": (-55, -45)}, {"q2_ref": 3, "q5_ref": 2})
    assert len(g) == 6 and g.references[1]["q2_ref"] == 250 and g.references[1]["q5_ref"] == -45
    with pytest.raises(ValueError, match="unknown reference"):
        grid_family({"q6_ref": (0, 1)}, 2)


# --- the shipped families ----------------------------------------------------------------------------
@pytest.mark.parametrize("name, k", [("family4", 4), ("family8", 8)])
def test_shipped_families_nest_and_walk(paper, name, k):
    fam, gaits = load_walking_set(name, load_model())
    assert len(fam) == k and fam.names == tuple(f"c{i}" for i in range(1, k + 1))
    smaller = paper if k == 4 else load_controller_set("family4")
    assert fam.subset(smaller.names).by_id() == smaller.by_id()  # family8 ⊇ family4 ⊇ paper
    assert all(g.converged for g in gaits.values())
    lengths = np.sort([g.step_length for g in gaits.values()])
    assert np.diff(lengths).min() > 0.01  # distinct step lengths
    generated = {tuple(r.values()) for r in lhs_family(DEFAULT_RANGES, 240, seed=0).references}
    assert all(tuple(fam.references[i].values()) in generated for i in range(2, k))  # made by the generator
