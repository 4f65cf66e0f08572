"""The CLI: a short walk with its JSON, and one-line errors with non-zero exit for bad input."""
import json
import subprocess
import sys

import pytest


def run(*args):
    return subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *args], capture_output=True, text=True)


def test_walk_json(tmp_path):
    path = tmp_path / "w.json"
    r = run("walk", "--controller", "2", "--steps", "2", "--terrain", "flat", "--quiet", "--accuracy", "1e-3",
            "--json", str(path))
    assert r.returncode == 0, r.stderr
    assert "steps taken: 2 of 2" in r.stdout
    doc = json.loads(path.read_text())
    assert doc["schema"] == "fivelink-walk/1" and len(doc["steps"]) == 2
    step = doc["steps"][-1]
    assert 190 < step["q_deg"][0] < 215 and -150 < step["qdot_deg_s"][0] < -90
    assert set(step["diagnostics"]) >= {"duration", "scuff_depth", "max_friction_ratio", "impulse_ratio"}


@pytest.mark.parametrize("args, needle", [
    (["walk", "--controller", "3"], "--controller"),
    (["walk", "--steps", "-4"], "--steps"),
    (["walk", "--steps", "many"], "--steps"),
    (["walk", "--terrain", "moon"], "--terrain"),
    (["walk", "--terrain", "slopes", "--sigma", "-1", "--steps", "1"], "sigma"),
    (["walk", "--terrain", "slopes", "--mu", "nan"], "--mu"),
])
def test_bad_input_exits_with_one_line(args, needle):
    r = run(*args)
    assert r.returncode != 0
    assert "Traceback" not in r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert "error" in last and needle in last
