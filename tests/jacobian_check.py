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
