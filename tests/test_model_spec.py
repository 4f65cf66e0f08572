"""Model files: reading and checking, the round trip, the generated URDF, the literal model's
bit-identity with the shipped reading, variants reaching every engine, and meshes that record
their model."""
import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from fivelink_drake.model.parameters import URDF_PATH
from fivelink_drake.model.spec import (PARAMETERS, ModelFileError, load_model, parse_model, patched)


@pytest.fixture(scope="module")
def literal():
    return load_model()


@pytest.fixture(scope="module")
def tip_foot(literal):
    return patched(literal, {"com_from.tip": "foot"}, "tip_from_foot")


def test_model_file_round_trips(literal, tip_foot):
    for spec in (literal, tip_foot):
        again = parse_model(spec.to_toml())
        assert again == spec and again.digest() == spec.digest()
    assert tip_foot.digest() != literal.digest()


def test_com_reading_moves_the_offset_and_only_it(literal, tip_foot):
    a, b = literal.parameters(), tip_foot.parameters()
    assert a.p_tip == 0.24 and b.p_tip == pytest.approx(0.16, abs=1e-15)
    assert dataclasses.replace(b, p_tip=a.p_tip) == a


def test_shipped_urdf_is_the_literal_models(literal):
    assert URDF_PATH.read_text() == literal.urdf()


def test_the_default_model_is_the_literal_file(literal):
    """No argument, None and the literal ModelSpec are one model: the same Table I, controllers
    and step map, bit for bit (the model is always a ModelSpec, read from models/literal.toml)."""
    from fivelink_drake.control.params import CONTROLLERS, controllers_digest, controllers_from_model
    from fivelink_drake.fast.stepmap import FastStepMap, walk_rows
    assert FastStepMap().model == FastStepMap(model=None).model == literal
    np.testing.assert_array_equal(FastStepMap().P, literal.parameters().as_array())
    assert controllers_digest(controllers_from_model(literal)) == controllers_digest(CONTROLLERS)
    old, new = FastStepMap(), FastStepMap(model=literal)
    X, c, s = walk_rows(60, old, seed=3, walkers=12)
    a, b = old.step_batch(X, c, s), new.step_batch(X, c, s)
    np.testing.assert_array_equal(a.codes, b.codes)
    np.testing.assert_array_equal(a.x_next, b.x_next)


def test_a_variant_changes_the_step_map(literal, tip_foot):
    from fivelink_drake.fast.stepmap import FastStepMap, walk_rows
    X, c, s = walk_rows(30, FastStepMap(), seed=4, walkers=10)
    a = FastStepMap(model=literal).step_batch(X, c, s)
    b = FastStepMap(model=tip_foot).step_batch(X, c, s)
    ok = (a.codes == 0) & (b.codes == 0)
    assert ok.any() and np.max(np.abs(a.x_next[ok] - b.x_next[ok])) > 1e-3


@pytest.mark.parametrize("change, words", [
    ({"com_from.tip": "ankle"}, ["com_from.tip", "knee, foot"]),
    ({"table_i.c_tip": 0.5}, ["p_tip", "on its link"]),
    ({"control.q4_switch": "never"}, ["control.q4_switch"]),
    ({"table_ii.columns": ["q2", "q2", "q4", "q5"]}, ["table_ii.columns"]),
    ({"failures.timeout_s": 9.0}, ["timeout_s"]),
    ({"table_i.colour": 1.0}, ["table_i.colour", "unknown key"]),
])
def test_bad_model_files_are_named(literal, change, words):
    with pytest.raises(ModelFileError) as err:
        patched(literal, change, "bad")
    for w in words:
        assert w in str(err.value)


def test_unreadable_and_missing_model_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(ModelFileError, match="not valid TOML"):
        load_model(bad)
    with pytest.raises(ModelFileError, match="not found"):
        load_model("no_such_model")


def test_with_value_sets_one_parameter(literal):
    for name in PARAMETERS:
        if name == "torque_limit":
            continue
        ref = 1 if name.endswith("_ref") or name.endswith("ref1") or name.endswith("ref2") else None
        v = literal.value(name, ref)
        changed = literal.with_value(name, v + 0.01, controller=ref)
        assert changed.value(name, ref) == pytest.approx(v + 0.01)
        assert changed.digest() != literal.digest()
    with pytest.raises(ModelFileError, match="unknown parameter"):
        literal.value("colour")


def test_friction_failure_set_fails_the_nominal_gait(literal):
    """The literal gait needs |Ft/Fn| ~ 2.8 at the stance foot: with friction as a failure the
    nominal level step slips; without, it walks."""
    from fivelink_drake.analysis.executors import failure_names, step_rows
    from fivelink_drake.analysis.executors import settled_nominal
    x0 = settled_nominal(1)
    strict = patched(literal, {"failures.friction": True}, "friction")
    free = step_rows(x0[None], [1], [0.0], model=literal)
    slip = step_rows(x0[None], [1], [0.0], model=strict)
    assert free["codes"][0] == 0 and free["max_friction_ratio"][0] > 0.7
    assert failure_names()[slip["codes"][0]] == "slip" and np.isnan(slip["x_next"][0]).all()


def test_sensitivity_agrees_with_direct_monte_carlo(literal):
    """The sensitivity's perturbed means are those of direct simulations of the perturbed
    models from their own nominal states (same seed: the same lives, exactly)."""
    from fivelink_drake.analysis.truth.montecarlo import run_question
    from fivelink_drake.analysis.truth.sensitivity import sensitivity
    r = sensitivity(literal, "2", 5.0, 1.0, ["p_tip"], 0.05, 40, seed=2)["parameters"]["p_tip"]
    for side, factor in (("mean_minus", 0.95), ("mean_plus", 1.05)):
        v = literal.with_value("p_tip", 0.24 * factor)
        assert r[side] == run_question("2", 5.0, 1.0, 40, seed=2, model=v)["mean"]
    e = np.log(r["mean_plus"] / r["mean_minus"]) / np.log(1.05 / 0.95)
    assert r["elasticity"] == pytest.approx(e) and r["elasticity_ci95"][0] <= e <= r["elasticity_ci95"][1]


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *args], capture_output=True, text=True)


@pytest.mark.parametrize("args, words", [
    (["sensitivity", "--param", "colour"], ["--param colour", "unknown parameter"]),
    (["sensitivity", "--param", "q3_ref"], ["q3_ref is 0"]),
    (["sensitivity", "--param", "p_tip", "--model", "nope"], ["--model nope", "not found"]),
    (["montecarlo", "--model", "nope", "--lives", "2"], ["--model nope"]),
    (["sensitivity", "--all", "--param", "p_tip"], ["--param", "--all"]),
])
def test_cli_refuses_bad_models_and_parameters(args, words):
    r = _cli(*args)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    for w in words:
        assert w in r.stderr


def test_a_mesh_records_its_model_and_refuses_another(literal, tip_foot, tmp_path):
    from fivelink_drake.analysis.mesh.artifact import load_mesh, mesh_model
    from fivelink_drake.analysis.mesh.config import MeshConfig
    from fivelink_drake.analysis.executors import make_executor
    from fivelink_drake.analysis.mesh.build import build_mesh, model_hash, observe_seed_states
    cfg = tmp_path / "tiny.toml"
    cfg.write_text("[mesh]\ncontrollers = [2]\nslope_min_deg = 0.0\nslope_max_deg = 2.0\nslope_step_deg = 2.0\n"
                   "radius_scale = 4.0\nseed_states = 4\nseed = 1\nmax_iterations = 2\n")
    config = MeshConfig.load(cfg)
    assert model_hash(config, literal) == model_hash(config)  # literal meshes keep their hash
    assert model_hash(config, tip_foot) != model_hash(config)
    out = tmp_path / "mesh.npz"
    build_mesh(config, out, make_executor("serial"), progress=False, model=tip_foot)
    arrays, meta = load_mesh(out, model_hash(config, tip_foot))
    assert meta["model"]["digest"] == tip_foot.digest() and mesh_model(meta) == tip_foot
    seeds = observe_seed_states(config, model=tip_foot)
    np.testing.assert_array_equal(arrays["P"][:len(seeds)], seeds)  # seeded by the variant's own walk
    model_file = tmp_path / "tip.toml"
    model_file.write_text(tip_foot.to_toml())
    ok = _cli("analyze", str(out), "--controller", "2", "--mu", "1", "--sigma", "1", "--model", str(model_file))
    assert ok.returncode == 0, ok.stderr
    refused = _cli("analyze", str(out), "--controller", "2", "--model", "literal")
    assert refused.returncode == 2 and "not the mesh's model tip_from_foot" in refused.stderr
