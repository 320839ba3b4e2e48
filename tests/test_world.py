"""The kinematic world: q follows the command exactly, the ball flies and bounces off the paddle."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from experiments.setter.physics.ball import BallState, BallWorld, ballistic_state, step_ball
from experiments.setter.physics.contact import reflect_velocity
from experiments.setter.physics.world import KinematicWorld, World, WorldStep

DT = 0.002


def paddle(robot, q):
    """Paddle centre and normal (the frame's x axis) at ``q``, from Pinocchio directly."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    placement = data.oMf[robot.model.getFrameId(robot.paddle_frame)]
    return placement.translation.copy(), placement.rotation[:, 0].copy()


def test_kinematic_world_is_a_world(dual_panda):
    world: World = KinematicWorld(dual_panda, BallWorld(), DT)
    assert world.dt == DT


def test_q_integrates_the_command_exactly_and_a_far_ball_flies(dual_panda, rng):
    ball_world = BallWorld(gravity=9.81)
    world = KinematicWorld(dual_panda, ball_world, DT)
    ball = BallState(np.array([2.0, 2.0, 3.0]), np.array([0.1, 0.0, 0.0]))
    world.reset(dual_panda.q_home, ball)
    q_dot = rng.normal(0.0, 0.3, dual_panda.model.nv)
    step = world.step(0.0, q_dot)
    expected = pin.integrate(dual_panda.model, dual_panda.q_home, q_dot * DT)
    np.testing.assert_array_equal(world.joint_positions(), expected)
    assert step == WorldStep() and not step.signals
    flown = step_ball(ball, DT, ball_world)
    np.testing.assert_array_equal(world.ball().position, flown.position)
    np.testing.assert_array_equal(world.ball().velocity, flown.velocity)


@pytest.mark.parametrize("paddle_speed", [0.0, 0.5], ids=["paddle-at-rest", "paddle-rising"])
def test_a_falling_ball_bounces_off_the_moving_paddle(dual_panda, paddle_speed):
    ball_world = BallWorld(gravity=9.81, restitution=0.8)
    world = KinematicWorld(dual_panda, ball_world, DT)
    q = dual_panda.q_home
    center, normal = paddle(dual_panda, q)
    ball = BallState(center + 0.002 * normal, -1.0 * normal)  # 2 mm in front, falling onto it
    world.reset(q, ball)
    # a joint velocity moving the paddle centre along its normal (least squares, 6D task)
    data = dual_panda.model.createData()
    frame = dual_panda.model.getFrameId(dual_panda.paddle_frame)
    jacobian = pin.computeFrameJacobian(
        dual_panda.model, data, q, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )
    twist = np.concatenate([paddle_speed * normal, np.zeros(3)])
    q_dot = np.linalg.lstsq(jacobian, twist, rcond=None)[0]
    step = world.step(1.0, q_dot)
    assert len(step.impacts) == 1
    impact = step.impacts[0]
    assert 1.0 <= impact.t <= 1.0 + DT
    center_after, _ = paddle(dual_panda, world.joint_positions())
    np.testing.assert_allclose(impact.paddle_velocity, (center_after - center) / DT, atol=1e-12)
    before = ballistic_state(ball, impact.t - 1.0, 9.81)
    np.testing.assert_allclose(impact.velocity_before, before.velocity, atol=1e-12)
    np.testing.assert_allclose(impact.point, before.position, atol=1e-12)
    expected = reflect_velocity(before.velocity, impact.normal, impact.paddle_velocity, 0.8)
    np.testing.assert_allclose(impact.velocity_after, expected, atol=1e-12)
    # the normal component relative to the paddle is reversed and scaled by the restitution
    relative_before = (impact.velocity_before - impact.paddle_velocity) @ impact.normal
    relative_after = (impact.velocity_after - impact.paddle_velocity) @ impact.normal
    assert relative_after == pytest.approx(-0.8 * relative_before, rel=1e-9)
    flown = ballistic_state(
        BallState(impact.point, impact.velocity_after), 1.0 + DT - impact.t, 9.81
    )
    np.testing.assert_allclose(world.ball().position, flown.position, atol=1e-12)
    assert impact.offset < 1e-3
