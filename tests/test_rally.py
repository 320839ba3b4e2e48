"""Issue 14: sets to a chosen apex (the plan, the bounce, the splines), the camera and the fit."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState, ballistic_state
from experiments.setter.physics.contact import reflect_velocity
from experiments.setter.plan.set_plan import (
    SetGoal,
    apex_of,
    outgoing_velocity,
    paddle_motion,
    plan_set,
)
from experiments.setter.plan.trajectories import COAST_TIME, PositionSpline
from experiments.setter.sense.belief import BallBelief
from experiments.setter.sense.estimator import BallisticFit
from experiments.setter.sense.sensing import Camera, CameraSettings

G = 9.81


def test_outgoing_velocity_reaches_the_apex_with_zero_vertical_speed(rng):
    for _ in range(20):
        point = rng.uniform(-1, 1, 3) + np.array([0, 0, 1.5])
        apex = point + rng.uniform([-0.3, -0.3, 0.05], [0.3, 0.3, 1.0])
        v_out = outgoing_velocity(point, apex, G)
        climb = v_out[2] / G
        top = ballistic_state(BallState(point, v_out), climb, G)
        np.testing.assert_allclose(top.position, apex, atol=1e-12)
        assert abs(top.velocity[2]) < 1e-12
        np.testing.assert_allclose(apex_of(point, v_out, G), apex, atol=1e-12)


def test_the_paddle_motion_reflects_v_in_into_v_out_exactly(rng):
    """n ~ v_out - v_in and v_p . n = (v_out . n + e v_in . n) / (1 + e) in the contact's law."""
    for e in (0.0, 0.5, 0.8, 1.0):
        for _ in range(20):
            v_in = rng.uniform([-2, -2, -5], [2, 2, -0.5])
            v_out = rng.uniform([-1, -1, 0.5], [1, 1, 5])
            normal, speed = paddle_motion(v_in, v_out, e)
            tangential = np.cross(normal, rng.normal(size=3))  # has no effect on the bounce
            paddle = speed * normal + tangential
            np.testing.assert_allclose(reflect_velocity(v_in, normal, paddle, e), v_out, atol=1e-12)
            assert (v_in - paddle) @ normal < 0  # the ball approaches the paddle's face


def test_plan_set_meets_the_ball_at_the_rally_height_and_aims_at_the_apex():
    ball = BallState([0.1, 0.0, 1.8], [0.0, 0.0, 3.0])  # just after an impact at 1.8 m
    plan = plan_set(ball, [0.1, 0.0, 1.8], G, SetGoal(height=0.6), 0.8, impact_height=1.8)
    assert plan is not None
    assert plan.point[2] == pytest.approx(1.8) and plan.velocity_before[2] < 0
    np.testing.assert_allclose(plan.apex_target, plan.point + np.array([0, 0, 0.6]))
    np.testing.assert_allclose(plan.desired_normal, [0, 0, 1], atol=1e-12)
    bounced = reflect_velocity(plan.velocity_before, plan.desired_normal, plan.paddle_velocity, 0.8)
    np.testing.assert_allclose(apex_of(plan.point, bounced, G), plan.apex_target, atol=1e-12)
    v_up = np.sqrt(2 * G * 0.6)  # the ball comes back down at -3 m/s
    assert plan.paddle_velocity[2] == pytest.approx((v_up + 0.8 * -3.0) / 1.8, rel=1e-9)
    target = plan_set(ball, [0, 0, 1.8], G, SetGoal(target=(0.3, 0.1, 2.5)), 0.8, 1.8)
    assert target is not None
    np.testing.assert_allclose(target.apex_target, [0.3, 0.1, 2.5])


@pytest.mark.parametrize("centring", [0.0, 0.1, 0.5, 1.0])
def test_a_centred_set_falls_back_that_share_nearer_the_centre(rng, centring):
    """The ball leaves for the leaning apex and falls through the impact height again at
    ``point + centring * (centre - point)`` sideways (the parabola is symmetric)."""
    goal = SetGoal(height=0.6, centring=centring)
    for _ in range(10):
        centre = np.r_[rng.uniform(-0.1, 0.1, 2), 1.85]
        point = np.r_[rng.uniform(-0.3, 0.3, 2), rng.uniform(1.7, 1.9)]
        apex = goal.apex_for(point, centre)
        assert apex[2] == pytest.approx(point[2] + 0.6, abs=1e-12)  # the height is the goal's
        v_out = outgoing_velocity(point, apex, G)
        back = ballistic_state(BallState(point, v_out), 2.0 * v_out[2] / G, G).position
        np.testing.assert_allclose(back[2], point[2], atol=1e-12)
        expected = point[:2] + centring * (centre[:2] - point[:2])
        np.testing.assert_allclose(back[:2], expected, atol=1e-12)
        np.testing.assert_allclose(goal.apex_for(point), point + np.array([0, 0, 0.6]), atol=1e-12)


def test_a_target_goal_ignores_the_centre():
    goal = SetGoal(target=(0.3, 0.1, 2.5), centring=1.0)
    np.testing.assert_allclose(
        goal.apex_for(np.array([0, 0, 1.8]), [0.5, 0.5, 1.8]), [0.3, 0.1, 2.5]
    )


@pytest.mark.parametrize("centring", [-0.1, 1.5, float("nan")])
def test_a_centring_outside_0_1_is_refused(centring):
    with pytest.raises(ScenarioError, match="centring must be in"):
        SetGoal(height=0.6, centring=centring)


def test_a_set_goal_needs_exactly_one_of_height_and_target():
    with pytest.raises(ScenarioError):
        SetGoal()
    with pytest.raises(ScenarioError):
        SetGoal(height=0.5, target=(0, 0, 2))
    with pytest.raises(ScenarioError):
        SetGoal(height=-1.0)


def test_a_spline_ends_at_the_impact_moving_and_coasts_on():
    vf = np.array([0.0, 0.1, 0.4])
    spline = PositionSpline([0, 0, 1.8], [0.1, 0, 1.8], 0.7, [0, 0, 0.38], vf, [1.0, 0, -3.0])
    position, velocity = spline.evaluate(0.7 - 1e-12)
    np.testing.assert_allclose(position, [0.1, 0, 1.8], atol=1e-9)
    np.testing.assert_allclose(velocity, vf, atol=1e-9)
    np.testing.assert_allclose(spline.acceleration(1e-5), [1.0, 0, -3.0], atol=1e-3)
    np.testing.assert_allclose(spline.acceleration(0.7 - 1e-5), 0.0, atol=1e-2)
    later, moving = spline.evaluate(0.75)
    np.testing.assert_allclose(later, [0.1, 0, 1.8] + 0.05 * vf)
    np.testing.assert_allclose(moving, vf)
    held, still = spline.evaluate(0.7 + 2 * COAST_TIME)
    np.testing.assert_allclose(held, [0.1, 0, 1.8] + COAST_TIME * vf)
    assert not np.any(still)


def _flight(rng: np.random.Generator) -> BallState:
    return BallState(rng.uniform(-1, 1, 3) + np.array([0, 0, 2]), rng.uniform(-2, 2, 3))


def test_the_fit_is_exact_on_noiseless_pictures(rng):
    for _ in range(10):
        truth = _flight(rng)
        fit = BallisticFit(G, noise=0.0)
        fit.reset(0.3, None)
        assert fit.estimate(0.5) is None
        for t in (0.31, 0.35):
            fit.add(t, ballistic_state(truth, t, G).position)
        estimate = fit.estimate(0.6)
        assert estimate is not None
        expected = ballistic_state(truth, 0.6, G)
        np.testing.assert_allclose(estimate.position, expected.position, atol=1e-10)
        np.testing.assert_allclose(estimate.velocity, expected.velocity, atol=1e-9)
        assert fit.covariance() == (0.0, 0.0)


def test_the_fit_error_shrinks_like_one_over_root_samples(rng):
    """Same span, 16x the pictures: the errors shrink ~4x (and match the fit's own std)."""
    sigma, span = 0.003, 0.3
    errors = {}
    for count in (10, 160):
        position, velocity = [], []
        for _ in range(300):
            truth = _flight(rng)
            fit = BallisticFit(G, sigma)
            fit.reset(0.0, None)
            for t in np.linspace(0.0, span, count):
                fit.add(t, ballistic_state(truth, t, G).position + rng.normal(0, sigma, 3))
            estimate = fit.estimate(span)
            assert estimate is not None
            position.append(estimate.position - ballistic_state(truth, span, G).position)
            velocity.append(estimate.velocity - ballistic_state(truth, span, G).velocity)
        errors[count] = (np.std(position), np.std(velocity))
        assert errors[count][1] == pytest.approx(fit.velocity_std(span), rel=0.15)
        assert errors[count][0] == pytest.approx(fit.position_std(span), rel=0.15)
    for kind in (0, 1):
        assert errors[10][kind] / errors[160][kind] == pytest.approx(4.0, rel=0.2)


def test_the_camera_samples_at_its_rate_delivers_late_and_is_seeded():
    settings = CameraSettings(noise=0.01, rate=100.0, latency=0.01)
    cameras = [Camera(settings, seed=7), Camera(settings, seed=7)]
    delivered: list[list] = [[], []]
    for k in range(101):  # 0.2 s at 2 ms
        t = k * 0.002
        for camera, out in zip(cameras, delivered, strict=True):
            camera.capture(t, np.zeros(3))
            for m in camera.deliver(t):
                assert t >= m.t + 0.01 - 1e-9
                out.append(m)
    assert [m.t for m in delivered[0]] == pytest.approx([0.01 * i for i in range(20)])
    np.testing.assert_array_equal(
        [m.position for m in delivered[0]], [m.position for m in delivered[1]]
    )
    assert 0.005 < np.std([m.position for m in delivered[0]]) < 0.02


#: A paddle pose far below the ball: the belief finds no impact of its own.
FAR_PADDLE = (np.array([0.0, 0.0, -5.0]), np.array([0.0, 0.0, 1.0]))


def test_the_belief_restarts_at_an_impact_from_the_reflected_estimate():
    truth = BallState([0, 0, 2.2], [0, 0, -1.0])
    belief = BallBelief(G, CameraSettings(0.0, 100.0, 0.01))
    t = 0.0
    for k in range(60):
        t = k * 0.002
        belief.sense(t, ballistic_state(truth, t, G), FAR_PADDLE, 0.8)
    before = belief.estimate(t)
    assert before is not None
    np.testing.assert_allclose(before.velocity, ballistic_state(truth, t, G).velocity, atol=1e-9)
    belief.on_impact(t, np.array([0, 0, 1.0]), np.array([0, 0, 0.5]), 0.8)
    after = belief.estimate(t)
    assert after is not None
    expected = reflect_velocity(before.velocity, [0, 0, 1], [0, 0, 0.5], 0.8)
    np.testing.assert_allclose(after.velocity, expected, atol=1e-9)
    exact = BallBelief(G)
    exact.sense(0.0, truth, FAR_PADDLE, 0.8)
    np.testing.assert_allclose(
        exact.estimate(0.1).position, ballistic_state(truth, 0.1, G).position
    )


def test_the_setters_sets_lean_towards_its_home_paddle_centre(dual_panda):
    from experiments.setter.act.set_setter import SetSetter
    from experiments.setter.act.setter import SetterSettings

    setter = SetSetter(dual_panda, SetterSettings(), G, SetGoal(height=0.6, centring=0.2), 0.8)
    home = setter.home_center
    ball = BallState(home + np.array([0.1, -0.05, 0.0]), [0.0, 0.0, 3.0])  # leaving 11 cm from home
    plan = setter.plan_for(ball, float(home[2]))
    assert plan is not None
    np.testing.assert_allclose(plan.apex_target[:2], plan.point[:2] + 0.1 * (home - plan.point)[:2])
    assert plan.velocity_after[:2] @ (home - plan.point)[:2] > 0  # sent back towards home


@pytest.mark.parametrize("step", [0.05, 0.02])
def test_the_rally_height_comes_down_from_a_high_first_impact_a_step_per_set(
    dual_panda, monkeypatch, step
):
    # the first impact 13 cm above home: the next impacts come down by at most `step` each
    # (an FR3 pair left 9 cm short of a 13 cm drop at once), then stay at the home height
    from experiments.setter.act.set_setter import SetSetter
    from experiments.setter.act.setter import SetterSettings
    from experiments.setter.sense.impact_finder import FoundImpact

    setter = SetSetter(dual_panda, SetterSettings(), G, SetGoal(height=0.6, height_step=step), 0.8)
    home = float(setter.home_center[2])
    heights, paddle = [], home + 0.13
    for k in range(12):
        monkeypatch.setattr(setter, "paddle_center", lambda z=paddle: np.array([0.0, 0.0, z]))
        setter.on_impact(FoundImpact(0.7 * k, np.zeros(3), np.array([0.0, 0.0, 1.0]), np.zeros(3)))
        heights.append(setter.impact_height)
        paddle = setter.impact_height  # the next impact is met where it was planned
    assert setter.rally_height == pytest.approx(home)
    drops = -np.diff([home + 0.13, *heights])
    assert np.all(drops <= step + 1e-12) and np.all(drops >= -1e-12), drops
    assert heights[-1] == pytest.approx(home) and heights[0] == pytest.approx(home + 0.13 - step)


def test_a_set_goal_refuses_a_height_step_that_is_not_a_length():
    for bad in (0.0, -0.01, float("nan"), float("inf")):
        with pytest.raises(ScenarioError, match="height step"):
            SetGoal(height=0.6, height_step=bad)
