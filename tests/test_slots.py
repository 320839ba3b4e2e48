"""The slot table (wbc/tasks/slots.py): which op computes each task's rows, and the compiled
assembly against the tasks' own methods, stacked and weighted in NumPy (bit for bit)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from tests.helpers import random_configuration
from wbc import (
    ComTask,
    Configuration,
    Controller,
    DampingTask,
    FrameTask,
    NormalTask,
    OrientationTask,
    PositionTask,
    PostureTask,
    RelativePoseTask,
    Task,
    TaskRows,
)
from wbc.stack import Level, StackAssembly
from wbc.tasks.slots import SlotOp, op_of

LEFT, RIGHT = "left_panda_hand_tcp", "right_panda_hand_tcp"


class SlowPosition(PositionTask):
    """A subclass of a built-in task that overrides its error: Python's rows (prepared)."""

    def compute_error(self, config):
        return 0.5 * super().compute_error(config)


class Pull(Task):
    """A user's task: rows 0 and 3 of ``q_dot`` toward 0.1 rad/s."""

    dimension = 2

    def compute_error(self, config):
        return np.array([0.1, -0.2])

    def compute_jacobian(self, config):
        jacobian = np.zeros((2, config.nv))
        jacobian[0, 0] = jacobian[1, 3] = 1.0
        return jacobian


def test_each_built_in_class_has_its_op_and_everything_else_is_prepared(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    humanoid = pin.buildSampleModelHumanoidRandom()
    assert op_of(PositionTask(config, LEFT)) is SlotOp.POSITION
    assert op_of(OrientationTask(config, LEFT)) is SlotOp.ORIENTATION
    assert op_of(FrameTask(config, LEFT)) is SlotOp.FRAME
    assert op_of(RelativePoseTask(config, LEFT, RIGHT)) is SlotOp.RELATIVE_POSE
    assert op_of(NormalTask(config, LEFT)) is SlotOp.NORMAL
    assert op_of(PostureTask(config)) is SlotOp.POSTURE
    assert op_of(DampingTask(config)) is SlotOp.DAMPING
    assert op_of(PostureTask(Configuration(humanoid))) is SlotOp.PREPARED  # a free flyer
    assert op_of(ComTask(config)) is SlotOp.PREPARED
    assert op_of(SlowPosition(config, LEFT)) is SlotOp.PREPARED
    assert op_of(Pull(1.0, "pull")) is SlotOp.PREPARED


def _stack(config, robot, rng):
    """Every op, a task shared by two levels, rows of a task, weights of each kind."""
    position = PositionTask(config, LEFT, weight=[1.0, 2.0, 0.5])
    position.set_target(config.get_frame_position(LEFT) + np.array([0.02, 0.0, -0.01]), [0.1, 0, 0])
    frame = FrameTask(config, RIGHT, weight=3.0)
    frame.set_target(pin.SE3(pin.exp3(rng.normal(size=3) * 0.2), rng.normal(size=3) * 0.1))
    orientation = OrientationTask(config, RIGHT)
    orientation.set_target(pin.exp3(rng.normal(size=3) * 0.3), [0.0, 0.2, 0.1])
    relative = RelativePoseTask(config, LEFT, RIGHT, gain=5.0)
    normal = NormalTask(config, LEFT, weight=[0.3, 0.7])
    normal.set_target(rng.normal(size=3), [0.1, 0.0, -0.1])
    posture = PostureTask(config, gain=2.0, max_speed=0.05)
    posture.set_target(random_configuration(robot, rng))
    pull = Pull(1.0, "pull", weight=2.0)
    return [
        [relative, TaskRows(position, [2])],
        [normal, TaskRows(position, [0, 1]), pull],
        [frame, orientation, SlowPosition(config, RIGHT), ComTask(config)],
        [posture, relative],
        [DampingTask(config, weight=0.1)],
    ]


def _expected(levels, config):
    """The stacked rows from the tasks' own methods, weighted in NumPy."""
    jacobians, velocities = [], []
    for level in levels:
        for item in level.tasks:
            task, rows = (item.task, item.rows) if isinstance(item, TaskRows) else (item, None)
            jacobian, velocity = task.compute_rows(config)
            weight = np.broadcast_to(np.asarray(task.weight, dtype=float), (task.dimension,))
            kept = slice(None) if rows is None else rows
            jacobians.append(jacobian[kept] * weight[kept][:, None])
            velocities.append(velocity[kept] * weight[kept])
    return np.concatenate(jacobians), np.concatenate(velocities)


def test_the_compiled_assembly_is_the_tasks_rows_stacked_and_weighted(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    levels = [Level.of(items) for items in _stack(config, dual_panda, rng)]
    assembly = StackAssembly(levels, config)
    controller = Controller(config, levels)  # the same rows inside the solver's compiled tick
    for _ in range(3):
        config.update(random_configuration(dual_panda, rng))
        A, b = _expected(levels, config)
        for problem in (assembly.assemble(config, 0.002),
                        controller.compute_velocity(config, 0.002).problem):  # fmt: skip
            np.testing.assert_array_equal(problem.A, A)
            np.testing.assert_array_equal(problem.b, b)


def test_a_loaded_controller_reads_the_blocks_written_after_the_load(dual_panda, rng):
    """The slot table copies each task's block into its parameters every tick, also once
    loaded from a pickle (its views of the parameters rebuilt, not loaded as copies): a gain
    set on the loaded tasks moves the loaded controller's command as on the original's."""
    import pickle

    config = Configuration(dual_panda.model, dual_panda.q_home)
    position = PositionTask(config, LEFT, gain=5.0)
    position.set_target(config.get_frame_position(LEFT) + np.array([0.05, -0.02, 0.03]))
    normal = NormalTask(config, RIGHT)
    normal.set_target(np.array([0.3, -0.2, 1.0]))
    controller = Controller(config, [[position, normal], PostureTask(config)])
    loaded = pickle.loads(pickle.dumps((config, position, normal, controller)))
    for _ in range(3):
        gains = rng.uniform(1.0, 20.0, size=2)
        commands = []
        for tick_config, tick_position, tick_normal, tick_controller in (
            (config, position, normal, controller), loaded,
        ):  # fmt: skip
            tick_position.gain, tick_normal.gain = gains
            commands.append(tick_controller.compute_velocity(tick_config, 0.002).q_dot)
        np.testing.assert_array_equal(commands[1], commands[0])
        assert np.abs(commands[0]).max() > 1e-3
