"""Tests of the Task interface (wbc/tasks/task.py)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import random_configuration
from wbc import Configuration, Controller, PositionTask, Task


class ConstantTask(Task):
    """A user task with only the two required methods."""

    dimension = 2

    def compute_error(self, config):
        return np.array([1.0, -2.0])

    def compute_jacobian(self, config):
        jacobian = np.zeros((2, config.nv))
        jacobian[0, 0] = jacobian[1, 1] = 1.0
        return jacobian


class OffsetPositionTask(PositionTask):
    """A new user's override of a public method of a built-in task: aim 0.1 m beside the target."""

    def compute_position(self, config):
        return super().compute_position(config) + np.array([0.1, 0.0, 0.0])


class ShiftedPositionTask(PositionTask):
    def compute_feedforward(self, config):
        return super().compute_feedforward(config) + 1.0


class ScaledJacobianPositionTask(PositionTask):
    def compute_jacobian(self, config):
        return 2.0 * super().compute_jacobian(config)


def test_the_desired_velocity_is_feedforward_plus_gain_times_error(dual_panda):
    config = Configuration(dual_panda.model)
    task = ConstantTask(gain=3.0, name="constant")
    np.testing.assert_array_equal(task.compute_desired_velocity(config), [3.0, -6.0])
    np.testing.assert_array_equal(task.compute_feedforward(config), [0.0, 0.0])


def test_an_overridden_public_method_is_honoured_through_the_controller(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    task = OffsetPositionTask(config, dual_panda.paddle_frame, gain=1.0)
    task.set_target(PositionTask(config, dual_panda.paddle_frame).compute_position(config))
    np.testing.assert_allclose(task.compute_desired_velocity(config), [-0.1, 0.0, 0.0], atol=1e-12)
    tick = Controller(config, [task]).compute_velocity(config, 0.002)
    np.testing.assert_allclose(tick.desired_velocities[0], [-0.1, 0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize(
    "cls", [ShiftedPositionTask, ScaledJacobianPositionTask], ids=lambda c: c.__name__
)
def test_every_override_reaches_the_controller(dual_panda, rng, cls):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    task = cls(config, dual_panda.paddle_frame, gain=5.0)
    task.set_target(rng.normal(size=3), velocity=rng.normal(size=3))
    tick = Controller(config, [task]).compute_velocity(config, 0.002)
    np.testing.assert_array_equal(tick.jacobians[0], task.compute_jacobian(config))
    np.testing.assert_allclose(
        tick.desired_velocities[0], task.compute_desired_velocity(config), atol=1e-14
    )


class FeedforwardConstantTask(ConstantTask):
    def compute_feedforward(self, config):
        return np.array([0.5, 0.25])


def test_a_feedforward_overridden_by_a_subclass_or_on_an_instance_is_added(dual_panda):
    config = Configuration(dual_panda.model)
    subclassed = FeedforwardConstantTask(gain=3.0, name="subclassed")
    np.testing.assert_array_equal(subclassed.compute_desired_velocity(config), [3.5, -5.75])
    patched = ConstantTask(gain=3.0, name="patched")
    patched.compute_feedforward = lambda config: np.array([1.0, 1.0])  # type: ignore[method-assign]
    np.testing.assert_array_equal(patched.compute_desired_velocity(config), [4.0, -5.0])
    tick = Controller(config, [patched]).compute_velocity(config, 0.002)
    np.testing.assert_array_equal(tick.desired_velocities[0], [4.0, -5.0])
