"""Tests of the frame-position task."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import (
    assert_desired_velocity_consistent,
    finite_difference_jacobian,
    random_configuration,
)
from wbc import Configuration, InvalidArgumentError, PositionTask


def test_jacobian_matches_finite_differences(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = PositionTask(config, dual_panda.paddle_frame)
    for _ in range(5):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(rng.normal(size=3))
        numeric = finite_difference_jacobian(task, config)
        np.testing.assert_allclose(task.compute_jacobian(config), numeric, atol=1e-5)


def test_target_velocity_is_feedforward_plus_gain_times_error(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    task = PositionTask(config, dual_panda.paddle_frame, gain=20.0)
    position = task.compute_position(config)
    task.set_target(position + np.array([0.0, 0.0, 0.1]), velocity=np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(task.compute_desired_velocity(config), [1.0, 0.0, 2.0], atol=1e-12)


def test_rejects_bad_target(dual_panda):
    task = PositionTask(Configuration(dual_panda.model), dual_panda.paddle_frame)
    with pytest.raises(InvalidArgumentError):
        task.set_target([0.0, np.inf, 0.0])
    with pytest.raises(InvalidArgumentError):
        task.set_target([0.0, 1.0])


def test_desired_velocity_is_feedforward_plus_gain_error_and_never_stale(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = PositionTask(config, dual_panda.paddle_frame, gain=7.0)
    for _ in range(10):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(rng.normal(size=3), velocity=rng.normal(size=3))
        assert_desired_velocity_consistent(task, config)
