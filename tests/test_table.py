"""The limits' table (wbc/limits/table.py): built-in limits as rows, a user's Python limit and a
position limit's non-vector joints through the pre-pass, the controller's box and the tick's box
from the same kernel, errors at construction."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robots.panda_limits import panda_motion_limit
from tests.helpers import random_configuration
from tests.test_position_limit_joints import base_q, floating_model
from wbc import (
    Box,
    CommandHistory,
    Configuration,
    Controller,
    InvalidArgumentError,
    PositionLimit,
    PostureTask,
    VelocityLimit,
)
from wbc.limits import LimitTable, intersect
from wbc.limits.boxes import LimitKind
from wbc.solver import LexicographicSolver, StackedLevels

DT = 0.002


class CountingCap:
    """A user's limit in Python: ``|q_dot| <= cap``, counting its calls."""

    name = "cap"

    def __init__(self, cap: np.ndarray) -> None:
        self.cap, self.calls = cap, 0

    def bounds(self, config, dt, history):
        self.calls += 1
        return Box(-self.cap, self.cap.copy())


class HalvedVelocity(VelocityLimit):
    """A subclass of a built-in limit that overrides ``bounds``: a Python limit to the table."""

    def bounds(self, config, dt, history):
        box = super().bounds(config, dt, history)
        return Box(0.5 * box.lower, 0.5 * box.upper)


def _reference(limits, config, history, nv):
    """Each limit's own box, projected into the intersection of those before it (NumPy)."""
    boxes = [limit.bounds(config, DT, history) for limit in limits]
    lower, upper = boxes[0].lower, boxes[0].upper
    for box in boxes[1:]:
        lower, upper = np.clip(box.lower, lower, upper), np.clip(box.upper, lower, upper)
    return lower, upper


def test_built_in_limits_are_rows_and_a_user_limit_a_box_row(dual_panda):
    model = dual_panda.model
    limits = [panda_motion_limit(model), CountingCap(np.full(model.nv, 0.3)), PositionLimit(model)]
    table = LimitTable(limits, model.nv)
    kinds = [LimitKind(kind) for kind in table.table[:, 0]]
    assert kinds == [LimitKind.MOTION, LimitKind.BOX, LimitKind.POSITION]
    assert table.table[:, 1].tolist() == [0, 10 * model.nv, 12 * model.nv]
    assert table.parameters.shape == (15 * model.nv,)


@pytest.mark.parametrize("seed", range(3))
def test_the_table_is_the_limits_boxes_intersected_in_order(dual_panda, seed):
    rng = np.random.default_rng(seed)
    model = dual_panda.model
    cap = CountingCap(rng.uniform(0.1, 1.0, size=model.nv))
    limits = [panda_motion_limit(model), cap, HalvedVelocity(model), PositionLimit(model)]
    table = LimitTable(limits, model.nv)
    config = Configuration(model, random_configuration(dual_panda, rng, margin=0.05))
    history = CommandHistory(model.nv)
    history.record(rng.uniform(-0.05, 0.05, size=model.nv), DT)
    box = table.bounds(config, DT, history)
    assert cap.calls == 1  # the pre-pass called the user's limit once
    expected = _reference(limits, config, history, model.nv)
    np.testing.assert_array_equal(box.lower, expected[0])
    np.testing.assert_array_equal(box.upper, expected[1])
    halved = 0.5 * VelocityLimit(model).velocity_limit
    assert np.all(box.upper <= halved)  # the subclass's override is honoured


@pytest.mark.parametrize("kind", [pin.JointModelFreeFlyer(), pin.JointModelPlanar()])
def test_a_position_limits_translations_are_filled_by_the_pre_pass(kind):
    model = floating_model(kind)
    limit = PositionLimit(model)
    rows = limit.table_rows()
    assert [row.kind for row in rows] == [LimitKind.POSITION, LimitKind.BOX]
    assert [row.filled for row in rows] == [False, True]
    q = pin.neutral(model)
    if kind.shortname() == "JointModelFreeFlyer":
        q = base_q(model, [0.4, -0.2, 0.1], pin.utils.rpyToMatrix(0.0, 0.0, np.pi / 4))
    config = Configuration(model, q)
    history = CommandHistory(model.nv)
    box = limit.bounds(config, DT, history)
    # the translation's room, shared by the rotated local axes: finite, and standing still passes
    translation = slice(0, 3 if kind.shortname() == "JointModelFreeFlyer" else 2)
    assert np.all(np.isfinite(box.lower[translation])) and np.all(box.lower[translation] <= 0.0)
    assert np.all(box.upper[translation] >= 0.0)
    velocity = VelocityLimit(model, np.full(model.nv, 0.2))
    table = LimitTable([velocity, limit], model.nv)
    both = table.bounds(config, DT, history)
    expected = _reference([velocity, limit], config, history, model.nv)
    np.testing.assert_array_equal(both.lower, expected[0])
    np.testing.assert_array_equal(both.upper, expected[1])


def test_the_tick_box_is_controller_bounds(dual_panda, rng):
    model = dual_panda.model
    config = Configuration(model, dual_panda.q_home)
    posture = PostureTask(config)
    posture.target_q = np.array(dual_panda.q_home) + 0.3
    cap = CountingCap(np.full(model.nv, 0.25))
    controller = Controller(config, [posture], limits=[panda_motion_limit(model), cap])
    for _ in range(20):
        before = controller.bounds(config, 0.001)
        tick = controller.compute_velocity(config, 0.001)
        assert tick.bounds is not None
        np.testing.assert_array_equal(tick.bounds.lower, before.lower)
        np.testing.assert_array_equal(tick.bounds.upper, before.upper)
        assert np.all((before.lower <= tick.q_dot) & (tick.q_dot <= before.upper))
        config.update(config.integrate(tick.q_dot, 0.001))
    assert cap.calls == 40  # once per bounds() and once per tick's pre-pass


def test_the_tick_box_is_a_new_array_each_tick(dual_panda):
    model = dual_panda.model
    config = Configuration(model, dual_panda.q_home)
    posture = PostureTask(config)
    posture.target_q = np.array(dual_panda.q_home) + 0.3
    controller = Controller(config, [posture])
    first = controller.compute_velocity(config, DT).bounds
    assert first is not None
    kept = first.lower.copy()
    config.update(config.integrate(np.full(model.nv, 0.1), DT))
    controller.compute_velocity(config, DT)
    np.testing.assert_array_equal(first.lower, kept)


def test_a_user_box_of_another_shape_names_the_limit(dual_panda):
    model = dual_panda.model
    config = Configuration(model, dual_panda.q_home)
    table = LimitTable([CountingCap(np.ones(3))], model.nv)
    with pytest.raises(InvalidArgumentError, match=r"shape \(14,\).*'cap'"):
        table.bounds(config, DT, CommandHistory(model.nv))


def test_a_built_in_limit_of_another_model_is_refused_at_construction(dual_panda):
    single = pin.buildSampleModelManipulator()
    with pytest.raises(InvalidArgumentError, match="velocity"):
        LimitTable([VelocityLimit(single)], dual_panda.model.nv)
    config = Configuration(dual_panda.model, dual_panda.q_home)
    posture = PostureTask(config)
    with pytest.raises(InvalidArgumentError, match="controller's model"):
        Controller(config, [posture], limits=[PositionLimit(single)])


def test_intersect_is_the_kernel_on_box_rows():
    first = Box(np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 0.0]))
    second = Box(np.array([-0.5, 2.0, -3.0]), np.array([0.5, 3.0, -2.0]))
    box = intersect([first, second], 3)
    np.testing.assert_array_equal(box.lower, [-0.5, 1.0, 0.0])
    np.testing.assert_array_equal(box.upper, [0.5, 1.0, 0.0])


def test_the_solver_evaluates_the_table_into_the_box_it_is_given(dual_panda, rng):
    model = dual_panda.model
    config = Configuration(model, random_configuration(dual_panda, rng, margin=0.05))
    history = CommandHistory(model.nv)
    table = LimitTable([panda_motion_limit(model), CountingCap(np.full(model.nv, 0.2))], model.nv)
    levels = [
        (rng.normal(size=(6, model.nv)), rng.normal(size=6)),
        (np.eye(model.nv), np.zeros(model.nv)),
    ]
    expected_box = table.bounds(config, 0.001, history)
    given = LexicographicSolver().solve(levels, expected_box.lower, expected_box.upper)
    table.prepare(config, 0.001, history)
    box = Box(np.empty(model.nv), np.empty(model.nv))
    problem = StackedLevels.from_pairs(levels)
    solved = LexicographicSolver().solve_stacked(
        problem, box, limits=table.kernel_arguments(config, 0.001, history)
    )
    np.testing.assert_array_equal(box.lower, expected_box.lower)
    np.testing.assert_array_equal(box.upper, expected_box.upper)
    np.testing.assert_array_equal(solved.x, given.x)
    with pytest.raises(InvalidArgumentError, match="to write"):
        LexicographicSolver().solve_stacked(
            problem, Box([0.0] * model.nv, [0.0] * model.nv),
            limits=table.kernel_arguments(config, 0.001, history),
        )  # fmt: skip
