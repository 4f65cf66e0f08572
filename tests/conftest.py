import os
import shutil

import numpy as np
import pytest

DEG = np.pi / 180


@pytest.fixture(scope="session")
def dynamics():
    from fivelink_drake.model.dynamics import SwingDynamics
    return SwingDynamics()


@pytest.fixture(scope="session")
def impact(dynamics):
    from fivelink_drake.model.impact import ImpactModel
    return ImpactModel(dynamics)


@pytest.fixture(scope="session")
def walker():
    from fivelink_drake.sim.walker import Walker
    return Walker()


def random_states(n, seed=0):
    """Random states around the gait: q within ±40° of a pre-impact pose, rates ±3 rad/s."""
    rng = np.random.default_rng(seed)
    q0 = np.array([212.5, 267.5, 0.0, -20.0, -60.0]) * DEG
    q = q0 + rng.uniform(-40, 40, (n, 5)) * DEG
    qd = rng.uniform(-3, 3, (n, 5))
    return np.hstack([q, qd])


@pytest.fixture(scope="session")
def nominal():
    """Settled level-ground pre-impact states of controllers 1 and 2 (Drake walker)."""
    from fivelink_drake.control.params import CONTROLLERS
    from fivelink_drake.nominal import reference_guess
    from fivelink_drake.sim.walker import Walker
    w = Walker()
    return {c: w.walk(reference_guess(CONTROLLERS[c]), 4, c).records[-1].x_pre for c in (1, 2)}


@pytest.fixture(scope="session")
def ci_mesh(tmp_path_factory):
    """The CI mesh (configs/ci.toml: both controllers, slopes -8, 0, 8 deg; ~6 s), built once.

    FIVELINK_CI_MESH=FILE: a copy of that prebuilt mesh instead, if its config digest and model
    hash are the CI config's (else it is built as usual)."""
    from fivelink_drake.analysis.mesh.artifact import load_mesh
    from fivelink_drake.analysis.mesh.config import MeshConfig
    from fivelink_drake.analysis.executors import make_executor
    from fivelink_drake.analysis.mesh.build import build_mesh, model_hash
    config = MeshConfig.named("ci")
    out = tmp_path_factory.mktemp("ci") / "mesh.npz"
    given = os.environ.get("FIVELINK_CI_MESH")
    if given:
        shutil.copyfile(given, out)
        _, meta = load_mesh(out)
        if (meta["config_digest"], meta["model_hash"]) == (config.digest(), model_hash(config)):
            return out
        out.unlink()
    build_mesh(config, out, make_executor("serial"), progress=False)
    return out


@pytest.fixture(scope="session")
def docs_site(tmp_path_factory):
    """The documentation site (`make docs`: Sphinx, -W --keep-going, offline), built once into a
    temporary folder; `.returncode`, `.log`, `.html` (the site), `.nb_out` (FIVELINK_NB_OUT).

    The notebooks are executed as `make docs` does, on small sizes, but in their own folder
    (``nb_execution_in_temp=0``: the kernel's working directory is ``docs/notebooks``) so that
    test_notebooks can see that they write nothing where they run; `.notebook_dirs` holds that
    folder's and ``notebooks/``'s file names before and after the build."""
    import subprocess
    import sys
    from pathlib import Path
    from types import SimpleNamespace
    root = Path(__file__).resolve().parents[1]
    dirs = [root / "docs" / "notebooks", root / "notebooks"]
    listing = lambda: [sorted(p.name for p in d.iterdir()) for d in dirs]  # noqa: E731
    tmp = tmp_path_factory.mktemp("docs")
    site = SimpleNamespace(html=tmp / "html", nb_out=tmp / "nb_out", notebook_dirs_before=listing())
    env = {**os.environ, "FIVELINK_NB_SMALL": "1", "FIVELINK_NB_OUT": str(site.nb_out)}
    r = subprocess.run([sys.executable, "-m", "sphinx", "-E", "-W", "--keep-going", "-b", "html",
                        "-d", str(tmp / "doctrees"), "-D", "nb_execution_in_temp=0", str(root / "docs"), str(site.html)],
                       capture_output=True, text=True, env=env, timeout=1200)
    site.returncode, site.log = r.returncode, r.stdout + r.stderr
    site.notebook_dirs_after = listing()
    return site
