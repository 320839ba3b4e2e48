"""A camera belief finds the impacts from its frames and the setter's paddle alone: each bounce
of a ball on a static paddle within a millisecond of the world's, through 20 ms latency and 5%
dropped frames; one just past the rim of the paddle it knows, late; the restitution from those
bounces; a bounce on something else restarts the fit; exact sensing finds nothing itself."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.physics.ball import BallState, BallWorld
from experiments.setter.physics.world import Impact, fly_ball
from experiments.setter.sense.belief import MAX_UNEXPLAINED, BallBelief
from experiments.setter.sense.sensing import CameraSettings

G = 9.81
DT = 0.002
PADDLE = (np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0]))
#: The mismatch condition's camera (issue 38): 3 mm, 100 Hz, 20 ms late, 5% dropped.
CAMERA = CameraSettings(0.003, 100.0, 0.02, 0.05)


def _bounce(belief: BallBelief, ball: BallState, e: float, duration: float, radius: float = 0.15):
    """The ball bounces on the static paddle (of ``radius`` m in the world) at restitution
    ``e`` for ``duration`` s; the belief senses each tick. The world's impacts and the found."""
    world = BallWorld(G, e, table_center=(5.0, 5.0, -5.0), floor_height=-20.0)  # far away
    impacts: list[Impact] = []
    found = []
    belief.sense(0.0, ball, PADDLE, 0.8)
    for k in range(round(duration / DT)):
        ball, impact = fly_ball(ball, k * DT, DT, world, PADDLE, PADDLE, radius)
        impacts += [] if impact is None else [impact]
        found += belief.sense((k + 1) * DT, ball, PADDLE, 0.8).impacts
    return impacts, found


@pytest.mark.parametrize("seed", [0, 1, 2], ids=lambda s: f"seed{s}")
def test_every_bounce_is_found_within_a_millisecond_of_the_world_s(seed):
    belief = BallBelief(G, CAMERA, seed, restitution=0.8)
    impacts, found = _bounce(belief, BallState([0.02, -0.03, 1.6], [0.0, 0.0, 0.0]), 0.9, 3.0)
    assert len(impacts) >= 5
    assert len(found) == len(impacts)
    for world, seen in zip(impacts, found, strict=True):
        assert seen.t == pytest.approx(world.t, abs=1e-3), f"impact at {world.t:.4f} s"
        np.testing.assert_allclose(seen.normal, world.normal, atol=1e-12)
        np.testing.assert_allclose(seen.paddle_velocity, 0.0, atol=1e-12)
    # the restitution from the bounces seen, each learnt when the flight after it ended
    assert len(belief.estimator.history) >= len(impacts) - 2
    assert belief.restitution == pytest.approx(0.9, abs=0.02)


def test_a_bounce_just_past_the_rim_the_setter_knows_is_found_late():
    belief = BallBelief(G, CAMERA, 3, restitution=0.8, paddle_radius=0.15)
    ball = BallState([0.155, 0.0, 1.5], [0.0, 0.0, 0.0])  # the world's paddle is 2 cm wider
    impacts, found = _bounce(belief, ball, 0.9, 0.8, radius=0.17)
    assert len(impacts) == 1 and len(found) == 1 and found[0].late
    assert found[0].t == pytest.approx(impacts[0].t, abs=2e-3)
    assert belief.fit.t_ref == found[0].t  # the flight after it restarted there
    after = belief.estimate(0.8)
    assert after is not None and after.velocity[2] == pytest.approx(
        impacts[0].velocity_after[2] - G * (0.8 - impacts[0].t), abs=0.1
    )


def test_a_bounce_on_something_else_restarts_the_fit_from_the_frames():
    belief = BallBelief(G, CameraSettings(0.003, 100.0, 0.01), 4, restitution=0.8)
    ball = BallState([1.0, 0.0, 1.5], [0.0, 0.0, 1.0])  # far from the paddle
    belief.sense(0.0, ball, PADDLE, 0.8)
    for k in range(300):
        t = k * DT
        if k == 150:  # a wall: the ball's sideways velocity flips
            ball = BallState(ball.position, ball.velocity * [-1.0, 1.0, 1.0] + [-2.0, 0, 0])
        ball = BallState(
            ball.position + ball.velocity * DT + np.array([0, 0, -0.5 * G * DT * DT]),
            ball.velocity + np.array([0, 0, -G * DT]),
        )
        assert not belief.sense(t + DT, ball, PADDLE, 0.8).impacts
    assert 0.3 < belief.fit.t_ref <= 0.3 + MAX_UNEXPLAINED * 0.01 + 0.01
    estimate = belief.estimate(0.6)
    assert estimate is not None and estimate.velocity[0] == pytest.approx(-2.0, abs=0.2)


def test_exact_sensing_finds_no_impact_itself():
    belief = BallBelief(G)
    impacts, found = _bounce(belief, BallState([0.0, 0.0, 1.6], [0.0, 0.0, 0.0]), 0.9, 1.0)
    assert impacts and not found and belief.exact
