"""The CLI: a short walk with its JSON, and one-line errors with non-zero exit for bad input."""
import argparse
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from fivelink_drake.cli import build_parser


def run(*args):
    return subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *args], capture_output=True, text=True)


def test_walk_json(tmp_path):
    path = tmp_path / "w.json"
    r = run("walk", "--controller", "2", "--steps", "2", "--terrain", "flat", "--quiet", "--accuracy", "1e-3",
            "--log", str(path))
    assert r.returncode == 0, r.stderr
    assert "steps taken: 2 of 2" in r.stdout
    doc = json.loads(path.read_text())
    assert doc["schema"] == "fivelink-walk/1" and len(doc["steps"]) == 2
    step = doc["steps"][-1]
    assert 190 < step["q_deg"][0] < 215 and -150 < step["qdot_deg_s"][0] < -90
    assert set(step["diagnostics"]) >= {"duration", "scuff_depth", "max_friction_ratio", "impulse_ratio"}


def test_walk_fast_plots(tmp_path):
    """--plots with the compiled engine: Fig. 4 of the fast walk, Fig. 3 of its middle step walked
    again on the Drake walker."""
    out = tmp_path / "plots"
    r = run("walk", "--engine", "fast", "--steps", "30", "--terrain", "slopes", "--sigma", "2",
            "--controller", "random", "--seed", "4", "--quiet", "--plots", str(out))
    assert r.returncode == 0, r.stderr
    assert "steps taken: 30 of 30" in r.stdout
    note = next(line for line in r.stdout.splitlines() if line.startswith("Fig. 3:"))
    assert "step 15 walked again on the Drake walker" in note and "FAILED" not in note
    assert float(re.search(r"by (\S+) deg at most", note).group(1)) < 0.01
    for name in ("fig3.png", "fig4.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
        assert f"wrote {out / name}" in r.stdout


def test_walk_with_the_simple_switching(tmp_path):
    path = tmp_path / "w.json"
    r = run("walk", "--engine", "fast", "--controller", "simple", "--band", "-1", "1", "--steps", "30", "--terrain",
            "slopes", "--sigma", "2", "--seed", "1", "--quiet", "--log", str(path))
    assert r.returncode in (0, 1), r.stderr
    doc = json.loads(path.read_text())
    assert doc["controller"] == "simple" and doc["band_deg"] == [-1.0, 1.0] and doc["sigma_n_deg"] == 1.0
    chosen = [s["controller"] for s in doc["steps"]]
    assert len(chosen) >= 10 and set(chosen) == {1, 2}
    near = [abs(s["slope_deg"]) < 0.5 for s in doc["steps"]]  # well inside the band: mostly controller 1
    assert sum(c == 1 for c, n in zip(chosen, near) if n) > sum(c == 2 for c, n in zip(chosen, near) if n)


def test_walk_with_the_optimal_policy_of_a_mesh(tmp_path, ci_mesh):
    path = tmp_path / "w.json"
    r = run("walk", str(ci_mesh), "--engine", "fast", "--controller", "optimal", "--steps", "20",
            "--terrain", "slopes", "--sigma", "3", "--quiet", "--log", str(path))
    assert r.returncode in (0, 1), r.stderr
    doc = json.loads(path.read_text())
    assert doc["controller"] == "optimal" and doc["mesh"] == str(ci_mesh) and len(doc["steps"]) >= 5


ROW = "212.73,267.5,0,0,-60.1,-130.8,0,0.24,0.05,0.5"

# Every bad input of issue 10 and more: (arguments, words the one error line must contain).
# {tmp} is a folder holding: file (a regular file), dir/ (a folder), far.csv (a row with
# q1 = 1e6 deg), steep.csv (a row on a 50 deg slope), typed.toml (a wrong-typed setting).
BAD_INPUTS = [
    ("walk --accuracy 0 --steps 1", ["--accuracy", "0", "1e-08", "0.1"]),
    ("walk --accuracy -1", ["--accuracy", "-1", "1e-08"]),
    ("walk --accuracy nan", ["--accuracy", "nan"]),
    ("walk --accuracy fast", ["--accuracy", "'fast'", "not a number"]),
    ("walk --terrain slopes --mu 89", ["--mu", "89", "[-30, 30] deg"]),
    ("walk --terrain slopes --mu nan", ["--mu", "nan"]),
    ("walk --terrain slopes --sigma -1 --steps 1", ["--sigma", "-1", "[0, 30]"]),
    ("walk --terrain sine --mu 2", ["--mu 2", "--terrain slopes"]),
    ("walk --terrain flat --sigma 3", ["--sigma 3", "--terrain slopes"]),
    ("walk --seed -1", ["--seed", "-1", ">= 0"]),
    ("walk --seed 1.5", ["--seed", "'1.5'", "integer"]),
    ("walk --steps -4", ["--steps", "-4", ">= 1"]),
    ("walk --steps many", ["--steps", "'many'"]),
    ("walk --controller 3", ["--controller", "'3'", "random"]),
    ("walk --terrain moon", ["--terrain", "'moon'", "slopes"]),
    ("walk --engine warp", ["--engine", "'warp'", "fast"]),
    ("walk --engine fast --html {tmp}/w.html", ["--html", "--engine drake"]),
    ("walk --engine fast --accuracy 1e-3", ["--accuracy", "--engine drake"]),
    ("walk --log {tmp}/file/w.json", ["--log", "is a file, not a directory"]),
    ("walk --log {tmp}/dir", ["--log", "is a directory"]),
    ("walk --json {tmp}/a.json --log {tmp}/b.json", ["--json", "takes no file", "--log"]),
    ("walk --html {tmp}/file/w.html", ["--html", "not a directory"]),
    ("walk --plots {tmp}/file", ["--plots", "not a directory"]),
    ("walk --engine fast --plots {tmp}/file", ["--plots", "not a directory"]),
    ("walk --controller optimal --steps 2", ["--controller optimal", "needs MESH", "--terrain slopes"]),
    ("walk {tmp}/file --controller optimal --terrain flat", ["--controller optimal", "--terrain slopes"]),
    ("walk {tmp}/file", ["MESH", "only --controller optimal"]),
    ("walk --controller simple --band 2 1", ["--band", "2,1", "lo <= hi"]),
    ("walk --controller simple --sigma-n -1", ["--sigma-n", "-1", "[0, 30] deg"]),
    ("walk {tmp}/missing.npz --controller optimal --terrain slopes", ["missing.npz", "does not exist"]),
    ("walk --bogus", ["unrecognized", "--bogus"]),
    ("step --in {tmp}/far.csv --out {tmp}/r.csv", ["far.csv", "row 0", "q1 = 1e+06 deg", "[0, 360]"]),
    ("step --in {tmp}/steep.csv --out {tmp}/r.csv", ["slope", "50", "45"]),
    ("step --in {tmp}/missing.csv --out {tmp}/r.csv", ["missing.csv", "does not exist"]),
    ("step --in {tmp}/far.csv --out {tmp}/r.txt", ["--out", "'.txt'", ".csv, .npy"]),
    ("step --in {tmp}/far.csv --out {tmp}/file/r.csv", ["--out", "not a directory"]),
    ("mesh --config bogus --out {tmp}/m.npz", ["--config", "bogus", "ci", "paper", "TOML"]),
    ("mesh --config {tmp}/typed.toml --out {tmp}/m.npz", ["--config", "threshold", "number", "'2.89'"]),
    ("mesh --config ci --executor serial --workers 2 --out {tmp}/m.npz", ["--workers", "--executor process"]),
    ("mesh --config ci --scheduler tcp://h:8786 --out {tmp}/m.npz", ["--scheduler", "--executor dask"]),
    ("mesh --config ci --out {tmp}/file/m.npz", ["--out", "not a directory"]),
    ("mesh-info {tmp}/missing.npz", ["missing.npz", "does not exist"]),
    ("analyze {tmp}/dir", ["MESH", "is a directory", "mesh file (.npz)"]),
    ("analyze {tmp}/other.npz", ["other.npz", "not a fivelink mesh"]),
    ("safety {tmp}/other.npz --bounds 3 -5", ["--bounds 3 -5", "lower bound A is above the upper B"]),
    ("montecarlo --mu 100", ["--mu", "100", "[-30, 30]"]),
    ("walk --html {tmp}/w.png --steps 1", ["--html", "'.png'", ".html"]),
    ("montecarlo --controller 2 --band -1 0", ["--band -1 0", "only --controller simple"]),
]


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bad")
    (tmp / "file").write_text("x")
    (tmp / "dir").mkdir()
    (tmp / "far.csv").write_text("1,0,1e6," + ROW.split(",", 1)[1] + "\n")
    (tmp / "steep.csv").write_text("1,50," + ROW + "\n")
    (tmp / "typed.toml").write_text('[mesh]\nthreshold = "2.89"\n')
    np.savez(tmp / "other.npz", a=np.zeros(2))  # a readable .npz that is not a mesh
    return tmp


@pytest.mark.parametrize("args, needles", BAD_INPUTS, ids=[a for a, _ in BAD_INPUTS])
def test_bad_input_exits_with_one_line(args, needles, bad_files):
    r = run(*args.format(tmp=bad_files).split())
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0], r.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def test_help_shows_defaults_examples_exit_codes_and_version():
    top = run("--help").stdout
    assert "Saglam" in top and "exit status: 0 ok; 1" in top and "The ``fivelink``" not in top
    for command in ("walk", "step", "mesh", "mesh-info"):
        text = run(command, "--help").stdout
        assert "example:" in text and f"fivelink {command} " in text and "2 bad input" in text
    walk = " ".join(run("walk", "--help").stdout.split())
    for shown in ("'random': drawn uniformly each step (--seed);", "chain for --terrain slopes --mu --sigma (default: 1)",
                  "Drake walker (default accuracy, about a second)", "(>= 1) (default: 20)", "(default: sine)",
                  "--terrain slopes (default: 0)", "(default: drake)", "(default 1e-4)"):
        assert shown in walk, shown
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    for name in ("walk", "step", "mesh", "mesh-info"):  # stability is being replaced (analyze, montecarlo)
        for action in commands[name]._actions:
            assert action.help, (name, action.dest)
    r = run("--version")
    assert r.returncode == 0 and re.fullmatch(r"fivelink-drake \d+\.\d+\.\d+\S*\n", r.stdout)


def test_broken_pipe_ends_quietly(tmp_path):
    err = tmp_path / "err.txt"
    for args in ("--help", "walk --help", "walk --engine fast --steps 2 --terrain flat --quiet"):
        cmd = f"{sys.executable} -m fivelink_drake.cli {args} 2>{err} | head -c 1 >/dev/null"
        subprocess.run(["bash", "-c", "set -o pipefail; " + cmd], check=False)
        assert err.read_text() == "", (args, err.read_text())


def test_json_omits_the_slope_distribution_on_fixed_terrain(tmp_path):
    path = tmp_path / "new" / "w.json"  # a missing folder is created
    r = run("walk", "--engine", "fast", "--steps", "1", "--terrain", "sine", "--quiet", "--log", str(path))
    assert r.returncode == 0, r.stderr
    doc = json.loads(path.read_text())
    assert doc["terrain"] == "sine" and "mu_deg" not in doc and "sigma_deg" not in doc


def test_walk_json_prints_the_log_on_stdout_and_the_former_spelling_warns(tmp_path):
    """--json prints on stdout, as every command's (docs/cli.md); ``--json PATH`` is --log PATH, with a warning."""
    r = run("walk", "--engine", "fast", "--steps", "2", "--terrain", "flat", "--quiet", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)  # stdout is the JSON alone
    assert doc["schema"] == "fivelink-walk/1" and len(doc["steps"]) == 2
    path = tmp_path / "old.json"
    r = run("walk", "--engine", "fast", "--steps", "2", "--terrain", "flat", "--quiet", "--json", str(path))
    assert r.returncode == 0, r.stderr
    assert "steps taken: 2 of 2" in r.stdout and json.loads(path.read_text())["steps"]
    assert r.stderr.count("fivelink: warning: walk --json PATH is deprecated: use --log") == 1, r.stderr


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
