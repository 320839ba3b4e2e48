"""Tests of TaskRows (wbc/tasks/rows.py): one task split over several priority levels."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import finite_difference_jacobian, random_configuration
from wbc import (
    Configuration,
    Controller,
    InvalidArgumentError,
    NormalTask,
    PositionTask,
    PostureTask,
    RelativePoseTask,
    TaskRows,
)

DT = 0.002


def test_rows_are_the_parents_rows(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    parent = PositionTask(config, dual_panda.paddle_frame, gain=4.0)
    parent.set_target(rng.normal(size=3), velocity=rng.normal(size=3))
    rows = TaskRows(parent, [2, 0])
    assert rows.dimension == 2 and rows.name == "position[2, 0]" and rows.task is parent
    assert rows.rows.tolist() == [2, 0] and not rows.rows.flags.writeable
    controller = Controller(config, [rows, PostureTask(config)])
    tick = controller.compute_velocity(config, DT)
    np.testing.assert_array_equal(tick.jacobians[0], parent.compute_jacobian(config)[[2, 0]])
    np.testing.assert_array_equal(
        tick.desired_velocities[0], parent.compute_desired_velocity(config)[[2, 0]]
    )


def test_a_view_is_not_a_task(dual_panda):
    config = Configuration(dual_panda.model)
    parent = RelativePoseTask(config, dual_panda.left_hand_frame, dual_panda.paddle_frame)
    rows = TaskRows(parent, [3, 4, 5])
    assert not hasattr(rows, "gain") and not hasattr(rows, "compute_error")
    numeric = finite_difference_jacobian(parent, config)[[3, 4, 5]]
    tick = Controller(config, [rows]).compute_velocity(config, DT)
    np.testing.assert_allclose(tick.jacobians[0], numeric, atol=1e-5)


@pytest.mark.parametrize(
    "rows, message",
    [([], "one or more integers"), ([0.5], "one or more integers"), ([True], "integers"),
     ([0, 0], "distinct"), ([3], r"\[0, 3\)"), ([-1], "distinct")],
)  # fmt: skip
def test_bad_rows_are_rejected(dual_panda, rows, message):
    config = Configuration(dual_panda.model)
    with pytest.raises(InvalidArgumentError, match=message):
        TaskRows(PositionTask(config, dual_panda.paddle_frame), rows)


def test_not_a_task_is_rejected():
    with pytest.raises(InvalidArgumentError, match=r"must be a wbc\.Task"):
        TaskRows("position", [0])  # type: ignore[arg-type]


class CountingPositionTask(PositionTask):
    """Counts evaluations of its Jacobian."""

    calls = 0

    def compute_jacobian(self, config):
        CountingPositionTask.calls += 1
        return super().compute_jacobian(config)


def test_controller_evaluates_a_split_task_once_per_tick(dual_panda, rng):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    position = CountingPositionTask(config, dual_panda.paddle_frame)
    position.set_target(position.compute_position(config) + np.array([0.02, -0.01, 0.03]))
    normal = NormalTask(config, dual_panda.paddle_frame)
    posture = PostureTask(config)
    split = Controller(
        config, [TaskRows(position, [2]), normal, TaskRows(position, [0, 1]), posture]
    )
    CountingPositionTask.calls = 0
    for _ in range(5):
        split.compute_velocity(config, DT)
    assert CountingPositionTask.calls == 5


def test_all_rows_in_one_level_equal_the_task(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    position = PositionTask(config, dual_panda.paddle_frame)
    position.set_target(position.compute_position(config) + np.array([0.02, -0.01, 0.03]))
    whole = Controller(config, [position, PostureTask(config)])
    split = Controller(
        config, [[TaskRows(position, [0, 1]), TaskRows(position, [2])], PostureTask(config)]
    )
    np.testing.assert_allclose(
        split.compute_velocity(config, DT).q_dot, whole.compute_velocity(config, DT).q_dot,
        atol=1e-12,
    )  # fmt: skip


def test_height_above_horizontal_position(dual_panda):
    """A split lets z win over x-y: with x-y unreachable, z is still met exactly."""
    config = Configuration(dual_panda.model, dual_panda.q_home)
    position = PositionTask(config, dual_panda.paddle_frame)
    start = position.compute_position(config)
    position.set_target(start + np.array([3.0, 0.0, 0.01]))  # x far out of reach
    controller = Controller(
        config, [TaskRows(position, [2], "height"), TaskRows(position, [0, 1], "xy")],
        solver="qp",
    )  # fmt: skip
    result = controller.compute_velocity(config, DT)
    assert result.solution.solved
    assert result.residuals[0] < 1e-8
