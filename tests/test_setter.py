"""Tests of the setter: the stack as plain data, settings validation, planning and targets."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.act.setter import BallSetter, SetterSettings
from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState
from experiments.setter.physics.scenarios import make_throw


def test_default_stack_is_the_reports_order(dual_panda):
    setter = BallSetter(dual_panda, SetterSettings(), gravity=1.0)
    names = [level.name for level in setter.controller.levels]
    assert names == ["closed_chain", "normal", "position", "posture"]


def test_orderings_and_posture_switch_permute_the_list(dual_panda):
    setter = BallSetter(dual_panda, SetterSettings(ordering="position-first", posture=False), 1.0)
    assert [level.name for level in setter.controller.levels] == [
        "closed_chain",
        "position",
        "normal",
    ]


@pytest.mark.parametrize(
    ("limits", "solver", "bounded"),
    [("panda", "qp", True), ("fr3", "qp", True), ("ideal", "qp", False),
     ("panda", "nullspace", False), ("panda", "nullspace-arm-split", False)],
)  # fmt: skip
def test_the_posture_is_bounded_only_in_the_qp_with_a_frankas_limits(
    dual_panda, limits, solver, bounded
):
    settings = SetterSettings(limits=limits, solver=solver, posture_speed=0.3)
    assert settings.posture_max_speed == (0.3 if bounded else None)
    setter = BallSetter(dual_panda, settings, 9.81)
    assert setter.posture.max_speed == settings.posture_max_speed
    if bounded:  # far from home the posture asks 0.3 rad/s in its fastest joint, not 10/s * error
        q = dual_panda.q_home + 0.4
        setter.measure(q)
        velocity = setter.posture.compute_desired_velocity(setter.config)
        assert np.max(np.abs(velocity)) == pytest.approx(0.3, rel=1e-12)


def test_posture_speed_none_is_the_reports_unbounded_posture(dual_panda):
    setter = BallSetter(dual_panda, SetterSettings(posture_speed=None), 9.81)
    setter.measure(dual_panda.q_home + 0.4)
    velocity = setter.posture.compute_desired_velocity(setter.config)
    np.testing.assert_allclose(velocity, 10.0 * -0.4 * np.ones_like(velocity), atol=1e-12)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("ordering", "normal-last", "normal-first, position-first"),
        ("solver", "magic", "qp, nullspace"),
        ("dt", 0.0, "dt"),
        ("task_gain", -1.0, "task_gain"),
        ("approach_fraction", 1.5, "approach_fraction"),
        ("limits", "infinite", "panda, fr3, ideal"),
        ("posture_speed", 0.0, "posture_speed must be a finite number > 0"),
        ("posture_speed", float("nan"), "posture_speed must be a finite number > 0"),
    ],
)
def test_bad_settings_are_rejected_with_the_valid_values(field, value, message):
    with pytest.raises(ScenarioError, match=message):
        SetterSettings(**{field: value})


def test_plan_of_the_report_throw_is_reachable_and_splines_start(dual_panda):
    setter = BallSetter(dual_panda, SetterSettings(), gravity=1.0)
    throw = make_throw("report")
    record = setter.replan(0.0, BallState(throw.p0, throw.v0))
    assert record is not None and record.reachable
    assert record.reach_position_error < 1e-3
    # halfway through the approach the targets are between start and impact point
    setter.set_targets(0.5 * record.plan.time_to_impact)
    np.testing.assert_allclose(setter.position.target_position, record.plan.point, atol=1e-9)
    np.testing.assert_allclose(setter.normal.target_normal, record.plan.desired_normal, atol=1e-9)


def test_unreachable_throw_is_reported_and_home_is_held(dual_panda):
    setter = BallSetter(dual_panda, SetterSettings(), gravity=1.0)
    # passes 1.2 m beside the robot at paddle height
    ball = BallState(np.array([1.5, 1.8, 1.9]), np.array([-1.0, 0.0, 0.5]))
    record = setter.replan(0.0, ball)
    assert record is not None and not record.reachable
    assert setter.active_plan is None
    setter.set_targets(5.0)
    np.testing.assert_allclose(setter.position.target_position, setter.home_center, atol=1e-9)


def test_command_leaves_q_to_the_world(dual_panda):
    setter = BallSetter(dual_panda, SetterSettings(), gravity=1.0)
    throw = make_throw("report")
    setter.replan(0.0, BallState(throw.p0, throw.v0))
    q_before = np.array(setter.config.q)
    result = setter.command(0.0)
    np.testing.assert_array_equal(setter.config.q, q_before)  # the setter only commands
    assert np.any(result.q_dot)
    setter.measure(q_before + result.q_dot * 0.002)
    np.testing.assert_allclose(setter.config.q, q_before + result.q_dot * 0.002, atol=1e-12)


def test_unknown_feedback_is_refused_with_the_valid_ones():
    with pytest.raises(ScenarioError, match="chain-setpoint, setpoint, measured"):
        SetterSettings(feedback="guess")


@pytest.mark.parametrize(
    ("limits", "model", "published", "envelope"),
    [("panda", "panda", True, False), ("fr3", "fr3", True, True), ("ideal", "panda", False, False)],
)
def test_the_limits_name_the_robot_model_the_box_follows(
    dual_panda, limits, model, published, envelope
):
    settings = SetterSettings(limits=limits)
    assert (settings.robot_model, settings.published_limits) == (model, published)
    setter = BallSetter(dual_panda, settings, 9.81)
    assert (setter.motion_limit.envelope is not None) == envelope
    expected = 10.0 if model == "fr3" else 7.5  # joint 2's acceleration limit
    assert setter.motion_limit.limits.acceleration[1] == expected
    assert (setter.controller.limits == (setter.motion_limit,)) == published


@pytest.mark.parametrize(
    ("ball", "attempted"),
    [
        (BallState(make_throw("report").p0, make_throw("report").v0), True),
        (BallState(np.array([1.5, 1.8, 1.9]), np.array([-1.0, 0.0, 0.5])), False),
    ],
    ids=["report-throw", "out-of-reach"],
)
def test_a_rehearsal_on_a_budget_reaches_the_verdict_of_one_at_once(dual_panda, ball, attempted):
    """With a planning budget shorter than a probe tick the approach is rehearsed over several
    calls of deliberate(): meanwhile the arms follow the first approach (a provisional record);
    the verdict equals the one-call rehearsal's, exactly, and an unreachable plan goes home."""
    at_once = BallSetter(dual_panda, SetterSettings(limits="fr3"), gravity=1.0)
    reference = at_once.replan(0.0, ball)
    setter = BallSetter(dual_panda, SetterSettings(limits="fr3", planning_budget=1e-9), 1.0)
    provisional = setter.replan(0.0, ball)
    assert setter.deliberating and provisional is setter.active_plan
    assert provisional is not None and provisional.reachable
    assert np.isnan(provisional.reach_position_error)
    calls, verdict = 0, None
    while verdict is None:
        calls += 1
        verdict = setter.deliberate(0.002 * calls)
    assert calls > 10 and not setter.deliberating
    assert reference is not None and verdict.t == reference.t == 0.0
    assert (verdict.reachable, verdict.in_time) == (reference.reachable, reference.in_time)
    assert verdict.reach_position_error == reference.reach_position_error
    assert verdict.reach_normal_error == reference.reach_normal_error
    assert (setter.active_plan is verdict) == attempted == (at_once.active_plan is not None)
    if not attempted:  # home, from the time of the verdict
        setter.set_targets(5.0)
        np.testing.assert_allclose(setter.position.target_position, setter.home_center, atol=1e-9)


def test_a_new_plan_drops_a_pending_rehearsal(dual_panda):
    throw = make_throw("report")
    setter = BallSetter(dual_panda, SetterSettings(limits="fr3", planning_budget=1e-9), 1.0)
    setter.replan(0.0, BallState(throw.p0, throw.v0))
    assert setter.deliberating
    setter.replan(0.01, BallState(np.array([1.5, 1.8, 1.9]), np.array([-1.0, 0.0, 0.5])))
    assert setter.deliberating and setter.active_plan is not None
    assert setter.active_plan.t == 0.01


@pytest.mark.parametrize("budget", [0.0, -0.001])
def test_a_planning_budget_is_positive(budget):
    with pytest.raises(ScenarioError, match="planning_budget"):
        SetterSettings(planning_budget=budget)
