"""The designed set's mesh pipeline end to end under the physical limits (issue 34, deliverable 4):
`make mesh-designed` / `validate-designed` / `fig9-designed` on a CI-sized budget: a mesh of
configs/controllers/designed.toml under `--model limits`, a question on it, one validated case
(chain against full simulation of the same question) and Fig. 9's curves over the set."""
import json
import math

import numpy as np
import pytest

from fivelink_drake.cli import main
from fivelink_drake.control.sets import load_controller_set
from fivelink_drake.model.spec import load_model

# configs/designed.toml's method cut to seconds: slopes -4, 0, 4 deg (Table V's means), 4x Table
# IV's radii, 5 seed states, no guided growth; lift-off recorded as checked, as there
TINY = """[mesh]
controllers = [1, 2]
slope_min_deg = -4.0
slope_max_deg = 4.0
slope_step_deg = 4.0
threshold = 2.89
radius_scale = 4.0
radii_e3 = [3.5, 12.6, 2.6, 4.7, 1.4, 36.0, 2.4, 15.4, 66.6, 2.4]
seed_states = 5
seed = 0
max_iterations = 0
nominal_seeds = true
check_liftoff = true

[run]
batch_rows = 512
"""
DESIGNED = ("--model", "limits", "--controllers", "designed")


def cli(capsys, *args):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny mesh of the designed set under the limits model, built by `fivelink mesh`."""
    tmp = tmp_path_factory.mktemp("designed")
    (tmp / "tiny.toml").write_text(TINY)
    out = tmp / "mesh_designed.npz"
    assert main(["mesh", "--config", str(tmp / "tiny.toml"), *DESIGNED, "--out", str(out),
                 "--executor", "serial", "--quiet"]) == 0
    return out


def test_the_shipped_config_is_family_s_method_on_table_v_s_terrains():
    from fivelink_drake.analysis.mesh.config import MeshConfig
    designed, family = MeshConfig.named("designed"), MeshConfig.named("family")
    assert designed.guided and designed.frontier_self_fails and designed.check_liftoff
    assert (designed.metric, designed.radius_scale, designed.radii_e3) == (family.metric, family.radius_scale,
                                                                            family.radii_e3)
    assert designed.max_points < designed.guide_max_points
    for mu, sigma in ((-4.0, 1.5), (0.0, 3.0), (4.0, 2.0), (5.0, 1.0)):  # Table V's four
        assert mu in designed.guide_mu_deg and sigma in designed.guide_sigma_deg


def test_the_mesh_records_the_limits_model_and_the_designed_set(tiny, capsys):
    from fivelink_drake.analysis.questions.mesh import Mesh
    mesh = Mesh.load(tiny)
    cset = load_controller_set("designed", model=load_model("limits"))
    assert mesh.meta["model"]["name"] == "limits" and mesh.meta["model"]["digest"] == load_model("limits").digest()
    assert mesh.controller_set.names == cset.names and mesh.controller_set.digest() == cset.digest()
    assert mesh.controllers == list(range(1, len(cset) + 1)) and mesh.check_liftoff
    code, out, err = cli(capsys, "mesh-info", tiny)
    assert code == 0 and "model: limits (" in out and "controller set: designed (" in out, err
    code, out, err = cli(capsys, "validate", tiny, "--model", "literal", "--out", tiny.parent / "v_bad",
                         "--cases", "level:0:2")
    assert code == 2 and err.count("\n") == 1 and "--model" in err, err  # another model's questions: refused


def test_a_question_and_a_validated_case_under_the_limits(tiny, capsys):
    code, out, err = cli(capsys, "analyze", tiny, *DESIGNED, "--controller", "level", "--mu", "0", "--sigma", "2",
                         "--json")
    assert code == 0, err
    answer = json.loads(out)
    assert 1 <= answer["steps_exact_nominal"] < math.inf
    code, out, err = cli(capsys, "validate", tiny, *DESIGNED, "--out", tiny.parent / "v", "--cases", "level:0:2",
                         "--budget", "3000", "--no-continuous", "--executor", "serial", "--quiet")
    assert code == 0, err
    (row,) = json.loads((tiny.parent / "v" / "validation.json").read_text())["rows"]
    assert row["controller"] == "1" and (row["mu"], row["sigma"]) == (0.0, 2.0)
    assert row["exact_nominal"] == pytest.approx(answer["steps_exact_nominal"], rel=1e-9)  # the same question
    assert row["lives"] >= 30 and row["censored"] == 0 and 1 <= row["sim_nominal"] < math.inf
    lo, hi = row["sim_nominal_ci95"]
    assert lo <= row["sim_nominal"] <= hi
    assert row["err_exact"] == pytest.approx((row["exact_nominal"] - row["sim_nominal"]) / row["sim_nominal"])
    model_failures = {"slip", "impact_slip", "scuff", "no_liftoff", "stance_liftoff", "stance_knee", "swing_knee",
                      "hip", "torso_top", "timeout"}
    assert row["causes"] and set(row["causes"]) <= model_failures and sum(row["causes"].values()) == row["lives"]


def test_fig9_over_the_designed_set(tiny):
    from fivelink_drake.analysis.questions.mesh import Mesh
    from fivelink_drake.analysis.questions.policies import BestFixed
    from fivelink_drake.analysis.questions.sweeps import curves, names
    mesh = Mesh.load(tiny)
    data = curves(mesh, mus=(-4.0, 0.0, 4.0), sigmas=(2.0,), sigma_n=1.0)
    assert list(data["steps"]) == names(True, mesh) == [*mesh.controller_set.names, "simple switching", "optimal"]
    assert isinstance(data["policies"][("simple switching", 2.0)], BestFixed)
    opt = np.asarray(data["steps"]["optimal"][2.0])
    for name in names(False, mesh):
        assert np.all(opt >= np.asarray(data["steps"][name][2.0]) * (1 - 1e-6)), name


def test_the_report_s_design_section_reads_stored_runs_and_asks_the_chain_only_of_its_own(tiny, tmp_path):
    from fivelink_drake.analysis.questions.mesh import Mesh
    from fivelink_drake.report.sections import design_section
    mesh = Mesh.load(tiny)
    row = {"controller": "level", "mu": 0.0, "sigma": 3.0, "lives": 100, "cap": 1000, "censored": 0, "mean_life": 12.5,
           "ci95": [10.0, 15.0], "cost_of_transport": 0.5, "friction_ratio": 0.6, "impact_ratio": 0.5,
           "least_clearance_m": 0.0, "peak_torque": 100.0, "speed_m_s": 0.9}
    ours = {"label": "designed, limits", "model": mesh.meta["model"], "controllers": mesh.controller_set.summary(),
            "command": "x", "terrains": [row]}
    other = dict(ours, label="another set", controllers={"name": "other", "digest": "0" * 16}, terrains=[row])
    path = tmp_path / "t.json"
    path.write_text(json.dumps({"runs": [ours, other]}))
    html = design_section(mesh, path)
    chain = mesh.answer(1, 0.0, 3.0)
    assert f"{chain:.4g}" in html and "1 of 2" in html and html.count("12.5") == 2
    assert "no table at" in design_section(mesh, tmp_path / "missing.json")
