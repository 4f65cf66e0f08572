"""The URDF carries Table I, and the coordinate map agrees with the plant's kinematics."""

import numpy as np
import pytest

from conftest import random_states
from fivelink_drake.model.coordinates import ABS, floating_positions
from fivelink_drake.model.urdf import make_floating_plant, make_pinned_plant, parameters_from_plant


def test_urdf_matches_table_1():
    p = parameters_from_plant()
    expected = dict(m_torso=12, m_femur=6.8, m_tip=3.2, I_torso=1.33, I_femur=0.47, I_tip=0.20,
                    l_torso=0.63, l_femur=0.4, l_tip=0.4, p_torso=0.24, p_femur=0.11, p_tip=0.24, g=9.81)
    for name, value in expected.items():
        assert getattr(p, name) == pytest.approx(value, abs=1e-12), name
    np.testing.assert_allclose(parameters_from_plant(make_pinned_plant()).as_array(), p.as_array(), atol=1e-14)
    assert p.total_mass == pytest.approx(32.0)


def _e(phi):
    return np.array([-np.sin(phi), np.cos(phi)])


def test_points_follow_the_paper_convention(dynamics):
    """Hand-built link vectors (docs/conventions.md) against the re-rooted Drake plant."""
    p = parameters_from_plant()
    for x in random_states(200, seed=1):
        phi = ABS @ x[:5]  # stance tip, stance femur, torso, swing femur, swing tip
        knee1 = -p.l_tip * _e(phi[0])
        hip = knee1 - p.l_femur * _e(phi[1])
        pts = dynamics.points(x[:5])
        np.testing.assert_allclose(pts["stance_knee"], knee1, atol=1e-12)
        np.testing.assert_allclose(pts["hip"], hip, atol=1e-12)
        np.testing.assert_allclose(pts["torso_top"], hip + p.l_torso * _e(phi[2]), atol=1e-12)
        knee2 = hip + p.l_femur * _e(phi[3])
        np.testing.assert_allclose(pts["swing_knee"], knee2, atol=1e-12)
        np.testing.assert_allclose(pts["swing_foot"], knee2 + p.l_tip * _e(phi[4]), atol=1e-12)


def test_floating_plant_agrees_with_pinned(dynamics):
    plant = make_floating_plant()
    ctx = plant.CreateDefaultContext()
    for leg in "ab":
        other = "b" if leg == "a" else "a"
        for x in random_states(20, seed=2):
            pts = dynamics.points(x[:5])
            plant.SetPositions(ctx, floating_positions(plant, x[:5], pts["hip"], leg))
            for foot, name in ((leg, "stance_foot"), (other, "swing_foot")):
                p = plant.GetFrameByName(f"foot_{foot}").CalcPoseInWorld(ctx).translation()[[0, 2]]
                np.testing.assert_allclose(p, pts[name], atol=1e-12)


def test_jacobian_matches_finite_differences(dynamics):
    x = random_states(1, seed=3)[0]
    J = dynamics.point_jacobian(x[:5], "swing_foot")
    eps = 1e-6
    for i in range(5):
        dq = np.zeros(5)
        dq[i] = eps
        fd = (dynamics.points(x[:5] + dq)["swing_foot"] - dynamics.points(x[:5] - dq)["swing_foot"]) / (2 * eps)
        np.testing.assert_allclose(J[:, i], fd, atol=1e-8)


def test_zero_torque_conserves_energy():
    """The hybrid system's own derivatives, zero torque, ground far below: E constant over 1 s."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource
    from fivelink_drake.model.terrain import HeightFunction
    from fivelink_drake.control.params import CONTROLLERS
    from fivelink_drake.sim.hybrid import FiveLinkHybrid, Mode

    terrain = HeightFunction(lambda x: -100.0, lambda x: 0.0)
    builder = DiagramBuilder()
    hybrid = builder.AddSystem(FiveLinkHybrid(terrain, lambda *a: 1, max_step_time=100.0, controllers=CONTROLLERS))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
    builder.Connect(zero.get_output_port(), hybrid.torque_port)
    sim = Simulator(builder.Build())
    ctx = hybrid.GetMyMutableContextFromRoot(sim.get_mutable_context())
    x0 = random_states(1, seed=4)[0] * np.r_[np.ones(5), 0.3 * np.ones(5)]
    hybrid.set_initial(ctx, x0, Mode(ground=terrain.ground_for_step(0, (0, 0)), steps_left=10))
    sim.get_mutable_integrator().set_target_accuracy(1e-11)
    sim.get_mutable_context().SetAccuracy(1e-11)

    def energy():
        x = hybrid.x(ctx)
        return sum(hybrid.dynamics.energy(x[:5], x[5:]))

    e0 = energy()
    sim.AdvanceTo(1.0)
    assert sim.get_context().get_time() == pytest.approx(1.0)
    scale = abs(e0) + abs(hybrid.dynamics.energy(x0[:5], x0[5:])[0])
    assert abs(energy() - e0) / scale < 1e-6
    assert np.max(np.abs(hybrid.x(ctx) - x0)) > 0.1  # it really moved


@pytest.mark.parametrize("name", ["literal", "tip_from_foot", "recalled_com"])
def test_the_plant_reads_back_the_model_files_table_i(name):
    """The Drake plant parsed from a model's URDF text gives back the Table I the compiled map
    reads from the model file (`ModelSpec.parameters`), to the URDF text's rounding (an ulp)."""
    from fivelink_drake.model.spec import load_model
    from fivelink_drake.model.urdf import make_floating_plant, parameters_from_plant
    spec = load_model(name)
    np.testing.assert_allclose(parameters_from_plant(make_floating_plant(model=spec)).as_array(),
                               spec.parameters().as_array(), rtol=1e-15, atol=1e-15)
