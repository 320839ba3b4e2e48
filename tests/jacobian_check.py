"""Finite-difference check of a task's Jacobian, shared by the task tests."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbc import Configuration, Task


def finite_difference_jacobian(task: Task, config: Configuration, step: float = 1e-6) -> np.ndarray:
    """``-d(error)/dq`` by central differences along each velocity direction (``pin.integrate``).

    With the library's sign convention (error = target - current) this equals the task Jacobian.
    """
    q0 = np.array(config.q)
    columns = []
    for index in range(config.nv):
        direction = np.zeros(config.nv)
        direction[index] = step
        config.update(pin.integrate(config.model, q0, direction))
        forward = task.compute_error(config)
        config.update(pin.integrate(config.model, q0, -direction))
        backward = task.compute_error(config)
        columns.append(-(forward - backward) / (2.0 * step))
    config.update(q0)
    return np.column_stack(columns)


def assert_fused_matches_separate(task: Task, config: Configuration) -> None:
    """``compute_jacobian_and_target`` equals ``compute_jacobian`` and ``compute_target_velocity``."""
    jacobian, target = task.compute_jacobian_and_target(config)
    np.testing.assert_allclose(jacobian, task.compute_jacobian(config), rtol=0.0, atol=1e-14)
    np.testing.assert_allclose(target, task.compute_target_velocity(config), rtol=0.0, atol=1e-13)
