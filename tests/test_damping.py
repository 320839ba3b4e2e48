"""Tests of the joint-velocity damping task: the least-norm level."""

from __future__ import annotations

import numpy as np

from tests.helpers import finite_difference_jacobian, random_configuration
from wbc import Configuration, Controller, DampingTask, PositionTask, PostureTask


def test_jacobian_is_identity_and_error_zero(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    task = DampingTask(config)
    assert task.dimension == config.nv
    np.testing.assert_array_equal(task.compute_jacobian(config), np.eye(config.nv))
    np.testing.assert_array_equal(task.compute_error(config), np.zeros(config.nv))
    np.testing.assert_array_equal(task.compute_desired_velocity(config), np.zeros(config.nv))
    # zero error everywhere: its finite-difference "Jacobian" is 0, and J = I is the rate of
    # the velocity itself (q_dot = I q_dot), which is what the level minimises
    np.testing.assert_array_equal(finite_difference_jacobian(task, config), 0.0)


def test_last_level_gives_the_least_norm_solution(dual_panda, rng):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    position = PositionTask(config, dual_panda.paddle_frame)
    position.set_target(position.compute_position(config) + np.array([0.02, 0.0, 0.01]))
    controller = Controller(config, [position, DampingTask(config)], limits=[])
    q_dot = controller.compute_velocity(config, 0.002).q_dot
    jacobian = position.compute_jacobian(config)
    least_norm = np.linalg.pinv(jacobian) @ position.compute_desired_velocity(config)
    np.testing.assert_allclose(q_dot, least_norm, atol=1e-9)


def test_unlike_a_posture_it_never_moves_a_joint_on_its_own(dual_panda, rng):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    posture = PostureTask(config)
    posture.set_target(random_configuration(dual_panda, rng))
    damping = DampingTask(config)
    pulled = Controller(config, [posture], limits=[]).compute_velocity(config, 0.002).q_dot
    still = Controller(config, [damping], limits=[]).compute_velocity(config, 0.002).q_dot
    assert np.linalg.norm(pulled) > 0.1
    np.testing.assert_allclose(still, 0.0, atol=1e-12)
