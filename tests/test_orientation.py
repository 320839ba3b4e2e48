"""Tests of the world-frame orientation task."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tests.helpers import (
    assert_desired_velocity_consistent,
    finite_difference_jacobian,
    random_configuration,
)
from wbc import Configuration, FrameTask, InvalidArgumentError, OrientationTask


def test_jacobian_matches_finite_differences(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = OrientationTask(config, dual_panda.paddle_frame)
    for _ in range(5):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(pin.SE3.Random().rotation)
        numeric = finite_difference_jacobian(task, config)
        np.testing.assert_allclose(task.compute_jacobian(config), numeric, atol=1e-5)


def test_equals_the_rotation_rows_of_the_frame_task(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    target = pin.SE3.Random()
    velocity = rng.normal(size=6)
    frame = FrameTask(config, dual_panda.paddle_frame)
    frame.set_target(target, velocity)
    task = OrientationTask(config, dual_panda.paddle_frame)
    task.set_target(target, velocity[3:])  # an SE3 gives its rotation
    np.testing.assert_allclose(task.compute_error(config), frame.compute_error(config)[3:])
    np.testing.assert_allclose(task.compute_jacobian(config), frame.compute_jacobian(config)[3:])
    np.testing.assert_allclose(
        task.compute_feedforward(config), frame.compute_feedforward(config)[3:]
    )


def test_desired_velocity_consistent_and_never_stale(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = OrientationTask(config, dual_panda.paddle_frame, gain=3.0)
    for _ in range(5):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(pin.SE3.Random().rotation, rng.normal(size=3))
        assert_desired_velocity_consistent(task, config)


def test_rejects_a_matrix_that_is_not_a_rotation(dual_panda):
    task = OrientationTask(Configuration(dual_panda.model), dual_panda.paddle_frame)
    with pytest.raises(InvalidArgumentError, match=r"shape \(3, 3\), got shape \(2, 2\)"):
        task.set_target(np.eye(2))
    with pytest.raises(InvalidArgumentError, match="det R"):
        task.set_target(-np.eye(3))
    with pytest.raises(InvalidArgumentError, match="finite"):
        task.set_target(np.full((3, 3), np.nan))
    with pytest.raises(InvalidArgumentError, match=r"\(3,\)"):
        task.set_target(np.eye(3), angular_velocity=[1.0])
