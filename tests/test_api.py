"""The public API, `import fivelink_drake as fl`: light to import, its version the installed
metadata's, controllers named the same way everywhere, answers typed with the fields of the
command line's JSON (and the same numbers), a mesh built by one call."""
import dataclasses
import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import fivelink_drake as fl

ROOT = Path(__file__).resolve().parents[1]


def _modules_after(statement: str) -> set:
    r = subprocess.run([sys.executable, "-c", f"import sys; {statement}; print(' '.join(sys.modules))"],
                       capture_output=True, text=True, timeout=120, check=True)
    return set(r.stdout.split())


@pytest.mark.parametrize("statement", ["import fivelink_drake", "import fivelink_drake.fast",
                                       "import fivelink_drake as fl; fl.__version__; fl.walk; fl.Mesh; fl.WalkLog; fl.ChainAnswer; fl.MeshConfig"])
def test_importing_the_package_loads_no_drake(statement):
    loaded = _modules_after(statement)
    assert not {m for m in loaded if m.split(".")[0] == "pydrake"}, statement
    if "fast" not in statement:
        assert "numba" not in loaded, statement


def test_the_version_is_the_installed_metadata_and_pyproject_s():
    from importlib.metadata import version
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert fl.__version__ == version("fivelink-drake") == declared


def test_every_public_name_resolves_and_an_unknown_one_is_an_attribute_error():
    names = ("load_model", "load_controllers", "walk", "build_mesh", "simulate", "Mesh", "Question", "ChainAnswer",
             "SimulationResult", "ModelSpec", "ControllerSet", "MeshConfig", "WalkLog", "controller_id")
    for name in names:
        assert getattr(fl, name) is not None, name
    assert set(names) <= set(dir(fl))
    with pytest.raises(AttributeError, match="no attribute 'nonesuch'"):
        fl.nonesuch


def test_a_controller_is_named_the_same_way_by_id_digits_and_name():
    paper = fl.load_controllers("paper", check=False)
    for spec in (2, np.int64(2), "2", "c2", " c2 "):
        assert fl.controller_id(spec, paper) == 2
    own = fl.load_model().controller_ids
    assert fl.controller_id("c1", dict(zip(own, own))) == 1  # the model's own controllers: cN is id N
    for bad in ("c3", 3, True, "fast", 0):
        with pytest.raises(ValueError, match="unknown controller"):
            fl.controller_id(bad, paper)


def test_the_walkers_take_the_same_names():
    from fivelink_drake.engines import make_walker
    w = make_walker("fast")
    x = fl.walk(1, steps=2, terrain="flat", engine="fast").records[0].x_pre
    a, b = w.step(x, 2, 1.0), w.step(x, "c2", 1.0)
    assert b.controller == 2 and np.array_equal(a.x_pre, b.x_pre)
    with pytest.raises(ValueError, match="unknown controller 'c5'"):
        w.step(x, "c5", 0.0)


def test_walk_returns_the_walk_log_of_either_name_of_a_controller():
    a = fl.walk("c2", steps=3, terrain="slopes", mu=1.0, sigma=1.0, seed=4, engine="fast")
    b = fl.walk(2, steps=3, terrain="slopes", mu=1.0, sigma=1.0, seed=4, engine="fast")
    assert isinstance(a, fl.WalkLog) and a.failure is None and len(a.steps) == 3
    assert [r.slope_deg for r in a.records] == [r.slope_deg for r in b.records]
    assert np.array_equal(a.pre_impact_states(), b.pre_impact_states())
    assert {r.controller for r in a.records} == {2}
    with pytest.raises(ValueError, match="mesh.policy"):
        fl.walk("optimal", steps=2, engine="fast")


@pytest.fixture(scope="module")
def mesh(ci_mesh):
    return fl.Mesh.load(ci_mesh)


def _cli_json(*argv) -> dict:
    r = subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *argv, "--json"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout)


def _same(a, b, ignore=("solve_s", "wall_s", "steps_per_s")):
    assert set(a) == set(b), set(a) ^ set(b)
    for k in a:
        if k not in ignore:
            x, y = a[k], b[k]
            if isinstance(x, float) or isinstance(y, float):
                assert (x is None and y is None) or math.isclose(x, y, rel_tol=1e-9), (k, x, y)
            else:
                assert x == y, (k, x, y)


def test_a_question_s_answer_is_typed_with_analyze_s_fields_and_numbers(mesh, ci_mesh):
    q = mesh.question("c2", 5.0, 1.5)
    assert q is mesh.question(2, 5, 1.5) is mesh.question("2", 5.0, 1.5)
    a = q.answer()
    assert isinstance(a, fl.ChainAnswer) and a.controller == "2" and a.steps_exact_nominal > 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.lambda2 = 0.0
    assert fl.ChainAnswer.from_dict(a.to_dict()) == a
    _same(json.loads(a.to_json()), _cli_json("analyze", str(ci_mesh), "--controller", "2", "--mu", "5", "--sigma", "1.5"))


def test_a_simulation_is_typed_with_montecarlo_s_fields_and_numbers(mesh, ci_mesh):
    s = fl.simulate("c2", 5.0, 1.5, 60, mesh=mesh, seed=3)
    assert isinstance(s, fl.SimulationResult) and s.lives == 60 and s.failures + s.censored == 60
    assert s.estimator == "sample mean" and s.ci95[0] <= s.mean <= s.ci95[1]
    assert mesh.question(2, 5.0, 1.5).simulate(60, seed=3).mean == s.mean
    cli = _cli_json("montecarlo", "--discrete", str(ci_mesh), "--controller", "2", "--mu", "5", "--sigma", "1.5",
                    "--lives", "60", "--seed", "3", "--quiet")
    _same(json.loads(s.to_json()), cli, ignore=("wall_s", "steps_per_s", "model"))
    assert s.model["digest"] == cli["model"]["digest"]


def test_build_mesh_writes_the_file_and_returns_the_mesh(tmp_path, mesh):
    config = fl.MeshConfig.named("ci")
    built = fl.build_mesh(config, out=tmp_path / "sub" / "m.npz")
    assert (tmp_path / "sub" / "m.npz").is_file() and isinstance(built, fl.Mesh)
    assert built.points == built.build.points == mesh.points and built.controllers == [1, 2]
    assert np.array_equal(built.chain.P, mesh.chain.P)  # the same config by name (the fixture) and by object
    with pytest.raises(ValueError, match=r"\.npz"):
        fl.build_mesh("ci", out=tmp_path / "m.txt")
    with pytest.raises(ValueError, match="neither a config name"):
        fl.build_mesh("nonesuch", out=tmp_path / "n.npz")
    with pytest.raises(FileNotFoundError, match="no such file"):
        fl.Mesh.load(tmp_path / "missing.npz")


def test_load_model_and_controllers_return_the_spec_and_the_set():
    m = fl.load_model("paper_fit")
    assert isinstance(m, fl.ModelSpec) and m.name == "paper_fit" and fl.load_model(m) is m
    s = fl.load_controllers("family4", check=False)
    assert isinstance(s, fl.ControllerSet) and s.names == ("c1", "c2", "c3", "c4")
    with pytest.raises(ValueError, match="not found"):
        fl.load_controllers("nonesuch", check=False)
