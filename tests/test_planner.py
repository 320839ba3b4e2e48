"""Tests for experiments.setter.plan.planner: closest-approach impact, height fallback, normal."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState, ballistic_state
from experiments.setter.physics.contact import reflect_velocity
from experiments.setter.plan.planner import (
    closest_approach_times,
    desired_paddle_normal,
    plan_impact,
)

NO_FALLBACK = -1e9  # a height threshold no impact falls below


def sampled_distances(ball: BallState, center: np.ndarray, gravity: float, times: np.ndarray):
    positions = (
        ball.position
        + np.outer(times, ball.velocity)
        - 0.5 * gravity * np.outer(times**2, [0.0, 0.0, 1.0])
    )
    return np.linalg.norm(positions - center, axis=1)


@pytest.mark.parametrize("gravity", [1.0, 9.81])
def test_impact_matches_brute_force_minimum_over_random_throws(gravity: float) -> None:
    rng = np.random.default_rng(11)
    times = np.linspace(0.0, 12.0, 240_001)  # 5e-5 s spacing
    checked = 0
    for _ in range(60):
        ball = BallState(
            rng.uniform([1.0, -0.5, 1.2], [2.0, 0.5, 1.8]),
            rng.uniform([-1.5, -0.5, 0.0], [-0.3, 0.5, 1.5]) * np.sqrt(gravity),
        )
        center = rng.uniform([-0.3, -0.3, 1.3], [0.3, 0.3, 1.8])
        distances = sampled_distances(ball, center, gravity, times)
        index = int(np.argmin(distances))
        if index == 0 or index == times.size - 1:
            continue  # the infimum is now (or past the grid): no interior minimum to compare
        fine = np.linspace(times[index - 1], times[index + 1], 20_001)  # 5e-9 s spacing
        fine_distances = sampled_distances(ball, center, gravity, fine)
        best = int(np.argmin(fine_distances))
        plan = plan_impact(ball, center, gravity, height_threshold=NO_FALLBACK)
        assert plan is not None
        assert not plan.used_height_fallback
        plan_distance = float(np.linalg.norm(plan.point - center))
        assert plan_distance <= fine_distances[best] + 1e-12
        assert plan_distance == pytest.approx(fine_distances[best], abs=1e-10)
        assert plan.time_to_impact == pytest.approx(fine[best], abs=1e-6)
        expected = ballistic_state(ball, plan.time_to_impact, gravity)
        np.testing.assert_allclose(plan.point, expected.position, atol=1e-12)
        np.testing.assert_allclose(plan.velocity_before, expected.velocity, atol=1e-12)
        checked += 1
    assert checked >= 40


def test_global_minimum_is_chosen_among_several_critical_points() -> None:
    # Thrown up past the paddle: the distance has a minimum, a maximum and a second minimum.
    ball = BallState([0.3, 0.0, 1.0], [0.0, 0.0, 2.0])
    center = np.array([0.0, 0.0, 2.0])
    critical = closest_approach_times(ball, center, 1.0)
    assert len(critical) == 3
    plan = plan_impact(ball, center, 1.0, height_threshold=NO_FALLBACK)
    assert plan is not None
    times = np.linspace(0.0, 6.0, 600_001)
    distances = sampled_distances(ball, center, 1.0, times)
    assert plan.time_to_impact == pytest.approx(times[np.argmin(distances)], abs=1e-4)


def test_height_fallback_uses_the_later_threshold_crossing() -> None:
    # The near-singular throw of the facts: its closest point to the paddle is below 1.5 m.
    ball = BallState([1.5, 0.0, 1.5], [-0.55, 0.0, 0.85])
    center = np.array([0.0, 0.0, 1.5])
    closest = plan_impact(ball, center, 1.0, height_threshold=NO_FALLBACK)
    assert closest is not None and closest.point[2] < 1.5
    plan = plan_impact(ball, center, 1.0, height_threshold=1.5)
    assert plan is not None and plan.used_height_fallback
    assert plan.time_to_impact == pytest.approx(2 * 0.85 / 1.0)  # z back to 1.5 at 2 vz / g
    assert plan.point[2] == pytest.approx(1.5, abs=1e-12)
    assert plan.velocity_before[2] < 0.0


def test_no_fallback_when_the_closest_point_is_high_enough() -> None:
    ball = BallState([1.5, 0.0, 1.5], [-1.0, 0.0, 0.85])
    plan = plan_impact(ball, [0.0, 0.0, 1.5], 1.0, height_threshold=1.5)
    assert plan is not None and not plan.used_height_fallback
    assert plan.point[2] >= 1.5


def test_none_when_the_ball_only_moves_away() -> None:
    ball = BallState([1.0, 0.0, 1.5], [2.0, 0.0, 0.0])
    assert closest_approach_times(ball, [0.0, 0.0, 3.0], 1.0) == []
    assert plan_impact(ball, [0.0, 0.0, 3.0], 1.0) is None


def test_none_when_too_low_and_never_reaches_the_threshold() -> None:
    ball = BallState([1.0, 0.0, 1.0], [-1.0, 0.0, 0.2])  # apex at 1.02 m
    assert plan_impact(ball, [0.0, 0.0, 1.2], 1.0, height_threshold=NO_FALLBACK) is not None
    assert plan_impact(ball, [0.0, 0.0, 1.2], 1.0, height_threshold=1.5) is None


def test_desired_normal_reflects_the_ball_along_the_desired_direction() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        velocity = rng.normal(size=3)
        direction = rng.normal(size=3)
        normal = desired_paddle_normal(velocity, direction)
        assert np.linalg.norm(normal) == pytest.approx(1.0)
        outgoing = reflect_velocity(velocity, normal)
        np.testing.assert_allclose(
            outgoing / np.linalg.norm(outgoing), direction / np.linalg.norm(direction), atol=1e-9
        )
        assert velocity @ normal <= 1e-12  # the ball approaches the face from the front


def test_plan_normal_sends_the_ball_straight_up() -> None:
    plan = plan_impact(BallState([1.5, 0.0, 1.5], [-1.0, 0.0, 0.85]), [0.0, 0.0, 1.5], 1.0)
    assert plan is not None
    outgoing = reflect_velocity(plan.velocity_before, plan.desired_normal)
    np.testing.assert_allclose(outgoing[:2], [0.0, 0.0], atol=1e-12)
    assert outgoing[2] > 0.0


def test_degenerate_normal_returns_the_desired_direction() -> None:
    np.testing.assert_allclose(desired_paddle_normal([0.0, 0.0, 3.0], [0.0, 0.0, 2.0]), [0, 0, 1])
    np.testing.assert_allclose(desired_paddle_normal([0.0, 0.0, 0.0], [0.0, 1.0, 0.0]), [0, 1, 0])
    with pytest.raises(ScenarioError, match="non-zero"):
        desired_paddle_normal([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])


def test_rejects_invalid_inputs() -> None:
    ball = BallState([1.5, 0.0, 1.5], [-1.0, 0.0, 0.85])
    with pytest.raises(ScenarioError, match="gravity"):
        plan_impact(ball, [0.0, 0.0, 1.5], 0.0)
    with pytest.raises(ScenarioError, match="height_threshold"):
        plan_impact(ball, [0.0, 0.0, 1.5], 1.0, height_threshold=float("nan"))
    with pytest.raises(ScenarioError, match="shape"):
        plan_impact(ball, [0.0, 1.5], 1.0)
