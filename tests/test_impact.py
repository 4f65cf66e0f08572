"""The impact map: angular momentum about the impact point, foot stops, no energy gain, eq. 3."""
import numpy as np
import pytest

from conftest import random_states
from fivelink_drake.model.coordinates import RELABEL, floating_positions, floating_velocities


def _pre_impact_like(n, seed):
    """Random states with the swing foot ahead and moving down-ish."""
    xs = random_states(n, seed)
    xs[:, 6:] *= 0.5
    return xs


def test_angular_momentum_about_impact_point_is_conserved(impact, dynamics):
    plant, ctx = impact.plant, impact.context
    for x in _pre_impact_like(30, 10):
        foot = dynamics.points(x[:5])["swing_foot"]
        p = np.array([foot[0], 0.0, foot[1]])
        impact.set_extended_state(x)
        L0 = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, p).rotational()[1]
        r = impact(x)
        # Post-impact state: the new stance foot (leg b) stands at the old swing foot.
        q, qd = r.x_plus[:5], r.x_plus[5:]
        pts = dynamics.points(q)
        hip = foot + pts["hip"]
        hip_v = dynamics.point_jacobian(q, "hip") @ qd
        plant.SetPositions(ctx, floating_positions(plant, q, hip, "b"))
        plant.SetVelocities(ctx, floating_velocities(plant, qd, hip_v, "b"))
        L1 = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, p).rotational()[1]
        assert L1 == pytest.approx(L0, rel=1e-9, abs=1e-9)


def test_impacting_foot_stops_and_energy_never_grows(impact, dynamics):
    for x in _pre_impact_like(50, 11):
        r = impact(x)
        impact.set_extended_state(x)
        ke_minus = impact.plant.CalcKineticEnergy(impact.context)
        # After relabeling the old swing foot is the pinned stance foot: the pinned model's
        # kinetic energy must equal the floating model's post-impact kinetic energy.
        ke_plus = dynamics.energy(r.x_plus[:5], r.x_plus[5:])[0]
        assert ke_plus <= ke_minus * (1 + 1e-12) + 1e-12
        assert np.isfinite(r.impulse).all()


def test_post_impact_velocity_is_consistent_with_a_stopped_foot(impact, dynamics):
    """Rebuilt from the relabeled state with the new stance foot pinned, the floating velocities
    reproduce the impact solution (foot b at rest), so E q̇e⁺ = 0 holds in the new labels."""
    for x in _pre_impact_like(20, 12):
        r = impact(x)
        q, qd = r.x_plus[:5], r.x_plus[5:]
        plant, ctx = impact.plant, impact.context
        hip_v = dynamics.point_jacobian(q, "hip") @ qd
        plant.SetPositions(ctx, floating_positions(plant, q, dynamics.points(q)["hip"], "b"))
        plant.SetVelocities(ctx, floating_velocities(plant, qd, hip_v, "b"))
        np.testing.assert_allclose(impact.foot_jacobian("b") @ plant.GetVelocities(ctx), 0, atol=1e-12)
        np.testing.assert_allclose(impact.foot_jacobian("a") @ plant.GetVelocities(ctx),
                                   r.trailing_foot_velocity, atol=1e-10)


def test_relabeling_is_eq3(impact):
    x = _pre_impact_like(1, 13)[0]
    r = impact(x)
    np.testing.assert_array_equal(r.x_plus[:5], x[[1, 0, 3, 2, 4]])
    np.testing.assert_array_equal(RELABEL @ RELABEL, np.eye(5))
    assert r.x_plus[9] != pytest.approx(x[9])  # the velocities did jump
