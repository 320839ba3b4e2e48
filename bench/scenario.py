"""The benchmark's scenarios: the report's four tasks following a moving target.

A :class:`Case` is a robot with two hands holding one rigid tool (the closed chain), a tool
frame whose x axis is the "normal" and whose origin is the "position". The dual Panda is the
report's robot; Talos (example-robot-data, 38 velocities with its free flyer) is the larger one,
its grippers holding an imaginary bar.

The tool centre runs on a small circle (radius ``CIRCLE_RADIUS``) around its start position while
the desired normal tilts back and forth about a horizontal axis, with matching feed-forward
velocities, so every tick's QP differs from the last (warm starts matter) but stays close to it,
as in a control loop at 500 Hz.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from wbc import (
    Configuration,
    Controller,
    NormalTask,
    PositionTask,
    PostureTask,
    RelativePoseTask,
    TaskRows,
)

DT = 0.002  # the original program's control period (500 Hz)
TASK_GAIN = 20.0  # the original program's lambda
POSTURE_GAIN = 10.0  # the original program's lambda_q
CIRCLE_RADIUS = 0.03  # m
CIRCLE_PERIOD = 2.0  # s
TILT_AMPLITUDE = 0.2  # rad
TILT_PERIOD = 3.0  # s


@dataclass(frozen=True)
class Case:
    """A robot, its start configuration and the frames of the four tasks."""

    name: str
    model: pin.Model
    q0: NDArray[np.float64]
    hand_frame: str  # held in ``tool_frame`` by the closed chain
    tool_frame: str  # normal (x axis) and position tasks
    grip: pin.SE3  # placement of ``hand_frame`` in ``tool_frame``


def dual_panda_case() -> Case:
    """The report's robot: two Pandas holding the paddle (``robots.dual_panda``)."""
    from robots.dual_panda import load_dual_panda

    robot = load_dual_panda()
    return Case(
        "dual Panda", robot.model, robot.q_home.copy(), robot.left_hand_frame,
        robot.paddle_frame, robot.grip_transform_paddle_to_left_hand,
    )  # fmt: skip


def talos_case() -> Case:
    """Talos (free flyer + 32 joints) holding a bar between its grippers, from its ``q0``."""
    import example_robot_data

    robot = example_robot_data.load("talos")
    model = robot.model
    # The free flyer's translation limits (+-1 m) exclude q0's base height (1.02 m): widen them so
    # that pink's limit check accepts the start (wbc does not bound free flyers).
    model.lowerPositionLimit[:3] = -10.0
    model.upperPositionLimit[:3] = 10.0
    q0 = np.array(robot.q0)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q0)
    hand, tool = "gripper_left_base_link", "gripper_right_base_link"
    grip = data.oMf[model.getFrameId(tool)].actInv(data.oMf[model.getFrameId(hand)])
    return Case("Talos", model, q0, hand, tool, grip)


@dataclass
class Trajectory:
    """Tool position and normal targets as functions of time (with their rates)."""

    centre: NDArray[np.float64]
    rotation0: NDArray[np.float64]  # the tool's start orientation; its x axis is the normal
    tilt_axis: NDArray[np.float64]

    def position(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        w = 2.0 * np.pi / CIRCLE_PERIOD
        offset = CIRCLE_RADIUS * np.array([np.cos(w * t) - 1.0, np.sin(w * t), 0.0])
        velocity = CIRCLE_RADIUS * w * np.array([-np.sin(w * t), np.cos(w * t), 0.0])
        return self.centre + offset, velocity

    def _tilt(self, t: float) -> tuple[NDArray[np.float64], float]:
        w = 2.0 * np.pi / TILT_PERIOD
        angle = TILT_AMPLITUDE * np.sin(w * t)
        return pin.AngleAxis(angle, self.tilt_axis).matrix(), TILT_AMPLITUDE * w * np.cos(w * t)

    def normal(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Desired normal and its angular velocity (world)."""
        rotation, rate = self._tilt(t)
        return rotation @ self.rotation0[:, 0], rate * self.tilt_axis

    def rotation(self, t: float) -> NDArray[np.float64]:
        """A tool orientation whose x axis is the desired normal (for pink's frame tasks)."""
        return self._tilt(t)[0] @ self.rotation0


def make_trajectory(case: Case) -> Trajectory:
    """Circle around the tool's start position; tilt about a world axis normal to the normal."""
    data = case.model.createData()
    pin.framesForwardKinematics(case.model, data, case.q0)
    placement = data.oMf[case.model.getFrameId(case.tool_frame)]
    normal0 = np.array(placement.rotation[:, 0])
    helper = np.array([0.0, 0.0, 1.0]) if abs(normal0[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    axis = np.cross(normal0, helper)
    return Trajectory(
        np.array(placement.translation), np.array(placement.rotation), axis / np.linalg.norm(axis)
    )


@dataclass
class ReportTasks:
    """The report's four tasks (III.A-D) on one configuration."""

    chain: RelativePoseTask
    normal: NormalTask
    position: PositionTask
    posture: PostureTask

    @classmethod
    def make(cls, case: Case, config: Configuration) -> ReportTasks:
        return cls(
            RelativePoseTask(
                config, case.hand_frame, case.tool_frame, target=case.grip, gain=TASK_GAIN,
                name="closed_chain",
            ),
            NormalTask(config, case.tool_frame, gain=TASK_GAIN),
            PositionTask(config, case.tool_frame, gain=TASK_GAIN),
            PostureTask(config, gain=POSTURE_GAIN),
        )  # fmt: skip

    def stack(self, levels: int = 4) -> list[Any]:
        """A priority stack of ``levels`` levels (1..6) over the same four tasks.

        1: all four tasks in one level; 2: chain | the rest; 3: chain | normal+position |
        posture; 4: the report's four levels; 5: the chain split into its position and rotation
        rows; 6: also the position task split into horizontal and vertical rows.
        """
        c, n, p, q = self.chain, self.normal, self.position, self.posture
        chain_p = TaskRows(c, [0, 1, 2], "chain_position")
        chain_r = TaskRows(c, [3, 4, 5], "chain_rotation")
        stacks: dict[int, list[Any]] = {
            1: [[c, n, p, q]],
            2: [c, [n, p, q]],
            3: [c, [n, p], q],
            4: [c, n, p, q],
            5: [chain_p, chain_r, n, p, q],
            6: [chain_p, chain_r, n, TaskRows(p, [0, 1], "position_xy"),
                TaskRows(p, [2], "position_z"), q],
        }  # fmt: skip
        return stacks[levels]


@dataclass
class WbcSetup:
    """One wbc controller on its own configuration, following the trajectory in closed loop."""

    config: Configuration
    controller: Controller
    tasks: ReportTasks
    trajectory: Trajectory
    q: NDArray[np.float64]
    t: float = 0.0

    def set_targets(self) -> None:
        position, velocity = self.trajectory.position(self.t)
        normal, angular_velocity = self.trajectory.normal(self.t)
        self.tasks.position.set_target(position, velocity)
        self.tasks.normal.set_target(normal, angular_velocity)


def timed_wbc_tick(setup: Any, dt: float = DT) -> tuple[float, float, Any]:
    """Targets (untimed), then the timed tick, kinematics and ``compute_velocity``; the setup
    moves on by ``dt``. Returns ``(tick s, kinematics s, TickResult)``. ``setup``: a
    :class:`WbcSetup`, or any object with its attributes (another commit's, see
    ``bench/against.py``)."""
    setup.set_targets()
    start = time.perf_counter()
    setup.config.update(setup.q)
    updated = time.perf_counter()
    result = setup.controller.compute_velocity(setup.config, dt)
    done = time.perf_counter()
    setup.q = setup.config.integrate(result.q_dot, dt)
    setup.t += dt
    return done - start, updated - start, result


def timed_pink_tick(setup: Any) -> float:
    """Targets (untimed), then the timed ``Configuration.update`` + ``solve_ik`` (s) of a
    :class:`PinkSetup`; it moves on by :data:`DT`."""
    setup.set_targets()
    start = time.perf_counter()
    setup.configuration.update(setup.q)
    velocity = setup.solve(setup.configuration, setup.tasks, DT, solver="proxqp")
    done = time.perf_counter()
    setup.advance(velocity)
    return done - start


def make_wbc(case: Case, solver: str = "qp", levels: int = 4) -> WbcSetup:
    """wbc's controller on ``case`` with the ``levels``-level stack (4: the report's)."""
    config = Configuration(case.model, case.q0)
    tasks = ReportTasks.make(case, config)
    controller = Controller(config, tasks.stack(levels), solver=solver)
    return WbcSetup(config, controller, tasks, make_trajectory(case), case.q0.copy())


#: Pink's weights: the report's priorities as a weighted sum (each level 10x the next).
PINK_COSTS = {"chain": 100.0, "normal": 10.0, "position": 1.0, "posture": 1e-2}


@dataclass
class PinkSetup:
    """Pink's weighted QP on the same robot, tasks, gains, limits and targets."""

    configuration: Any
    tasks: list[Any]
    normal: Any
    position: Any
    trajectory: Trajectory
    q: NDArray[np.float64]
    t: float = 0.0
    solve: Callable[..., NDArray[np.float64]] = field(default=lambda *a, **k: np.zeros(0))

    def set_targets(self) -> None:
        position, _ = self.trajectory.position(self.t)
        self.position.set_target(pin.SE3(np.eye(3), position))
        self.normal.set_target(pin.SE3(self.trajectory.rotation(self.t), position))

    def advance(self, velocity: NDArray[np.float64]) -> None:
        self.q = self.configuration.integrate(velocity, DT)
        self.t += DT


def make_pink(case: Case) -> PinkSetup:
    """The four tasks as pink tasks, solved by ``pink.solve_ik(..., solver="proxqp")``.

    Pink's task gain is the fraction of the error removed per step (``J dq = -gain e``), so
    wbc's velocity gains (20/s, posture 10/s) become ``gain * DT``. The closed chain is pink's
    ``RelativeFrameTask``; the normal task a ``FrameTask`` on the tool that weighs only the
    rotation about the tool's local y and z axes (x is the normal, as for :class:`wbc.NormalTask`);
    the position task a ``FrameTask`` that weighs only the position. Pink's default limits
    (configuration and velocity limits) apply.
    """
    import pink
    from pink.tasks import FrameTask, RelativeFrameTask
    from pink.tasks import PostureTask as PinkPostureTask

    configuration = pink.Configuration(case.model, case.model.createData(), case.q0)
    gain = TASK_GAIN * DT
    chain = RelativeFrameTask(
        case.hand_frame, case.tool_frame, position_cost=PINK_COSTS["chain"],
        orientation_cost=PINK_COSTS["chain"], gain=gain,
    )  # fmt: skip
    chain.set_target(case.grip)
    w = PINK_COSTS["normal"]
    normal = FrameTask(case.tool_frame, position_cost=0.0, orientation_cost=[0.0, w, w], gain=gain)
    position = FrameTask(
        case.tool_frame, position_cost=PINK_COSTS["position"], orientation_cost=0.0, gain=gain
    )
    posture = PinkPostureTask(cost=PINK_COSTS["posture"], gain=POSTURE_GAIN * DT)
    posture.set_target(case.q0)
    return PinkSetup(
        configuration, [chain, normal, position, posture], normal, position,
        make_trajectory(case), case.q0.copy(), solve=pink.solve_ik,
    )  # fmt: skip
