"""Model files on the Drake diagram (`Walker(model=...)`) and the fast walker, against each other.

A variant model (the tip's COM measured from the foot instead of the knee) must change both
engines' step the same way; the plants must carry its Table I (gravity included); a failure set
must make both engines name the same failures; the literal model must be today's walker.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fivelink_drake import engines
from fivelink_drake.fast.failures import failure_codes
from fivelink_drake.fast.stepmap import FastStepMap
from fivelink_drake.fast.walker import FastWalker
from fivelink_drake.model.spec import load_model
from fivelink_drake.model.urdf import make_floating_plant, make_pinned_plant, parameters_from_plant
from fivelink_drake.nominal import nominal_state
from fivelink_drake.sim.walker import Walker, WalkerOptions, options_for_model


def with_failures(spec, **changes):
    return dataclasses.replace(spec, failures=dataclasses.replace(spec.failures, **changes))


@pytest.fixture(scope="module")
def literal():
    return load_model()


@pytest.fixture(scope="module")
def variant(literal):
    return dataclasses.replace(literal, com_from={**literal.com_from, "tip": "foot"}, name="tip-from-foot")


@pytest.fixture(scope="module")
def literal_map():
    return FastStepMap()


@pytest.fixture(scope="module")
def x_literal(literal_map):
    return nominal_state(1, literal_map.step, literal_map.controllers)


@pytest.fixture(scope="module")
def default_walker():
    return Walker()


def test_variant_step_agrees_across_engines_and_differs_from_literal(variant, literal_map):
    assert variant.parameters().p_tip != pytest.approx(load_model().parameters().p_tip)  # 0.16 vs 0.24 m
    fast = FastStepMap(model=variant)
    x = nominal_state(1, fast.step, fast.controllers)
    ref = fast.step(x, 1, 0.0)
    rec = Walker(model=variant).step(x, 1, 0.0)
    assert ref.failure is None and rec.failure is None
    d = np.abs(rec.x_pre - ref.x_pre)
    assert d.max() < 1e-4, d  # rad and rad/s (measured 3e-5)
    lit = literal_map.step(x, 1, 0.0)  # the literal model from the same state: 2.5e-2 rad/s away
    assert lit.failure is not None or np.abs(lit.x_pre - ref.x_pre).max() > 100 * 1e-4
    walked = FastWalker(model=variant).walk(x, 2, 1)
    assert walked.failure is None and np.array_equal(walked.records[0].x_pre, ref.x_pre)


def test_plants_carry_the_models_table_i_and_gravity(variant):
    low_g = variant.with_value("g", 9.0)
    for spec in (variant, low_g):
        read = parameters_from_plant(make_floating_plant(model=spec)).as_array()
        np.testing.assert_allclose(read, spec.parameters().as_array(), rtol=0, atol=1e-12)
    assert parameters_from_plant(make_floating_plant(model=low_g)).g == pytest.approx(9.0, abs=1e-12)
    pinned = make_pinned_plant(model=low_g)
    assert np.allclose(pinned.gravity_field().gravity_vector(), [0, 0, -9.0], atol=1e-12)
    w = Walker(model=low_g)  # the diagram's plants are the model's
    assert w.dynamics.g == pytest.approx(9.0, abs=1e-12)
    np.testing.assert_allclose(parameters_from_plant(w.impact.plant).as_array(), low_g.parameters().as_array(),
                               rtol=0, atol=1e-12)
    assert w.controller.dynamics.g == pytest.approx(9.0, abs=1e-12)


def test_friction_failure_is_slip_on_both_engines(literal, x_literal, default_walker):
    ok = default_walker.step(x_literal, 1, 0.0)
    assert ok.failure is None and ok.diagnostics.max_friction_ratio > 0.7  # the literal gait needs ~2.8
    friction = with_failures(literal, friction=True)
    w = Walker(model=friction)
    assert w.options.friction_limit == literal.mu_s and w.options.impact_limit == float("inf")
    assert w.step(x_literal, 1, 0.0).failure == "slip"
    assert FastWalker(model=friction).step(x_literal, 1, 0.0).failure == "slip"
    assert FastWalker(model=friction).walk(x_literal, 3, 1).failure == "slip"
    slip = failure_codes()["slip"]
    for engine in ("drake", "fast"):  # the rigid engines check the failure set; the contact engine feels friction
        assert engines.step_rows(engine, x_literal[None], [1], [0.0], model=friction).codes.tolist() == [slip]
        assert engines.make_walker(engine, model=friction).step(x_literal, 1, 0.0).failure == "slip"


def test_literal_model_is_the_default_walker_bit_for_bit(literal, x_literal):
    # fresh walkers both: a walker's error-controlled integrator keeps its step size from one
    # step to the next, so a used walker differs from a new one by ~1e-6 rad
    a = Walker().step(x_literal, 2, 1.0)
    b = Walker(model=literal).step(x_literal, 2, 1.0)
    assert a.failure is None and b.failure is None
    assert np.array_equal(a.x_pre, b.x_pre) and a.t_end == b.t_end
    assert dataclasses.asdict(a.diagnostics).keys() == dataclasses.asdict(b.diagnostics).keys()
    for field in dataclasses.fields(a.diagnostics):
        assert np.array_equal(getattr(a.diagnostics, field.name), getattr(b.diagnostics, field.name)), field.name


@pytest.mark.parametrize("changes, name", [
    ({"scuff": True, "scuff_tolerance_m": 0.0}, "scuff"),        # controller 1 scuffs ~2 cm before arming
    ({"timeout_s": 0.5}, "timeout"),                               # the nominal step takes ~0.84 s
    ({"impact_friction": True}, "impact_slip"),                    # with mu_s = 0.5: the impulse needs ~0.6
])
def test_failure_set_names_agree(literal, x_literal, changes, name):
    spec = with_failures(literal, **changes)
    if name == "impact_slip":
        spec = spec.with_value("mu_s", 0.5)
    assert Walker(model=spec).step(x_literal, 1, 0.0).failure == name
    assert FastWalker(model=spec).step(x_literal, 1, 0.0).failure == name
    assert FastWalker(model=spec).walk(x_literal, 2, 1).failure == name


def test_failure_set_tolerances_pass(literal, x_literal):
    spec = with_failures(literal, scuff=True, scuff_tolerance_m=0.05, timeout_s=2.0, impact_friction=True)
    assert Walker(model=spec).step(x_literal, 1, 0.0).failure is None
    assert FastWalker(model=spec).step(x_literal, 1, 0.0).failure is None


def test_explicit_options_win_over_the_model(literal):
    spec = with_failures(literal, friction=True, liftoff=True, timeout_s=2.5)
    merged = options_for_model(WalkerOptions(friction_limit=1.5, accuracy=1e-3), spec)
    assert (merged.friction_limit, merged.check_liftoff, merged.max_step_time, merged.accuracy) == (1.5, True, 2.5, 1e-3)
    assert options_for_model(None, literal) == WalkerOptions()
    assert FastWalker(model=spec, check_liftoff=False).check_liftoff is False
    assert FastWalker(model=spec).check_liftoff is True
    with pytest.raises(ValueError, match="not supported by the fast engine"):
        FastWalker(options=WalkerOptions(scuff_tolerance=0.01))
    with pytest.raises(ValueError, match="scuff_tolerance"):
        WalkerOptions(scuff_tolerance=-1.0)


def test_the_failure_rules_live_below_analysis():
    from fivelink_drake import records
    from fivelink_drake.analysis import executors
    from fivelink_drake.fast import failures, kernels
    assert executors.failure_names() == failures.failure_names() == list(records.FAILURE_NAMES)
    assert failures.failure_names()[-3:] == ["slip", "impact_slip", "scuff"]
    assert records.FAILURE_NAMES[:len(kernels.FAILURE_NAMES)] == kernels.FAILURE_NAMES  # the map's own first
