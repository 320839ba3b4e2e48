"""Tests of the Task interface (wbc/tasks/task.py)."""

from __future__ import annotations

import numpy as np

from tests.conftest import random_configuration
from tests.jacobian_check import assert_fused_matches_separate
from wbc import Configuration, PositionTask, Task


class ConstantTask(Task):
    """A user task with only the two required methods."""

    dimension = 2

    def compute_error(self, config):
        return np.array([1.0, -2.0])

    def compute_jacobian(self, config):
        jacobian = np.zeros((2, config.nv))
        jacobian[0, 0] = jacobian[1, 1] = 1.0
        return jacobian


class ShiftedPositionTask(PositionTask):
    """Overrides a separate method of a built-in task (which has its own fused shortcut)."""

    def compute_feedforward(self, config):
        return super().compute_feedforward(config) + 1.0


class ScaledJacobianPositionTask(PositionTask):
    def compute_jacobian(self, config):
        return 2.0 * super().compute_jacobian(config)


def test_generic_fused_method_calls_the_two_methods(dual_panda):
    config = Configuration(dual_panda.model)
    task = ConstantTask(gain=3.0, name="constant")
    jacobian, target = task.compute_jacobian_and_target(config)
    np.testing.assert_array_equal(jacobian, task.compute_jacobian(config))
    np.testing.assert_array_equal(target, [3.0, -6.0])


def test_a_subclass_override_is_never_bypassed_by_a_built_in_shortcut(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    assert PositionTask.compute_jacobian_and_target is not Task.compute_jacobian_and_target
    for cls in (ShiftedPositionTask, ScaledJacobianPositionTask):
        assert cls.compute_jacobian_and_target is Task.compute_jacobian_and_target
        task = cls(config, dual_panda.paddle_frame, gain=5.0)
        task.set_target(rng.normal(size=3), velocity=rng.normal(size=3))
        assert_fused_matches_separate(task, config)
    shifted = ShiftedPositionTask(config, dual_panda.paddle_frame, gain=5.0)
    plain = PositionTask(config, dual_panda.paddle_frame, gain=5.0)
    np.testing.assert_allclose(
        shifted.compute_jacobian_and_target(config)[1],
        plain.compute_jacobian_and_target(config)[1] + 1.0,
        atol=1e-14,
    )
