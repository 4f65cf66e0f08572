"""The compliant-contact engine (`sim.contact`, ``--engine contact``): it walks, it slips when the
ground is slippery, it agrees with the rigid map when the contact is stiff and the friction ample,
and bad contact keys are refused in one line."""
import numpy as np
import pytest

from fivelink_drake.control.params import CONTROLLERS
from fivelink_drake.engines import ENGINES, make_walker, step_rows
from fivelink_drake.model.spec import ContactParams, ModelFileError, load_model, parse_model, patched
from fivelink_drake.nominal import reference_guess

DEG = 180 / np.pi


def _model(**keys):
    changes = {("table_i." if k == "mu_s" else "contact.") + k: v for k, v in keys.items()}
    return patched(load_model(), changes, "test")


@pytest.fixture(scope="module")
def gait2():
    """Controller 2's level pre-impact state after a few rigid steps (near its fixed point)."""
    return make_walker("fast").walk(reference_guess(CONTROLLERS[2]), 8, 2).records[-1].x_pre


def test_contact_is_an_engine():
    assert "contact" in ENGINES


def test_level_walk_keeps_walking_with_ample_friction(gait2):
    walker = make_walker("contact", model=_model(mu_s=10.0))
    log = walker.walk(gait2, 6, 2)
    assert log.failure is None and len(log.steps) == 6
    lengths = np.array([r.diagnostics.length for r in log.steps])
    assert np.all((lengths > 0.4) & (lengths < 0.65))  # m: controller 2's steps are ~0.52 m
    feet = np.array([r.foot for r in log.records])
    assert np.all(np.diff(feet[:, 0]) > 0.4) and np.allclose(feet[:, 1], 0.0, atol=1e-9)  # level, moving on
    assert max(s for _, s, _ in walker.slides) < 1e-3  # m: the stance foot stays put with mu = 10
    # the roles alternate: the stance foot of step k+1 is where step k's swing foot landed
    assert np.allclose(feet[1:, 0] - feet[:-1, 0], lengths[:-1], atol=0.01)


def test_slippery_ground_fails_as_slip(gait2):
    walker = make_walker("contact", model=_model(mu_s=0.05))
    log = walker.walk(gait2, 5, 2)
    assert log.failure == "slip"
    assert log.records[-1].x_pre is None
    assert walker.slides[-1][1] > walker.contact.slip_distance_m


def test_stiff_high_friction_row_matches_the_rigid_map(gait2):
    """k = 1e7 N/m, mu = 10 (the stiffest documented setting): the next pre-impact state within
    0.5 deg and 5 deg/s of the fast engine's (measured ~0.02 deg, ~0.9 deg/s at h = 2 ms), through
    `engines.step_rows` as `fivelink step --engine contact` runs it."""
    model = _model(mu_s=10.0, stiffness_N_m=1e7)
    X, c, s = np.array([gait2]), np.array([2]), np.array([0.5])
    rc = step_rows("contact", X, c, s, model=model)
    rf = step_rows("fast", X, c, s)
    assert rc.codes[0] == 0 and rf.codes[0] == 0
    e = np.abs(rc.x_next[0] - rf.x_next[0]) * DEG
    assert e[:5].max() < 0.5 and e[5:].max() < 5.0
    assert abs(rc.duration[0] - rf.duration[0]) < 0.02  # s
    assert 0 < rc.impulse_ratio[0] < 2 * rf.impulse_ratio[0]
    assert abs(rc.cost_of_transport[0] / rf.cost_of_transport[0] - 1) < 0.25  # measured ~9% higher


@pytest.mark.parametrize("key, value, words", [
    ("stiffness_N_m", -1.0, "contact.stiffness_N_m must be > 0"),
    ("dissipation_s_m", -0.5, "contact.dissipation_s_m must be >= 0"),
    ("time_step_s", 0.1, "contact.time_step_s"),
    ("mu_k", 0.9, "exceeds table_i.mu_s"),
    ("bounce", 1.0, "unknown key"),
])
def test_bad_contact_keys_are_refused_in_one_line(key, value, words):
    lines = [line for line in load_model().to_toml().splitlines() if not line.startswith(f"{key} =")]
    lines.insert(lines.index("[contact]") + 1, f"{key} = {value}")
    with pytest.raises(ModelFileError) as err:
        parse_model("\n".join(lines), source="bad.toml")
    message = str(err.value)
    assert words in message and "\n" not in message


def test_bad_contact_params_are_refused_in_python():
    with pytest.raises(ValueError, match="stiffness_N_m"):
        ContactParams(stiffness_N_m=-1e6)
    with pytest.raises(ValueError, match="exceeds"):
        make_walker("contact", model=_model(mu_s=0.5), contact=ContactParams(mu_k=0.8))


def test_contact_keys_round_trip_and_keep_the_default_digest():
    spec = load_model()
    assert spec.contact == ContactParams()
    tuned = _model(stiffness_N_m=2e6, mu_k=0.5)
    again = parse_model(tuned.to_toml())
    assert again.contact == tuned.contact and again.contact.kinetic(again.mu_s) == 0.5
    assert tuned.digest() != spec.digest()
    assert patched(spec, {}, spec.name).digest() == spec.digest()


def test_the_controllers_one_call_dynamics_are_the_two_calls(gait2):
    """`SwingDynamics.mass_matrix_and_bias` (the controller's per-sample call, state set once) gives
    exactly D(q) and C q̇ + G of the separate calls."""
    from fivelink_drake.model.dynamics import SwingDynamics
    d = SwingDynamics()
    q, qd = gait2[:5], gait2[5:] + np.array([0.3, -0.2, 0.1, 0.5, -0.4])
    D, H = d.mass_matrix_and_bias(q, qd)
    assert np.array_equal(D, d.mass_matrix(q)) and np.array_equal(H, d.bias(q, qd))
