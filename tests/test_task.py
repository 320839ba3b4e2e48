"""Tests of the Task interface (wbc/tasks/task.py): the desired velocity, which code computes a
task's rows (the built-in class's compiled call, a subclass's Python methods), the weights."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from examples.user_tasks import UserOrientationTask, UserPositionTask
from tests.helpers import random_configuration
from wbc import (
    ComTask,
    Configuration,
    Controller,
    DampingTask,
    FrameTask,
    IgnoredOverrideError,
    InvalidArgumentError,
    NormalTask,
    OrientationTask,
    PositionTask,
    PostureTask,
    RelativePoseTask,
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
    """A user's override of a built-in task's error: aim 0.1 m beside the target."""

    def compute_error(self, config):
        return super().compute_error(config) - np.array([0.1, 0.0, 0.0])


class ShiftedPositionTask(PositionTask):
    def compute_feedforward(self, config):
        return super().compute_feedforward(config) + 1.0


class ScaledJacobianPositionTask(PositionTask):
    def compute_jacobian(self, config):
        return 2.0 * super().compute_jacobian(config)


class PlainSubclassPositionTask(PositionTask):
    """A subclass that overrides nothing: its rows come from Task.compute_rows."""


def test_the_desired_velocity_is_gain_times_error_plus_feedforward(dual_panda):
    config = Configuration(dual_panda.model)
    task = ConstantTask(gain=3.0, name="constant")
    np.testing.assert_array_equal(task.compute_desired_velocity(config), [3.0, -6.0])
    np.testing.assert_array_equal(task.compute_feedforward(config), [0.0, 0.0])


def test_an_overridden_error_is_honoured_through_the_controller(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    task = OffsetPositionTask(config, dual_panda.paddle_frame, gain=1.0)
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
    np.testing.assert_array_equal(tick.desired_velocities[0], task.compute_desired_velocity(config))


class FeedforwardConstantTask(ConstantTask):
    def compute_feedforward(self, config):
        return np.array([0.5, 0.25])


def test_a_user_tasks_feedforward_from_a_subclass_or_an_instance_is_added(dual_panda):
    config = Configuration(dual_panda.model)
    subclassed = FeedforwardConstantTask(gain=3.0, name="subclassed")
    np.testing.assert_array_equal(subclassed.compute_desired_velocity(config), [3.5, -5.75])
    patched = ConstantTask(gain=3.0, name="patched")
    patched.compute_feedforward = lambda config: np.array([1.0, 1.0])  # type: ignore[method-assign]
    np.testing.assert_array_equal(patched.compute_desired_velocity(config), [4.0, -5.0])
    tick = Controller(config, [patched]).compute_velocity(config, 0.002)
    np.testing.assert_array_equal(tick.desired_velocities[0], [4.0, -5.0])


def _built_in_task(kind, robot, config, rng):
    """A built-in task with compiled rows, with random targets and target velocities."""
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
    if kind == "frame":
        task = FrameTask(config, robot.paddle_frame, gain=6.0)
        task.set_target(
            pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3)), rng.normal(size=6)
        )
        return task
    task = PositionTask(config, robot.paddle_frame, gain=3.0)
    task.set_target(rng.normal(size=3), rng.normal(size=3))
    return task


KINDS = ["relative_pose", "normal", "orientation", "frame", "position"]


@pytest.mark.parametrize("kind", KINDS)
def test_a_built_in_tasks_rows_are_exactly_its_methods(dual_panda, rng, kind):
    """The compiled rows and the public methods read one compiled call: equal bit for bit."""
    config = Configuration(dual_panda.model, dual_panda.q_home)
    task = _built_in_task(kind, dual_panda, config, rng)
    for _ in range(10):
        config.update(random_configuration(dual_panda, rng))
        jacobian, desired = task.compute_rows(config)
        np.testing.assert_array_equal(jacobian, task.compute_jacobian(config))
        np.testing.assert_array_equal(desired, task.compute_desired_velocity(config))
        np.testing.assert_array_equal(
            desired, task.gain * task.compute_error(config) + task.compute_feedforward(config)
        )


def test_a_subclass_runs_task_compute_rows_with_the_same_result(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    built_in = PositionTask(config, dual_panda.paddle_frame, gain=3.0)
    subclass = PlainSubclassPositionTask(config, dual_panda.paddle_frame, gain=3.0)
    for task in (built_in, subclass):
        task.set_target([0.3, -0.2, 0.9], velocity=[0.1, 0.0, -0.2])
    for rows, reference in zip(
        subclass.compute_rows(config), built_in.compute_rows(config), strict=True
    ):
        np.testing.assert_array_equal(rows, reference)


def test_a_method_set_on_a_built_in_instance_is_refused_by_the_controller(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    task = PositionTask(config, dual_panda.paddle_frame, gain=2.0)
    task.compute_error = lambda config: np.array([1.0, 2.0, 3.0])  # type: ignore[method-assign]
    with pytest.raises(InvalidArgumentError, match=r"'position'.*desired velocity.*subclass"):
        Controller(config, [task])


@pytest.mark.parametrize(
    ("weight", "message"),
    [
        (-1.0, r"weight must be a finite number >= 0"),
        (np.nan, r"weight must be a finite number >= 0"),
        ("1", r"weight must be a real number"),
        ([1.0, 2.0], r"weight must be a number or a vector of shape \(3,\)"),
        ([[1.0, 1.0, 1.0]], r"weight must be a number or a vector of shape \(3,\)"),
        ([1.0, -1.0, 1.0], r"weight must be finite and >= 0"),
        ([1.0, np.inf, 1.0], r"weight must be finite and >= 0"),
    ],
    ids=["negative", "nan", "string", "short", "2d", "negative-row", "infinite-row"],
)
def test_a_bad_weight_is_refused_at_construction(dual_panda, weight, message):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    with pytest.raises(InvalidArgumentError, match=rf"task 'position': {message}"):
        PositionTask(config, dual_panda.paddle_frame, weight=weight)


class LateDimensionTask(Task):
    """A user task that sets its dimension after ``Task.__init__``."""

    def __init__(self, weight):
        super().__init__(gain=1.0, name="late", weight=weight)
        self.dimension = 2

    compute_error = ConstantTask.compute_error
    compute_jacobian = ConstantTask.compute_jacobian


def test_a_per_row_weight_is_checked_at_the_tasks_construction_or_else_the_controllers(dual_panda):
    config = Configuration(dual_panda.model)
    with pytest.raises(InvalidArgumentError, match=r"'constant': weight .*shape \(2,\)"):
        ConstantTask(gain=1.0, name="constant", weight=[1.0, 2.0, 3.0])
    task = LateDimensionTask(weight=[1.0, 2.0, 3.0])
    with pytest.raises(InvalidArgumentError, match=r"'late': weight .*shape \(2,\)"):
        Controller(config, [task])


def test_a_unit_weight_is_no_weight(dual_panda):
    config = Configuration(dual_panda.model)
    task = PostureTask(config, weight=np.ones(config.nv))
    assert task.row_weight is None
    task.weight = 2.0
    assert task.row_weight == 2.0


class UserRelativePoseTask(Task):
    """:class:`RelativePoseTask` from Pinocchio's placements, ``log3`` and ``Jlog3``."""

    dimension = 6

    def __init__(self, config, frame, reference_frame, target, gain):
        super().__init__(gain, "user_relative_pose", config.model)
        self.ids = config.get_frame_id(frame), config.get_frame_id(reference_frame)
        self.target = target

    def _relative(self, config):
        placement_1, placement_2 = (config.get_transform_frame_to_world(i) for i in self.ids)
        relative = placement_2.actInv(placement_1)
        mismatch = self.target.rotation @ relative.rotation.T
        return placement_1, placement_2, relative, mismatch

    def compute_error(self, config):
        _, _, relative, mismatch = self._relative(config)
        return np.concatenate([self.target.translation - relative.translation, pin.log3(mismatch)])

    def compute_jacobian(self, config):
        placement_1, placement_2, _, mismatch = self._relative(config)
        jacobian_1, jacobian_2 = (config.get_frame_jacobian(i) for i in self.ids)
        offset = placement_1.translation - placement_2.translation
        rotation_2 = placement_2.rotation
        linear = jacobian_1[:3] - jacobian_2[:3] + pin.skew(offset) @ jacobian_2[3:]
        angular = pin.Jlog3(mismatch) @ rotation_2.T @ (jacobian_1[3:] - jacobian_2[3:])
        return np.vstack([rotation_2.T @ linear, angular])


def test_built_in_tasks_rewritten_in_python_give_the_same_command(dual_panda, rng):
    """Three built-in tasks as a user writes them (Pinocchio, NumPy; two from
    ``examples/user_tasks.py``) in a controller: the same command as the built-in tasks'
    compiled rows, to 1e-12, tick after tick."""
    config = Configuration(dual_panda.model, dual_panda.q_home)
    chain = dual_panda.make_closed_chain_task(config)
    point, velocity = config.get_frame_position(dual_panda.paddle_frame) + 0.05, [0.1, 0.0, -0.1]
    turn, spin = (
        pin.exp3(rng.normal(scale=0.3, size=3))
        @ config.get_frame_rotation(dual_panda.paddle_frame),
        rng.normal(size=3),
    )
    position = PositionTask(config, dual_panda.paddle_frame, gain=8.0)
    position.set_target(point, velocity)
    orientation = OrientationTask(config, dual_panda.paddle_frame, gain=5.0)
    orientation.set_target(turn, spin)
    built_in = Controller(config, [chain, [position, orientation], PostureTask(config)])
    user = Controller(
        config,
        [
            UserRelativePoseTask(
                config, chain.frame, chain.reference_frame, chain.target, chain.gain
            ),
            [
                UserPositionTask(config, dual_panda.paddle_frame, point, velocity, 8.0),
                UserOrientationTask(config, dual_panda.paddle_frame, turn, spin, 5.0),
            ],
            PostureTask(config),
        ],
    )
    for _ in range(15):
        command = built_in.compute_velocity(config, 0.002).q_dot
        np.testing.assert_allclose(user.compute_velocity(config, 0.002).q_dot, command, atol=1e-12)
        config.update(config.integrate(command, 0.002))


class ElsewherePositionTask(PositionTask):
    """Overrides a helper only: the rows (one compiled call) would never call it."""

    def compute_position(self, config):
        return super().compute_position(config) + 0.1


class ElsewhereWithErrorPositionTask(ElsewherePositionTask):
    """The same helper, called by an overridden error: honoured."""

    def compute_error(self, config):
        return self.target_position - self.compute_position(config)


def test_an_override_the_compiled_rows_would_ignore_is_refused_when_built(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    with pytest.raises(
        IgnoredOverrideError,
        match=r"ElsewherePositionTask overrides compute_position of PositionTask, which its rows "
        r"never call",
    ):
        ElsewherePositionTask(config, dual_panda.paddle_frame)
    task = ElsewhereWithErrorPositionTask(config, dual_panda.paddle_frame, gain=1.0)
    np.testing.assert_allclose(task.compute_rows(config)[1], [-0.1, -0.1, -0.1], atol=1e-12)
    PlainSubclassPositionTask(config, dual_panda.paddle_frame)  # overrides nothing: fine


def _built_in_tasks(config):
    """Every built-in task on the dual Panda, with a call that changes each of its numbers."""
    left, right = "left_panda_hand_tcp", "right_panda_hand_tcp"
    turn = pin.SE3(pin.exp3(np.array([0.1, -0.2, 0.3])), np.array([0.01, 0.02, -0.03]))
    return [
        (PositionTask(config, left), lambda task: task.set_target([0.3, 0.1, 0.5], [1, 2, 3])),
        (OrientationTask(config, left), lambda task: task.set_target(turn.rotation, [1, 0, 2])),
        (FrameTask(config, left), lambda task: task.set_target(turn, np.arange(6.0))),
        (RelativePoseTask(config, left, right), lambda task: task.set_target(turn)),
        (NormalTask(config, left), lambda task: task.set_target([0, 0.6, 0.8], [0.1, 0, 0])),
        (PostureTask(config), lambda task: task.set_target(np.full(config.nq, 0.2))),
        (DampingTask(config), lambda task: None),
        (ComTask(config), lambda task: task.set_target([0.1, 0.2, 0.3], [0.0, 0.5, 0.0])),
    ]


def test_each_built_in_task_writes_its_numbers_in_place_in_its_parameter_block(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    for task, change in _built_in_tasks(config):
        block = task.parameters
        before = block.copy()
        rows_before = task.compute_rows(config)[1].copy()
        change(task)
        task.gain = 3.5
        weights = np.linspace(0.5, 2.0, task.dimension)
        task.weight = weights
        assert task.parameters is block, task.name  # the same array, written in place
        assert block[0] == 3.5 and (block[1 : 1 + task.dimension] == weights).all(), task.name
        assert task.gain == 3.5
        changed = not np.array_equal(block[1 + task.dimension :], before[1 + task.dimension :])
        assert changed or isinstance(task, DampingTask), task.name
        if not isinstance(task, DampingTask):  # the rows follow the block
            assert not np.array_equal(task.compute_rows(config)[1], rows_before), task.name


def _new_target(kind, task, rng):
    """Set a new seeded target (and feed-forward) on ``task`` through its public setters."""
    if kind in ("relative_pose", "frame"):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        task.set_target(placement) if kind == "relative_pose" else task.set_target(
            placement, rng.normal(size=6)
        )
    elif kind == "orientation":
        task.set_target(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
    else:  # normal, position
        task.set_target(rng.normal(size=3), rng.normal(size=3))
    task.gain = rng.uniform(1.0, 10.0)


@pytest.mark.parametrize("kind", KINDS)
def test_a_copied_or_pickled_task_writes_its_targets_into_its_own_block(dual_panda, rng, kind):
    """A built-in task loaded from a plain pickle, or deep-copied, keeps its fields as views of
    its parameter block (they were loaded as copies: ``set_target`` then wrote numbers the
    compiled rows never read): the copy's rows follow its new target as the original's do."""
    import copy
    import pickle

    config = Configuration(dual_panda.model, dual_panda.q_home)
    task = _built_in_task(kind, dual_panda, config, rng)
    for clone in (pickle.loads(pickle.dumps(task)), copy.deepcopy(task)):
        before = clone.parameters.copy()
        seed = int(rng.integers(1 << 30))
        _new_target(kind, task, np.random.default_rng(seed))
        _new_target(kind, clone, np.random.default_rng(seed))
        assert not np.array_equal(clone.parameters, before)
        np.testing.assert_array_equal(clone.parameters, task.parameters)
        config.update(random_configuration(dual_panda, rng))
        for mine, theirs in zip(clone.compute_rows(config), task.compute_rows(config), strict=True):
            np.testing.assert_array_equal(mine, theirs)
