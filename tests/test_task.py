"""Tests of the Task interface (wbc/tasks/task.py)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tests.helpers import random_configuration
from wbc import (
    Configuration,
    Controller,
    NormalTask,
    OrientationTask,
    PositionTask,
    Task,
)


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


def _built_in_task(kind, robot, config, rng):
    """A built-in task with fused rows, with random targets."""
    if kind == "relative_pose":
        return robot.make_closed_chain_task(config)
    if kind == "normal":
        task = NormalTask(config, robot.paddle_frame, axis=rng.normal(size=3), gain=7.0)
        task.set_target(rng.normal(size=3), rng.normal(size=3))
        return task
    if kind == "orientation":
        task = OrientationTask(config, robot.paddle_frame, gain=4.0)
        task.set_target(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        return task
    task = PositionTask(config, robot.paddle_frame, gain=3.0)
    task.set_target(rng.normal(size=3), rng.normal(size=3))
    return task


@pytest.mark.parametrize("kind", ["relative_pose", "normal", "orientation", "position"])
def test_a_built_in_tasks_fused_rows_are_its_two_methods(dual_panda, rng, kind):
    """Exactly, but for the orientation task's products (NumPy's 3 x 3 products there), to
    round-off."""
    config = Configuration(dual_panda.model, dual_panda.q_home)
    task = _built_in_task(kind, dual_panda, config, rng)
    assert type(task).fused
    atol = 1e-14 if kind == "orientation" else 0.0
    for _ in range(20):
        config.update(random_configuration(dual_panda, rng))
        jacobian, desired = task.compute_rows(config)
        np.testing.assert_allclose(jacobian, task.compute_jacobian(config), rtol=0, atol=atol)
        np.testing.assert_allclose(
            desired, task.compute_desired_velocity(config), rtol=0, atol=atol
        )


@pytest.mark.parametrize(
    "cls",
    [OffsetPositionTask, ShiftedPositionTask, ScaledJacobianPositionTask, ConstantTask],
    ids=lambda c: c.__name__,
)
def test_an_overriding_subclass_or_a_task_without_fused_rows_gets_its_methods(dual_panda, rng, cls):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    if cls is ConstantTask:
        task: Task = ConstantTask(gain=3.0, name="constant")
    else:
        task = cls(config, dual_panda.paddle_frame, gain=5.0)
        task.set_target(rng.normal(size=3), velocity=rng.normal(size=3))
    assert not cls.fused
    jacobian, desired = task.compute_rows(config)
    np.testing.assert_array_equal(jacobian, task.compute_jacobian(config))
    np.testing.assert_array_equal(desired, task.compute_desired_velocity(config))


def test_a_method_overridden_on_an_instance_turns_the_fused_rows_off(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    task = PositionTask(config, dual_panda.paddle_frame, gain=2.0)
    task.compute_error = lambda config: np.array([1.0, 2.0, 3.0])  # type: ignore[method-assign]
    np.testing.assert_array_equal(task.compute_rows(config)[1], [2.0, 4.0, 6.0])
    tick = Controller(config, [task]).compute_velocity(config, 0.002)
    np.testing.assert_array_equal(tick.desired_velocities[0], [2.0, 4.0, 6.0])


class OwnFusedRowsTask(PositionTask):
    """A subclass that overrides a method and brings its own fused rows."""

    def compute_feedforward(self, config):
        return np.ones(3)

    def fused_rows(self, config):
        return self.compute_jacobian(config), np.full(3, 9.0)


def test_a_subclass_with_its_own_fused_rows_uses_them(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    task = OwnFusedRowsTask(config, dual_panda.paddle_frame)
    assert OwnFusedRowsTask.fused
    np.testing.assert_array_equal(task.compute_rows(config)[1], np.full(3, 9.0))
