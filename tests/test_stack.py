"""Tests of the priority stack (wbc/stack.py): levels, the checks at construction, the assembly."""

from __future__ import annotations

import example_robot_data
import numpy as np
import pytest

from wbc import (
    Configuration,
    Controller,
    InvalidArgumentError,
    Level,
    ModelMismatchError,
    PositionTask,
    PostureTask,
    Task,
    TaskShapeError,
)


class ShapedTask(Task):
    """A user task whose error has a chosen shape (declared dimension 2)."""

    dimension = 2

    def __init__(self, error_shape, jacobian_shape=None):
        super().__init__(gain=1.0, name="shaped")
        self.error_shape = error_shape
        self.jacobian_shape = jacobian_shape

    def compute_error(self, config):
        return np.ones(self.error_shape)

    def compute_jacobian(self, config):
        return np.zeros(self.jacobian_shape or (2, config.nv))


class ForgetfulTask(Task):
    """A user task whose __init__ forgets super().__init__."""

    dimension = 1

    def __init__(self):
        self.offset = 1.0

    def compute_error(self, config):
        return np.zeros(1)

    def compute_jacobian(self, config):
        return np.zeros((1, config.nv))


@pytest.fixture(scope="module")
def ur5():
    return example_robot_data.load("ur5")


def test_a_task_of_another_robot_is_refused(dual_panda, ur5):
    panda_config = Configuration(dual_panda.model, dual_panda.q_home)
    ur5_config = Configuration(ur5.model)
    task = PositionTask(panda_config, dual_panda.paddle_frame)
    with pytest.raises(ModelMismatchError, match=r"'position'.*controller's model"):
        Controller(ur5_config, [task, PostureTask(ur5_config)])


@pytest.mark.parametrize(
    ("error_shape", "jacobian_shape", "method", "actual"),
    [
        ((1,), None, "compute_error", r"\(1,\)"),
        ((3,), None, "compute_error", r"\(3,\)"),
        ((2, 1), None, "compute_error", r"\(2, 1\)"),
        ((2,), (2, 3), "compute_jacobian", r"\(2, 3\)"),
        ((2,), (14,), "compute_jacobian", r"\(14,\)"),
    ],
    ids=["error-short", "error-long", "error-2d", "jacobian-columns", "jacobian-1d"],
)
def test_wrong_shapes_are_refused_at_construction(
    dual_panda, error_shape, jacobian_shape, method, actual
):
    config = Configuration(dual_panda.model)
    with pytest.raises(TaskShapeError, match=rf"task 'shaped': {method} .*got .*{actual}"):
        Controller(config, [ShapedTask(error_shape, jacobian_shape)])


def test_a_task_that_forgot_super_init_gets_a_clear_error(dual_panda):
    config = Configuration(dual_panda.model)
    with pytest.raises(InvalidArgumentError, match=r"ForgetfulTask.*super\(\).__init__"):
        Controller(config, [ForgetfulTask()])


@pytest.mark.parametrize("item", ["position", 3, None], ids=["str", "int", "none"])
def test_a_level_holds_only_tasks(item):
    with pytest.raises(InvalidArgumentError, match="Task or TaskRows"):
        Level.of([item])  # type: ignore[list-item]


def test_level_names_and_dimensions(dual_panda):
    config = Configuration(dual_panda.model)
    position = PositionTask(config, dual_panda.paddle_frame)
    posture = PostureTask(config)
    level = Level.of([position, posture])
    assert level.name == "position+posture" and level.dimension == 17
    assert Level.of(position, "paddle").name == "paddle"
