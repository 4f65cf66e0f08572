"""`montecarlo --engine contact` (`analysis.truth.contact_lives`): lives on the compliant-contact
engine, seeded like the compiled map's (same slope stream per life), censored where capped,
`slip` among the failure names, resumable from a checkpoint, and one-line refusals."""
import json
import subprocess
import sys

import numpy as np
import pytest

from fivelink_drake.analysis.truth.contact_lives import LifeSlopes, contact_lives
from fivelink_drake.analysis.truth.montecarlo import run_question
from fivelink_drake.analysis.truth.sampling import SlopeSampler
from fivelink_drake.errors import UserError
from fivelink_drake.model.spec import load_model, patched

NAMES = {"stance_knee", "swing_knee", "hip", "torso_top", "timeout", "non_finite", "slip", "integrator_error"}


def test_life_slopes_are_the_rigid_monte_carlos_stream():
    """Step k of life i gets the k-th draw of default_rng([seed, i]), as `simulate_lives` draws it."""
    slopes = SlopeSampler(5.0, 1.0)
    terrain = LifeSlopes(slopes, np.random.default_rng([7, 3]))
    got = [terrain.ground_for_step(k, (0.3 * k, 0.0)).slope_deg for k in range(5)]
    rng = np.random.default_rng([7, 3])
    want = [slopes.draw(rng, 1, k)[0] for k in range(5)]
    assert got == want
    with pytest.raises(RuntimeError):
        terrain.ground_for_step(9, (0.0, 0.0))


def test_contact_lives_are_capped_censored_and_resumable(tmp_path):
    ckpt = tmp_path / "lives.json"
    a = run_question("2", 5.0, 1.0, 2, max_steps=3, seed=1, engine="contact", checkpoint=ckpt)
    assert a["engine"] == "contact" and a["lives"] == 2
    data = json.loads(ckpt.read_text())
    assert sorted(data["lives"]) == ["0", "1"]
    lengths = [v[0] for v in data["lives"].values()]
    assert all(1 <= n <= 3 for n in lengths)
    for n, censored, cause, _, _, short in data["lives"].values():
        assert censored == (cause is None) and (not censored or n == 3)
        assert (censored or cause in NAMES) and 0 <= short < n
    # a third life appended to the checkpoint: the first two are read back, not re-walked
    b = run_question("2", 5.0, 1.0, 3, max_steps=3, seed=1, engine="contact", checkpoint=ckpt)
    again = json.loads(ckpt.read_text())["lives"]
    assert again["0"] == data["lives"]["0"] and again["1"] == data["lives"]["1"] and b["lives"] == 3
    with pytest.raises(UserError, match="another question"):
        run_question("2", 5.0, 1.0, 3, max_steps=4, seed=1, engine="contact", checkpoint=ckpt)
    ckpt.write_text("{not json")
    with pytest.raises(UserError, match="corrupt"):
        run_question("2", 5.0, 1.0, 3, max_steps=3, seed=1, engine="contact", checkpoint=ckpt)


def test_slippery_lives_end_in_slip():
    model = patched(load_model(), {"table_i.mu_s": 0.05}, "test")
    from fivelink_drake.analysis.truth.montecarlo import _starts
    from fivelink_drake.control.sets import model_controllers
    literal = load_model()
    x0 = _starts("nominal", "2", (1, 2), None, None, 2, 0, literal, model_controllers(literal))
    table = contact_lives(x0, 2, SlopeSampler(0.0, 1.0), "2", max_steps=5, model=model)
    assert table.causes == {"slip": 2} and list(table.lengths) == [1, 1] and table.estimator == "sample mean"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "fivelink_drake.cli", "montecarlo", *args],
                          capture_output=True, text=True)


@pytest.mark.parametrize("extra, words", [
    (["--chain"], "--chain"),
    (["--check-liftoff"], "--check-liftoff"),
    (["--executor", "process"], "--executor process"),
])
def test_cli_refuses_what_the_contact_engine_cannot_do(extra, words):
    r = _cli("--engine", "contact", "--controller", "2", "--lives", "1", *extra)
    assert r.returncode == 2 and words in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_cli_contact_lives(tmp_path):
    r = _cli("--engine", "contact", "--controller", "2", "--mu", "5", "--sigma", "1", "--lives", "1",
             "--max-steps", "2", "--checkpoint", str(tmp_path / "c.json"), "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["engine"] == "contact" and out["lives"] == 1 and 1 <= out["steps"] <= 2
    r = _cli("--controller", "2", "--lives", "1", "--checkpoint", str(tmp_path / "c.json"))
    assert r.returncode == 2 and "--checkpoint" in r.stderr


def test_drake_engine_lives_walk_the_same_slopes_as_the_compiled_map():
    """--engine drake: the reference diagram's lives, paired with the compiled map's (same seed,
    same slopes): two capped steps from the level gait on gentle slopes are censored on both."""
    drake = run_question("2", 0.0, 0.5, 1, max_steps=2, seed=4, engine="drake")
    fast = run_question("2", 0.0, 0.5, 1, max_steps=2, seed=4)
    assert drake["engine"] == "drake" and drake["steps"] == fast["steps"] == 2 and drake["censored"] == 1
