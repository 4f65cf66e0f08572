"""Safe sets (Figs. 7-8): a hand-made chain with a known answer, the CLI on the CI mesh."""
import json
import subprocess
import sys

import numpy as np
import pytest

from fivelink_drake.analysis.questions.safety import check_bounds, levels, safe_mask, safety_report, widest_bounds

F = 4  # the failure state of the hand-made mesh
# columns (controller, slope): c1 at -1, 0, 1 then c2 at -1, 0, 1
HAND = {"columns": np.array([[1, -1], [1, 0], [1, 1], [2, -1], [2, 0], [2, 1]], float),
        "M": np.array([[0, 1, 0, 0, 1, 0],      # 0 -> 0 or 1
                       [0, 0, F, 0, 0, 0],      # 1 fails on (c1, +1)
                       [2, 2, 2, F, 2, 2],      # 2 fails on (c2, -1)
                       [3, 1, 3, 3, 3, 3]], np.int32),  # 3 -> 1 on (c1, 0)
        "P": np.zeros((4, 10)), "metric": np.eye(10)}


def test_levels_and_safe_sets_of_a_hand_made_chain():
    np.testing.assert_array_equal(levels(HAND, (1,), (-1, 1)), [2, 1, np.inf, 2])
    np.testing.assert_array_equal(safe_mask(HAND, (1,), (-1, 0)), [True] * 4)
    np.testing.assert_array_equal(safe_mask(HAND, (2,), (-1, 1)), [True, True, False, True])
    # switching: safe for any controller sequence
    assert not safe_mask(HAND, (1, 2), (-1, 1)).any()
    np.testing.assert_array_equal(safe_mask(HAND, (1, 2), (0, 1)), [False, False, True, False])
    np.testing.assert_array_equal(safe_mask(HAND, (1, 2), (-1, 0)), [True, True, False, True])


def test_margin_lets_the_adversary_move_the_state_to_nearby_points():
    """Points on a line (metric units): 0 at x = 0 goes to 1; 1 at x = 3 stays at 1; 2 at
    x = 4.5 fails. Without a margin 0 and 1 are safe; with R = 2 the adversary may put the
    walker landing on 1 onto 2 (1.5 away), so 1 and 0 are unsafe at level 2; with R = 1 nothing
    changes; a margin below every spacing gives the same levels as none."""
    P = np.zeros((3, 10))
    P[:, 0] = [0.0, 3.0, 4.5]
    line = {"columns": np.array([[1, 0.0]]), "M": np.array([[1], [1], [3]], np.int32), "P": P, "metric": np.eye(10)}
    np.testing.assert_array_equal(levels(line, (1,), (0, 0)), [np.inf, np.inf, 1])
    np.testing.assert_array_equal(levels(line, (1,), (0, 0), margin=1.0), [np.inf, np.inf, 1])
    np.testing.assert_array_equal(levels(line, (1,), (0, 0), margin=2.0), [2, 2, 1])
    apart = {**HAND, "P": np.eye(4, 10) * 10.0}  # HAND's points 10 units apart (there they coincide)
    for ctrl in ((1,), (2,), (1, 2)):
        np.testing.assert_array_equal(levels(apart, ctrl, (-1, 1), margin=1.0), levels(HAND, ctrl, (-1, 1)))
    with pytest.raises(ValueError, match="margin"):
        safety_report(line, margin=-1.0)


def test_widest_bounds_of_a_hand_made_chain():
    w = widest_bounds(HAND, (1, 2))
    assert w["upper_by_lower"] == {-1.0: 0.0, 0.0: 1.0, 1.0: 1.0}
    assert w["maximal"] == [(-1.0, 0.0), (0.0, 1.0)]
    assert w["widest"] == (-1.0, 0.0)  # a tie in width: the one with more safe points
    assert widest_bounds(HAND, (1,))["widest"] == (-1.0, 1.0)
    r = safety_report(HAND)["policies"]
    assert r["2"]["bounds"] == [-1.0, 1.0] and r["2"]["safe_points"] == [0, 1, 3]
    assert r["switching"]["unsafe_levels"] == {"1": 1, "2": 0, "3+": 0, "unsafe": 1}


def test_bounds_are_checked():
    assert check_bounds(HAND["columns"], (-1, 1)) == (-1.0, 1.0)
    with pytest.raises(ValueError, match="not one of the mesh's slopes"):
        check_bounds(HAND["columns"], (-2, 1))
    with pytest.raises(ValueError, match="A <= B"):
        check_bounds(HAND["columns"], (1, -1))


def run(*args):
    return subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *args], capture_output=True, text=True)


def test_safety_cli_json_plots_and_bad_input(ci_mesh, tmp_path):
    r = run("safety", str(ci_mesh), "--plots", str(tmp_path / "p"))
    assert r.returncode == 0 and "controller 1: widest bounds" in r.stdout, r.stderr
    assert (tmp_path / "p" / "fig7.png").exists() and (tmp_path / "p" / "fig8.png").exists()
    r = run("safety", str(ci_mesh), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)["policies"]
    assert set(out) == {"1", "2", "switching"}
    for p in out.values():
        assert "bounds" in p and "safe_points" in p
    r = run("safety", str(ci_mesh), "--bounds", "0", "0", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["policies"]["1"]["bounds"] == [0.0, 0.0]
    wide = run("safety", str(ci_mesh), "--bounds", "0", "0", "--margin", "3", "--json")
    narrow = json.loads(r.stdout)["policies"]
    assert wide.returncode == 0 and json.loads(wide.stdout)["margin"] == 3.0
    for key, p in json.loads(wide.stdout)["policies"].items():  # a margin only removes safe points
        assert set(p["safe_points"]) <= set(narrow[key]["safe_points"])
    for args, needle in ((("--bounds", "-10", "0"), "not one of the mesh's slopes"),
                         (("--bounds", "8", "0"), "A <= B"), (("--bounds", "0"), "expected 2 arguments"),
                         (("--margin", "-1"), "outside the allowed range")):
        r = run("safety", str(ci_mesh), *args)
        assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)


def test_safety_simulation_check_runs_on_the_ci_mesh(ci_mesh):
    from fivelink_drake.analysis.questions.mesh import Mesh
    from fivelink_drake.analysis.truth.safety_check import check_policy
    mesh = Mesh.load(ci_mesh)
    bounds = widest_bounds(mesh, (1,))["widest"]
    r = check_policy(mesh, (1,), bounds, lives=3, steps=5, seed=0)
    for mode in r:
        assert r[mode]["lives"] <= 3 and 0 <= r[mode]["falls"] <= r[mode]["lives"]
