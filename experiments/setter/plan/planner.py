"""Impact selection (report IV.B) and the desired paddle normal (report IV.D).

The impact is the point of the ball's parabola closest to the paddle's starting centre. The
derivative of the squared distance is a cubic in time, solved exactly; if the closest point is
too low for the arms, the ball is met on its way down through a height threshold instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import (
    ArrayLike,
    BallState,
    as_unit_vector3,
    as_vector3,
    ballistic_state,
    check_positive,
)
from experiments.setter.physics.polynomials import real_roots

#: Critical times at or below this (s) are "now", not a future impact.
FUTURE_EPSILON = 1e-9
#: Below this norm of v_d - v_hat the ball already moves along v_d (normal undefined).
_DEGENERATE_NORM = 1e-9


@dataclass(frozen=True, eq=False)
class ImpactPlan:
    """Where and when the paddle should meet the ball, and how it should face.

    Attributes
    ----------
    time_to_impact : float
        Time from now to the impact (s), > 0.
    point : np.ndarray, shape (3,)
        Ball position at the impact (m, world frame).
    velocity_before : np.ndarray, shape (3,)
        Ball velocity just before the impact (m/s).
    desired_normal : np.ndarray, shape (3,)
        Unit paddle normal that reflects the ball along the desired direction.
    used_height_fallback : bool
        True if the closest point was below the height threshold and the impact is where the
        ball falls through the threshold instead.
    """

    time_to_impact: float
    point: np.ndarray
    velocity_before: np.ndarray
    desired_normal: np.ndarray
    used_height_fallback: bool


def closest_approach_times(
    ball: BallState, paddle_center: ArrayLike, gravity: float
) -> list[float]:
    """Future times (s, > ``FUTURE_EPSILON``) at which d/dt ||p(t) - p_c||^2 = 0, ascending.

    With r0 = p0 - p_c and h = (0, 0, -g/2), half the derivative of the squared distance is
    2|h|^2 t^3 + 3 (v0 . h) t^2 + (|v0|^2 + 2 r0 . h) t + r0 . v0.
    """
    g = check_positive(gravity, "gravity")
    offset = ball.position - as_vector3(paddle_center, "paddle_center")
    velocity = ball.velocity
    cubic = np.array(
        [
            0.5 * g * g,
            -1.5 * g * velocity[2],
            float(velocity @ velocity) - g * offset[2],
            float(offset @ velocity),
        ]
    )
    return [t for t in real_roots(cubic) if t > FUTURE_EPSILON]


def later_height_crossing(ball: BallState, height: float, gravity: float) -> float | None:
    """The later time (s) at which the ball's z equals ``height``; None if never or not > 0."""
    g = check_positive(gravity, "gravity")
    z, vz = float(ball.position[2]), float(ball.velocity[2])
    discriminant = vz * vz + 2.0 * g * (z - float(height))
    if discriminant < 0.0:
        return None
    t = (vz + math.sqrt(discriminant)) / g
    return t if t > FUTURE_EPSILON else None


def desired_paddle_normal(velocity_before: ArrayLike, desired_direction: ArrayLike) -> np.ndarray:
    """Unit normal n_d = (v_d - v_hat) / ||v_d - v_hat|| that reflects v_hat into v_d (report IV.D).

    Parameters
    ----------
    velocity_before : array_like, shape (3,)
        Ball velocity just before the impact (m/s).
    desired_direction : array_like, shape (3,)
        Desired outgoing direction v_d (any non-zero length; it is normalised).

    Returns
    -------
    np.ndarray, shape (3,)
        The bisecting normal; v_d itself if the ball is at rest or already moves along v_d.
    """
    velocity = as_vector3(velocity_before, "velocity_before")
    direction = as_vector3(desired_direction, "desired_direction")
    length = float(np.linalg.norm(direction))
    if length == 0.0:
        raise ScenarioError("desired_direction must be a non-zero vector")
    direction = direction / length
    speed = float(np.linalg.norm(velocity))
    if speed == 0.0:
        return direction
    bisector = direction - velocity / speed
    norm = float(np.linalg.norm(bisector))
    if norm < _DEGENERATE_NORM:
        return direction
    return np.asarray(as_unit_vector3(bisector / norm, "desired normal"))


def plan_impact(
    ball: BallState,
    paddle_center: ArrayLike,
    gravity: float,
    height_threshold: float = 1.5,
    desired_direction: ArrayLike = (0.0, 0.0, 1.0),
) -> ImpactPlan | None:
    """Choose the impact: the closest future point to the paddle, or the fallback height crossing.

    Parameters
    ----------
    ball : BallState
        Ball now.
    paddle_center : array_like, shape (3,)
        Paddle centre now (m).
    gravity : float
        Gravitational acceleration along -z (m/s^2), > 0.
    height_threshold : float
        Lowest usable impact height (m). If the closest point lies below it, the impact is the
        later time at which the ball's z equals the threshold.
    desired_direction : array_like, shape (3,)
        Direction the ball should leave the paddle along (normalised).

    Returns
    -------
    ImpactPlan or None
        None if the distance has no future minimum (the ball only moves away), or if the
        closest point is too low and the ball never falls through the threshold in the future.
    """
    g = check_positive(gravity, "gravity")
    threshold = float(height_threshold)
    if not math.isfinite(threshold):
        raise ScenarioError(f"height_threshold must be finite, got {height_threshold!r}")
    center = as_vector3(paddle_center, "paddle_center")
    candidates = closest_approach_times(ball, center, g)
    if not candidates:
        return None
    distances = [
        float(np.linalg.norm(ballistic_state(ball, t, g).position - center)) for t in candidates
    ]
    impact_time = candidates[int(np.argmin(distances))]
    fallback = False
    if float(ballistic_state(ball, impact_time, g).position[2]) < threshold:
        crossing = later_height_crossing(ball, threshold, g)
        if crossing is None:
            return None
        impact_time, fallback = crossing, True
    impact = ballistic_state(ball, impact_time, g)
    normal = desired_paddle_normal(impact.velocity, desired_direction)
    return ImpactPlan(impact_time, impact.position, impact.velocity, normal, fallback)
