"""Helpers shared by the tests (imported as ``from tests.helpers import ...``)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import qpsolvers

from robots import DualPanda
from wbc import Configuration, Task


def random_configuration(
    robot: DualPanda, rng: np.random.Generator, margin: float = 0.05
) -> np.ndarray:
    """A configuration drawn uniformly inside the joint limits (shrunk by ``margin`` rad)."""
    low = robot.model.lowerPositionLimit + margin
    high = robot.model.upperPositionLimit - margin
    return rng.uniform(low, high)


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


def random_qp(rng, n=6, m=6):
    """A strictly convex QP ``(H, g, C, lower, upper)`` with ``n`` variables and ``m`` box rows."""
    factor = rng.normal(size=(n, n))
    H = factor @ factor.T + 0.1 * np.eye(n)
    g = rng.normal(size=n) * 3.0
    C = rng.normal(size=(m, n))
    lower, upper = -np.ones(m), np.ones(m)
    return H, g, C, lower, upper


def exact_qp_solution(H, g, C, lower, upper):
    """The QP's optimum by an exact active-set solver (DAQP), an independent reference."""
    G = np.vstack([C, -C])
    h = np.concatenate([upper, -lower])
    return qpsolvers.solve_qp(H, g, G, h, solver="daqp", dual_tol=1e-12, primal_tol=1e-12)


def assert_desired_velocity_consistent(task: Task, config: Configuration) -> None:
    """The desired velocity is ``feedforward + gain * error``, and the outputs do not depend on
    what was evaluated before (no stale per-tick cache)."""
    error = np.array(task.compute_error(config))
    jacobian = np.array(task.compute_jacobian(config))
    expected = task.compute_feedforward(config) + task.gain * error
    np.testing.assert_allclose(task.compute_desired_velocity(config), expected, atol=1e-13)
    np.testing.assert_array_equal(task.compute_jacobian(config), jacobian)
    q = np.array(config.q)
    config.update(pin.integrate(config.model, q, np.full(config.nv, 0.05)))
    moved = np.array(task.compute_error(config))
    config.update(q)
    np.testing.assert_array_equal(task.compute_error(config), error)
    assert not np.array_equal(moved, error) or not error.any()
