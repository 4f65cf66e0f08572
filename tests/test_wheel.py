"""The package installs from a wheel: built from a copy of the checkout, installed into a fresh
virtual environment outside it, and used there by the `fivelink` command (a walk, the CI mesh)
and by a script that knows only `fivelink_drake`'s top-level names (a walk, the CI mesh, a
question on its chain and the same question by simulation). The data the code reads (models,
configs, controller sets, the shipped studies) must come from the installed package.

The fresh environment reaches the project environment's dependencies (drake, numpy, ...) through
a .pth file naming its site-packages, so nothing is downloaded; a path in a .pth file is not
itself a site directory, so the editable install's own .pth there (which would make the checkout
importable) is not run. The installed copy compiles the step map once (numba caches by file
path), most of this test's ~2.5 min."""
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SKIP = shutil.ignore_patterns(".git", ".venv", "out", "build", "dist", "*.egg-info", "__pycache__", ".numba_cache",
                              ".pytest_cache", "_api", "_build", "jupyter_execute", "*.npz", "*.ckpt")

SNIPPET = """
import fivelink_drake as fl
print("file", fl.__file__)
print("version", fl.__version__)
log = fl.walk("c1", steps=3, terrain="flat", engine="fast")
assert log.failure is None and len(log.steps) == 3, log.summary()
mesh = fl.build_mesh("ci", out="api/mesh_ci.npz")
q = mesh.question("c2", 5.0, 1.5)
assert q is mesh.question(2, 5.0, 1.5)
a = q.answer()
s = fl.simulate("c2", 5.0, 1.5, 50, mesh=mesh, seed=1)
assert isinstance(a, fl.ChainAnswer) and isinstance(s, fl.SimulationResult)
print("points", mesh.points)
print("chain", a.steps_exact_nominal)
print("simulation", s.mean, s.ci95[0], s.ci95[1], s.lives, s.failures, s.estimator)
"""


def _run(argv, cwd, env, timeout=600):
    r = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, (argv, r.stdout[-3000:], r.stderr[-3000:])
    return r.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(the fresh venv's python, its bin folder, a working folder outside the checkout, env)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, symlinks=True, ignore=SKIP)  # a clean tree: no stale build/ of an earlier wheel
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--quiet", "-w", str(tmp / "dist"),
          str(src)], tmp, os.environ)
    wheel, = (tmp / "dist").glob("fivelink_drake-*.whl")
    venv = tmp / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], tmp, os.environ)
    python = venv / "bin" / "python"
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp,
                     os.environ).strip())
    (site / "project_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--quiet", str(wheel)], tmp,
         os.environ)
    work = tmp / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "NUMBA_CACHE_DIR")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    return python, venv / "bin", work, env


def test_the_wheel_holds_the_data_and_imports_from_the_fresh_venv(installed):
    python, _, work, env = installed
    out = _run([str(python), "-c", "import fivelink_drake, fivelink_drake.resources as r; print(fivelink_drake.__file__); "
                "print(r.models_dir()); print(*sorted(p.name for p in r.models_dir().iterdir())); "
                "print(*sorted(p.stem for p in r.configs_dir().glob('*.toml'))); "
                "print(*sorted(p.stem for p in r.controller_sets_dir().glob('*.toml'))); "
                "print(r.study_json('fidelity.json').stat().st_size > 0)"], work, env).splitlines()
    venv = python.parent.parent
    assert Path(out[0]).is_relative_to(venv) and Path(out[1]).is_relative_to(venv), out
    assert not Path(out[0]).is_relative_to(ROOT)
    assert {"literal.toml", "rabbit.urdf"} <= set(out[2].split())
    assert {"ci", "default", "c1", "c2"} <= set(out[3].split()) and "paper" in out[4].split()
    assert out[5] == "True"


def test_the_fivelink_command_walks_and_meshes_outside_the_checkout(installed):
    _, bin_, work, env = installed
    walked = _run([str(bin_ / "fivelink"), "walk", "--engine", "fast", "--controller", "1", "--steps", "4",
                   "--terrain", "sine", "--quiet"], work, env)
    assert "steps taken: 4 of 4; no fall" in walked
    meshed = _run([str(bin_ / "fivelink"), "mesh", "--config", "ci", "--out", "mesh_ci.npz", "--executor", "serial",
                   "--quiet"], work, env)
    assert "wrote mesh_ci.npz" in meshed and (work / "mesh_ci.npz").is_file()


def test_a_script_of_top_level_names_walks_meshes_asks_and_simulates(installed):
    python, _, work, env = installed
    out = dict(line.split(" ", 1) for line in _run([str(python), "-c", SNIPPET], work, env).splitlines())
    assert Path(out["file"]).is_relative_to(python.parent.parent), out["file"]
    assert out["version"] == _run([sys.executable, "-c", "import fivelink_drake; print(fivelink_drake.__version__)"],
                                  ROOT, os.environ).strip()
    assert int(out["points"]) > 100
    chain = float(out["chain"])
    mean, lo, hi, lives, failures, estimator = out["simulation"].split(" ", 5)
    assert int(lives) == int(failures) == 50 and estimator == "sample mean"  # every life run to its fall
    assert float(lo) <= float(mean) <= float(hi) and 1 < chain < 100
