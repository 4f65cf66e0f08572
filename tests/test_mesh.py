"""Meshing: closure, executor independence, resume after a kill, the artifact and its checks."""
import dataclasses
import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fivelink_drake.analysis.mesh.artifact import ArtifactError, load_mesh, save_mesh
from fivelink_drake.analysis.mesh.config import MeshConfig
from fivelink_drake.analysis.executors import make_executor
from fivelink_drake.analysis.mesh.build import build_mesh, model_hash, observe_seed_states

TINY = """
[mesh]
controllers = [1, 2]
slope_min_deg = -2.0
slope_max_deg = 2.0
slope_step_deg = 2.0
radius_scale = 3.0
seed_states = 6
seed = 1
[run]
batch_rows = 40
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "tiny.toml"
    path.write_text(TINY)
    return path, MeshConfig.load(path)


@pytest.fixture(scope="module")
def seeds(tiny):
    s = observe_seed_states(tiny[1])
    return lambda config: s


@pytest.fixture(scope="module")
def serial_mesh(tiny, seeds, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "mesh.npz"
    result = build_mesh(tiny[1], out, make_executor("serial"), progress=False, seed_fn=seeds)
    return result, load_mesh(out, model_hash(tiny[1]))


def _same(a, b):
    assert set(a) == set(b)
    for k in a:
        if k != "iter_wall_s":
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_mesh_is_closed(serial_mesh, tiny):
    from fivelink_drake.fast.stepmap import FastStepMap
    result, (arrays, meta) = serial_mesh
    cfg = tiny[1]
    P, M, cols = arrays["P"], arrays["M"], arrays["columns"]
    n = len(P)
    assert meta["closed"] and result.iterations[-1]["added"] == 0 and n > cfg.seed_states
    rows = np.repeat(np.arange(n), len(cols))
    j = np.tile(np.arange(len(cols)), n)
    r = FastStepMap().step_batch(P[rows], cols[j, 0].astype(int), cols[j, 1])
    ok = r.codes == 0
    np.testing.assert_array_equal(M.ravel() == n, ~ok)
    d = np.sum(((r.x_next[ok] - P[M.ravel()[ok]]) / cfg.radii) ** 2, axis=1)
    assert np.all(d <= cfg.threshold)
    np.testing.assert_allclose(arrays["dist"].ravel()[ok], d, rtol=1e-5)
    # every point but the seeds is farther than the threshold from every other point
    from scipy.spatial import cKDTree
    dd, _ = cKDTree(P / cfg.radii).query(P[cfg.seed_states:] / cfg.radii, k=2)
    assert np.all(dd[:, 1] ** 2 > cfg.threshold)


def test_artifact_round_trip_and_metadata(serial_mesh, tiny, tmp_path):
    _, (arrays, meta) = serial_mesh
    assert MeshConfig(**meta["config"]).digest() == tiny[1].digest() == meta["config_digest"] and meta["seed"] == 1
    assert meta["model_hash"] == model_hash(tiny[1]) and meta["format_version"] == 1
    assert {"numpy", "numba", "drake"} <= set(meta["versions"])
    path = tmp_path / "copy.npz"
    umask = os.umask(0o022)
    try:
        save_mesh(path, arrays, {k: v for k, v in meta.items() if k not in ("checksum", "format_version")})
    finally:
        os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644  # as open() would make it, not mkstemp's 0600
    again, meta2 = load_mesh(path)
    _same(arrays, again)
    assert arrays["M"].dtype == np.int32 and arrays["P"].shape[1] == 10


def test_executors_agree(serial_mesh, tiny, seeds, tmp_path):
    _, (arrays, _) = serial_mesh
    for kind in ("process", "dask"):
        ex = make_executor(kind, workers=2)
        assert ex.workers == 2  # what `simulate_many` sizes its chunks by
        try:
            build_mesh(tiny[1], tmp_path / f"{kind}.npz", ex, progress=False, seed_fn=seeds)
        finally:
            ex.close()
        _same(arrays, load_mesh(tmp_path / f"{kind}.npz")[0])


def test_batch_size_does_not_change_the_mesh(serial_mesh, tiny, seeds, tmp_path):
    _, (arrays, _) = serial_mesh
    cfg = dataclasses.replace(tiny[1], batch_rows=7)
    build_mesh(cfg, tmp_path / "b7.npz", make_executor("serial"), progress=False, seed_fn=seeds)
    _same(arrays, load_mesh(tmp_path / "b7.npz")[0])


def test_resume_after_kill_gives_the_same_mesh(serial_mesh, tiny, tmp_path):
    _, (arrays, _) = serial_mesh
    out = tmp_path / "killed.npz"
    # One row per batch: hundreds of checkpoint files, so the kill lands mid-run.
    config = tmp_path / "one_row_batches.toml"
    config.write_text(TINY.replace("batch_rows = 40", "batch_rows = 1"))
    cmd = [sys.executable, "-m", "fivelink_drake.cli", "mesh", "--config", str(config), "--out", str(out),
           "--executor", "serial", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = Path(str(out) + ".ckpt")
    deadline = time.time() + 120
    while time.time() < deadline and not (ckpt / "it002_b000003.npz").exists():
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not out.exists() and list(ckpt.glob("it00*_b*.npz")), "the run was not killed mid-way"
    again = subprocess.run(cmd, capture_output=True, text=True)
    assert again.returncode != 0 and "--resume" in again.stderr  # refuses to start over silently
    done = subprocess.run(cmd + ["--resume"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    _same(arrays, load_mesh(out)[0])
    assert not ckpt.exists()


def test_checkpoint_of_another_config_is_refused(tiny, seeds, tmp_path):
    out = tmp_path / "m.npz"
    ckpt = Path(str(out) + ".ckpt")
    ckpt.mkdir()
    other = dataclasses.replace(tiny[1], threshold=3.0)
    (ckpt / "meta.json").write_text(json.dumps({"config_digest": other.digest(), "model_hash": model_hash(other)}))
    with pytest.raises(ArtifactError, match="another mesh config"):
        build_mesh(tiny[1], out, make_executor("serial"), resume=True, progress=False, seed_fn=seeds)


def test_corrupt_files_are_refused(serial_mesh, tmp_path):
    result, (arrays, meta) = serial_mesh
    data = Path(result.path).read_bytes()
    trunc = tmp_path / "trunc.npz"
    trunc.write_bytes(data[: len(data) // 2])
    with pytest.raises(ArtifactError, match="corrupt or truncated"):
        load_mesh(trunc)
    tampered = dict(arrays)
    tampered["M"] = arrays["M"].copy()
    tampered["M"][0, 0] += 1
    path = tmp_path / "tampered.npz"
    np.savez(path, meta=np.array(json.dumps(meta)), **tampered)
    with pytest.raises(ArtifactError, match="checksum mismatch"):
        load_mesh(path)
    with pytest.raises(ArtifactError, match="model/controller hash"):
        load_mesh(result.path, expect_model_hash="0" * 16)
    old = dict(meta, format_version=0)
    np.savez(path, meta=np.array(json.dumps(old)), **arrays)
    with pytest.raises(ArtifactError, match="format version"):
        load_mesh(path)
    with pytest.raises(ArtifactError, match="does not exist"):
        load_mesh(tmp_path / "missing.npz")


def test_lazy_mesh_checks_each_array_on_first_use(serial_mesh, tmp_path):
    result, (arrays, meta) = serial_mesh
    lazy, meta2 = load_mesh(result.path, lazy=True)
    assert set(lazy) == set(arrays) and meta2 == meta
    for name in arrays:
        np.testing.assert_array_equal(lazy[name], arrays[name])
    tampered = dict(arrays)
    tampered["M"] = arrays["M"].copy()
    tampered["M"][0, 0] += 1
    path = tmp_path / "tampered.npz"
    np.savez(path, meta=np.array(json.dumps(meta)), **tampered)
    lazy, _ = load_mesh(path, lazy=True)
    np.testing.assert_array_equal(lazy["P"], arrays["P"])  # an untouched array still reads
    with pytest.raises(ArtifactError, match="checksum mismatch in array 'M'"):
        lazy["M"]
    old = {k: v for k, v in meta.items() if k != "checksums"}  # a mesh written before per-array sums
    np.savez(path, meta=np.array(json.dumps(old)), **tampered)
    with pytest.raises(ArtifactError, match="checksum mismatch"):
        load_mesh(path, lazy=True)


def test_bad_config_is_named(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[mesh]\nradii_e3 = [1, 2]\n")
    with pytest.raises(ValueError, match="radii_e3"):
        MeshConfig.load(bad)
    bad.write_text("[mesh]\nthreshhold = 2\n")
    with pytest.raises(ValueError, match="unknown setting"):
        MeshConfig.load(bad)


def test_point_guard_marks_the_mesh_not_closed(tiny, seeds, tmp_path):
    from fivelink_drake.analysis.chain.markov import transition_matrix
    cfg = dataclasses.replace(tiny[1], max_points=8)
    result = build_mesh(cfg, tmp_path / "g.npz", make_executor("serial"), progress=False, seed_fn=seeds)
    arrays, meta = load_mesh(tmp_path / "g.npz")
    assert not meta["closed"] and not result.closed and "NOT CLOSED" in result.summary()
    assert len(result.iterations) == 1 and np.any(arrays["M"] < 0)
    with pytest.raises(ValueError, match="not closed"):
        transition_matrix(arrays, 1, 0, 1)


def test_strict_point_budget_stops_the_breadth_first_growth_at_it(serial_mesh, tiny, seeds, tmp_path):
    """max_points_strict: the breadth-first growth admits its first candidates up to max_points
    (a prefix of what the uncapped mesh admits, in the same order) and stops there."""
    full = serial_mesh[1][0]["P"]
    cap = len(full) - 5
    cfg = dataclasses.replace(tiny[1], max_points=cap, max_points_strict=True)
    assert cfg.digest() != dataclasses.replace(tiny[1], max_points=cap).digest()
    build_mesh(cfg, tmp_path / "s.npz", make_executor("serial"), progress=False, seed_fn=seeds)
    arrays, meta = load_mesh(tmp_path / "s.npz")
    assert len(arrays["P"]) == cap and not meta["closed"]
    np.testing.assert_array_equal(arrays["P"], full[:cap])
    with pytest.raises(ValueError, match="max_points_strict"):
        dataclasses.replace(tiny[1], max_points_strict=True)


def test_origins_and_structure_report(serial_mesh):
    from fivelink_drake.analysis.mesh.structure import quasi_2d_spread
    _, (arrays, _) = serial_mesh
    seeds = arrays["parent_iteration"] == 0
    assert np.all(arrays["origin_parent"][seeds] == -1) and np.all(arrays["origin_parent"][~seeds] >= 0)
    assert np.all(arrays["origin_parent"][~seeds] < np.flatnonzero(~seeds))  # parents come first
    rows = quasi_2d_spread(arrays, min_points=3)
    assert rows and all(r["residual_std"] <= r["std"] + 1e-9 for r in rows)


def test_analyze_and_info_cli(serial_mesh):
    result, _ = serial_mesh
    run = lambda *a: subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *a], capture_output=True, text=True)
    r = run("analyze", str(result.path), "--controller", "2", "--mu", "0", "--sigma", "1")
    assert r.returncode == 0, r.stderr
    assert "lambda2 =" in r.stdout and "expected steps" in r.stdout
    r = run("mesh-info", "--mesh", str(result.path))
    assert r.returncode == 0 and "closed" in r.stdout and "quasi-2-D" in r.stdout
    r = run("analyze", str(result.path), "--controller", "5")
    assert r.returncode == 2 and "controller 5 is not in this mesh" in r.stderr


def test_sensitivity_metric_and_frontier_closure(tiny, seeds, tmp_path):
    """The dynamics-matched metric is a symmetric positive-definite L; with a point guard and
    frontier closure every transition is assigned (no -1), and the artifact says so."""
    config = dataclasses.replace(tiny[1], metric="sensitivity", metric_samples=20, metric_walkers=8,
                                 metric_steps=3, radius_scale=4.0, threshold=1.0, max_points=20,
                                 frontier_closure=True)
    out = tmp_path / "mesh.npz"
    result = build_mesh(config, out, make_executor("serial"), progress=False, seed_fn=seeds)
    arrays, meta = load_mesh(out, model_hash(config))
    L = arrays["metric"]
    assert np.allclose(L, L.T) and np.linalg.eigvalsh(L).min() > 0
    assert result.frontier_closed and not result.closed and meta["frontier_closed"] and not meta["closed"]
    assert (arrays["M"] >= 0).all() and (arrays["M"] <= len(arrays["P"])).all()
    ok = arrays["cause"] == 0
    assert np.isfinite(arrays["dist"][ok]).all()
    # the frontier iteration added no point
    assert arrays["iter_added"][-1] == 0 and len(arrays["P"]) == arrays["iter_points"][-1]


def test_sensitivity_gram_of_a_linear_map_over_several_steps():
    """For a linear step map x' = A x the forward differences are exact: the t-step Jacobian is
    A^t, so G over `horizon` steps is Σ_t (A^t)ᵀ W A^t, W = diag(1/R²)."""
    from fivelink_drake.analysis.mesh.metric import sensitivity_gram
    rng = np.random.default_rng(3)
    A = 0.5 * rng.standard_normal((10, 10)) / np.sqrt(10)
    R = np.linspace(1e-3, 5e-2, 10)

    def step_fn(X, c, s):
        return {"codes": np.zeros(len(X), int), "x_next": X @ A.T}

    states = rng.standard_normal((20, 10)) * 1e-2
    cols = np.array([[1, 0.0], [2, 1.0]])
    W = np.diag(1 / R ** 2)
    for horizon in (1, 3):
        G = sensitivity_gram(states, cols, R, 2, 0, step_fn, horizon)
        # J_t[i, o] = ∂x_t[o]/∂x[i] / R[o] = (A^t)[o, i] / R[o], so G = Σ_t (A^t)ᵀ W A^t
        expect = sum(np.linalg.matrix_power(A, t).T @ W @ np.linalg.matrix_power(A, t)
                     for t in range(1, horizon + 1))
        assert np.allclose(G, expect, rtol=1e-4, atol=1e-8 * np.abs(expect).max())


def test_clipped_gram_caps_each_samples_weight():
    """With metric_clip c a sample weighs at most c times the median one: on a map whose
    Jacobian is A at 19 states and 100 A at one (trace 10⁴ times the others), c = 10 weighs that
    state 10 · median / its trace, so G = (19 + 10) / 20 · AᵀWA instead of (19 + 10⁴) / 20 ·
    AᵀWA; c = 0 is the plain mean. The setting enters the digest only when on; c < 1 is named."""
    from fivelink_drake.analysis.mesh.metric import sensitivity_gram
    rng = np.random.default_rng(4)
    A = rng.standard_normal((10, 10)) / np.sqrt(10)
    R = np.full(10, 1e-2)
    states = rng.standard_normal((20, 10)) * 1e-2
    states[7, 0] = 5.0  # the sensitive state

    def step_fn(X, c, s):
        gain = np.where(np.abs(X[:, :1] - 5.0) < 1.0, 100.0, 1.0)
        return {"codes": np.zeros(len(X), int), "x_next": gain * (X @ A.T)}
    base = A.T @ np.diag(1 / R ** 2) @ A
    cols = np.array([[1, 0.0]])
    plain = sensitivity_gram(states, cols, R, 1, 0, step_fn, 1)
    assert np.allclose(plain, (19 + 1e4) / 20 * base, rtol=1e-4)
    clipped = sensitivity_gram(states, cols, R, 1, 0, step_fn, 1, clip=10.0)
    assert np.allclose(clipped, (19 + 10) / 20 * base, rtol=1e-4)
    config = MeshConfig(metric="sensitivity", metric_clip=30.0)
    assert config.digest() != MeshConfig(metric="sensitivity").digest()
    with pytest.raises(ValueError, match="metric_clip"):
        MeshConfig(metric_clip=0.5)
