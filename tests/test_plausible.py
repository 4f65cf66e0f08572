"""A state far from every walking state (radians typed where degrees belong) is warned about by
`fivelink step` and refused by `montecarlo --start`; walking states are never flagged."""
import subprocess
import sys

import numpy as np
import pytest

from fivelink_drake.sim.plausible import far_from_walking, far_rows_warning, walking_state_problem

DEG = np.pi / 180
README_ROW = [212.73, 267.5, 0, 0, -60.1, -130.8, 0, 0.24, 0.05, 0.5]  # the README's example (deg, deg/s)
RADIANS_ROW = [3.713, 4.669, 0, 0, -1.049, -2.283, 0, 0.0042, 0.0009, 0.0087]  # the same, in rad, rad/s
RADIANS_START = "3.5,4.2,0,0,-0.7,-2,0,0,0,0"


def run(*args):
    return subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *args], capture_output=True, text=True,
                          timeout=600)


def test_radians_are_flagged_with_a_hint_and_the_readme_row_is_not():
    assert walking_state_problem(np.array(README_ROW) * DEG) is None
    problem = walking_state_problem(np.array(RADIANS_ROW) * DEG)
    assert problem.startswith("not near any walking state: q2 = 4.669 deg")
    assert "stance foot is 0.80 m above the hip" in problem
    assert "look like radians: read as radians they are q1..q5 = 212.7, 267.5, 0, 0, -60.1 deg" in problem
    start = np.array([float(v) for v in RADIANS_START.split(",")]) * DEG
    assert "look like radians" in walking_state_problem(start)


def test_other_far_states_are_flagged_without_the_radians_reading():
    upside = np.array([212, 267, 0, 0, 120, -130, 0, 0, 0, 0]) * DEG  # torso pointing down: q5 far off
    problem = walking_state_problem(upside)
    assert problem.startswith("not near any walking state: q5 = 120 deg") and "radians" not in problem
    flat = np.array([110, 240, 0, 0, -10, -130, 0, 0, 0, 0]) * DEG  # the stance leg 80 deg from vertical
    assert "the hip is only" in walking_state_problem(flat)
    assert far_from_walking(np.array([README_ROW, [np.nan] * 10, RADIANS_ROW]) * DEG).tolist() == [False, False, True]


def test_no_point_of_the_ci_mesh_is_flagged(ci_mesh):
    from fivelink_drake.analysis.mesh.artifact import load_mesh
    mesh, _ = load_mesh(ci_mesh)
    assert not far_from_walking(mesh["P"]).any()
    assert far_rows_warning(mesh["P"]) is None


def test_no_state_of_walks_on_rough_ground_is_flagged():
    from fivelink_drake.control.params import CONTROLLERS
    from fivelink_drake.engines import make_walker
    from fivelink_drake.model.terrain import RandomSlopes
    from fivelink_drake.nominal import reference_guess
    fast = make_walker("fast")
    states = []
    for seed, controller in ((0, "random"), (1, 1), (2, 2)):
        log = fast.walk(reference_guess(CONTROLLERS[1]), 300, controller, RandomSlopes(0.0, 4.0, seed=seed), seed=seed)
        states += [r.x_pre for r in log.steps] + [r.x_end for r in log.records if r.failure]  # the falls too
    assert len(states) > 100
    assert not far_from_walking(np.array(states)).any()


def test_step_warns_about_far_rows_and_still_steps_them(tmp_path):
    rows = tmp_path / "rows.csv"
    rows.write_text("\n".join("1,0," + ",".join(map(str, r)) for r in (README_ROW, RADIANS_ROW, README_ROW)) + "\n")
    r = run("step", "--in", str(rows), "--out", str(tmp_path / "res.csv"))
    assert r.returncode == 0, r.stderr
    warning = r.stderr.strip().splitlines()
    assert len(warning) == 1 and warning[0].startswith(
        "fivelink: warning: 1 of 3 rows is far from every walking state (row 1; stepped anyway)"), r.stderr
    assert "look like radians" in warning[0]
    assert len((tmp_path / "res.csv").read_text().splitlines()) == 4  # every row stepped and written
    rows.write_text("1,0," + ",".join(map(str, README_ROW)) + "\n")
    r = run("step", "--in", str(rows), "--out", str(tmp_path / "res.csv"))
    assert r.returncode == 0 and r.stderr == "", r.stderr


@pytest.mark.parametrize("extra", [[], ["--json"]])
def test_montecarlo_refuses_a_start_in_radians(extra):
    r = run("montecarlo", "--start", RADIANS_START, "--lives", "2", *extra)
    assert r.returncode == 2 and r.stdout == "", (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"fivelink: error: --start {RADIANS_START}: not near any walking")
    assert "look like radians" in lines[0]


def test_montecarlo_takes_a_start_in_degrees():
    r = run("montecarlo", "--start", ",".join(map(str, README_ROW)), "--lives", "2", "--max-steps", "5")
    assert r.returncode == 0, r.stderr
    assert "from the given state" in r.stdout
