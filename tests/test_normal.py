"""Tests of the normal-alignment task."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import (
    assert_desired_velocity_consistent,
    finite_difference_jacobian,
    random_configuration,
)
from wbc import Configuration, InvalidArgumentError, NormalTask


def test_jacobian_matches_finite_differences_at_target(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = NormalTask(config, dual_panda.paddle_frame)
    for _ in range(5):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(task.compute_normal(config))
        numeric = finite_difference_jacobian(task, config)
        np.testing.assert_allclose(task.compute_jacobian(config), numeric, atol=1e-5)


def test_jacobian_rows_are_rates_of_the_normal(dual_panda, rng):
    """A joint velocity moves the normal as w x n, with w's two rows given by J."""
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    task = NormalTask(config, dual_panda.paddle_frame)
    rotation = config.get_transform_frame_to_world(dual_panda.paddle_frame).rotation
    velocity = rng.normal(size=14)
    omega_world = config.get_frame_jacobian(dual_panda.paddle_frame)[3:] @ velocity
    expected = (rotation.T @ omega_world)[1:]  # local y and z components for the x-axis normal
    np.testing.assert_allclose(task.compute_jacobian(config) @ velocity, expected, atol=1e-12)


def test_error_vanishes_when_aligned_and_points_towards_target(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    task = NormalTask(config, dual_panda.paddle_frame)
    np.testing.assert_allclose(task.compute_error(config), 0.0, atol=1e-12)
    normal = task.compute_normal(config)
    tilted = normal + np.array([0.1, 0.0, 0.0])
    task.set_target(tilted)
    rotation = config.get_transform_frame_to_world(dual_panda.paddle_frame).rotation
    omega = rotation @ np.concatenate([[0.0], task.compute_error(config)])
    # rotating by the error moves the normal towards the target
    assert np.dot(np.cross(omega, normal), tilted) > 0.0


def test_feedforward_is_projected_angular_velocity(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    task = NormalTask(config, dual_panda.paddle_frame)
    omega = np.array([0.3, -0.2, 0.5])
    task.set_target(task.compute_normal(config), omega)
    rotation = config.get_transform_frame_to_world(dual_panda.paddle_frame).rotation
    np.testing.assert_allclose(task.compute_feedforward(config), (rotation.T @ omega)[1:])


def test_rejects_zero_normal(dual_panda):
    config = Configuration(dual_panda.model)
    task = NormalTask(config, dual_panda.paddle_frame)
    with pytest.raises(InvalidArgumentError):
        task.set_target(np.zeros(3))
    with pytest.raises(InvalidArgumentError):
        NormalTask(config, dual_panda.paddle_frame, axis=(0.0, 0.0, 0.0))


def test_desired_velocity_is_feedforward_plus_gain_error_and_never_stale(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = NormalTask(config, dual_panda.paddle_frame, gain=7.0)
    for _ in range(10):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(rng.normal(size=3), angular_velocity=rng.normal(size=3))
        assert_desired_velocity_consistent(task, config)
