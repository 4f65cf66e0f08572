"""The measuring tool of docs/design.md (`analysis.truth.admissibility`): nominal and terrain rows."""
import pytest

from fivelink_drake.model.spec import load_model


def test_nominal_row_reports_the_issues_numbers():
    """The paper's controllers on their level gait (issue 34's table): |Ft/Fn| 2.79 / 2.36, peak
    torque 427 / 341 N m; admissible under the paper's own failure set, not under the limits."""
    from fivelink_drake.analysis.truth.admissibility import nominal_row
    from fivelink_drake.control.sets import load_controller_set
    literal, limits = load_model("literal"), load_model("limits")
    for name, ratio, torque in (("c1", 2.79, 427), ("c2", 2.36, 341)):
        r = nominal_row(literal, load_controller_set("paper", model=literal), name)
        assert r["failure"] is None and r["start"] == "gait under the model"
        assert r["friction_ratio"] == pytest.approx(ratio, abs=0.01)
        assert r["peak_commanded_torque"] == pytest.approx(torque, abs=1) == pytest.approx(r["peak_torque"], abs=1)
        assert r["least_clearance_m"] <= 0 and 0.3 < r["cost_of_transport"] < 1.5
        s = nominal_row(limits, load_controller_set("paper", model=limits), name)
        assert s["failure"] is not None and s["start"] == "gait without the torque limit"
        assert s["peak_commanded_torque"] == pytest.approx(torque, abs=1) and s["peak_torque"] == 100.0


def test_terrain_row_counts_every_life():
    from fivelink_drake.analysis.truth.admissibility import terrain_row
    from fivelink_drake.control.sets import load_controller_set
    literal = load_model("literal")
    r = terrain_row(literal, load_controller_set("paper", model=literal), "c2", 5.0, 1.0, lives=12, cap=30)
    assert sum(r["causes"].values()) + r["censored"] == 12
    assert r["ci95"][0] <= r["mean_life"] <= r["ci95"][1] and r["mean_life"] >= 1
    assert r["friction_ratio"] > 0.7 and r["peak_torque"] > 100  # the paper's controller needs both
    assert 0.3 < r["cost_of_transport"] < 2 and 0.5 < r["speed_m_s"] < 2
