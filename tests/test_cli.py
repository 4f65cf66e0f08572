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


def test_step_rows_file(tmp_path):
    rows = tmp_path / "rows.csv"
    rows.write_text("controller,slope_deg,q1,q2,q3,q4,q5,qd1,qd2,qd3,qd4,qd5\n"
                    "1,0,212.73,267.5,0,0,-60.1,-130.8,0,0.24,0.05,0.5\n"
                    "2,-4,212.73,267.5,0,0,-60.1,-130.8,0,0.24,0.05,0.5\n"
                    "1,0,nan,267.5,0,0,-60.1,-130.8,0,0.24,0.05,0.5\n")
    out = tmp_path / "res.csv"
    r = run("step", "--in", str(rows), "--out", str(out))
    assert r.returncode == 0, r.stderr
    lines = out.read_text().splitlines()
    assert lines[0].startswith("row,controller,slope_deg,code,failure,q1") and len(lines) == 4
    assert lines[1].split(",")[4] == "ok" and 210 < float(lines[1].split(",")[5]) < 215
    assert lines[3].split(",")[4] == "invalid_state"
    rows.write_text("1,0,212\n")
    r = run("step", "--in", str(rows), "--out", str(out))
    assert r.returncode == 2 and "expected 12 fields" in r.stderr and "Traceback" not in r.stderr
