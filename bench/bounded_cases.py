"""The bench's bounded scenarios: cases where the velocity box binds and levels reach the QP.

* :func:`single_panda_case`: one Panda (example-robot-data, fingers locked: the 7 arm joints),
  position > orientation > posture, with a target out of reach, so the velocity limits saturate
  every tick; also built for pink (same tasks, gains, limits) and embodik (same robot and tasks,
  its prioritized velocity solver).
* :func:`random_bounded_problem`: random 4-level problems (14 variables, rows 6/2/3/14, box
  active, some rank-deficient), for wbc's reused solver and DAQP's prioritized mode.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from wbc import Configuration, Controller, PositionTask, PostureTask, RelativePoseTask, TaskRows
from wbc.limits import KinematicLimits, Limit, MotionLimit

HAND = "panda_hand"
POSITION_GAIN = 20.0
ORIENTATION_GAIN = 20.0
POSTURE_GAIN = 10.0
#: The out-of-reach target: 2 m in front of the base (the Panda reaches ~0.85 m).
FAR_TARGET = np.array([1.6, 0.6, 1.2])


def single_panda_model() -> tuple[pin.Model, NDArray[np.float64], str]:
    """example-robot-data's Panda with the fingers locked (7 velocities), its start ``q``, and
    the URDF path (for embodik)."""
    import example_robot_data

    robot = example_robot_data.load("panda")
    locked = [
        robot.model.getJointId(name) for name in ("panda_finger_joint1", "panda_finger_joint2")
    ]
    q0_full = np.array(robot.q0)
    model = pin.buildReducedModel(robot.model, locked, q0_full)
    q0 = np.array([0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8])
    return model, q0, str(robot.urdf) if hasattr(robot, "urdf") else ""


def single_panda_kinematic_limits(model: pin.Model) -> KinematicLimits:
    """The published Panda limits (``robots/panda_limits.py``) per velocity coordinate."""
    from robots.panda_limits import panda_joint_limits

    return panda_joint_limits(model, prefixes=())


def single_panda_motion_limit(model: pin.Model) -> MotionLimit:
    """A MotionLimit (position, velocity, acceleration, jerk) from the published Panda data."""
    return MotionLimit.from_limits(model, single_panda_kinematic_limits(model))


@dataclass
class SinglePanda:
    """wbc's controller on the single Panda, closed loop toward an out-of-reach target."""

    config: Configuration
    controller: Controller
    q: NDArray[np.float64]
    dt: float

    def step(self) -> Any:
        self.config.update(self.q)
        result = self.controller.compute_velocity(self.config, self.dt)
        self.q = self.config.integrate(result.q_dot, self.dt)
        return result


def make_single_panda(
    dt: float, limits: list[Limit] | None = None, singularity_band: float | None = None
) -> SinglePanda:
    """position > orientation > posture toward :data:`FAR_TARGET` (``limits``: the model's
    velocity and position limits when None; ``singularity_band``: the controller's, its
    default when None)."""
    model, q0, _ = single_panda_model()
    config = Configuration(model, q0)
    position = PositionTask(config, HAND, gain=POSITION_GAIN)
    position.set_target(FAR_TARGET)
    start = config.get_transform_frame_to_world(HAND)
    orientation = RelativePoseTask(
        config, HAND, "universe", target=pin.SE3(start.rotation, FAR_TARGET),
        gain=ORIENTATION_GAIN, name="pose",
    )  # fmt: skip
    stack = [position, TaskRows(orientation, [3, 4, 5], "orientation"),
             PostureTask(config, gain=POSTURE_GAIN)]  # fmt: skip
    controller = Controller(config, stack, limits=limits, singularity_band=singularity_band)
    return SinglePanda(config, controller, q0.copy(), dt)


@dataclass
class EmbodikPanda:
    """embodik's prioritized velocity solver on the same single Panda and tasks (position >
    orientation > posture toward :data:`FAR_TARGET`, the start's orientation and ``q0``)."""

    robot: Any
    solver: Any
    q: NDArray[np.float64]
    dt: float

    def command(self) -> NDArray[np.float64]:
        """The velocity command at ``q`` (what a tick costs: configuration update and solve)."""
        self.robot.update_configuration(self.q)
        return np.array(self.solver.solve_velocity(self.q).solution)

    def advance(self, velocity: NDArray[np.float64]) -> None:
        self.q = self.q + velocity * self.dt


def make_embodik_panda(dt: float) -> EmbodikPanda:
    """:class:`EmbodikPanda` from the start of :func:`make_single_panda`."""
    import embodik

    model, q0, urdf = single_panda_model()
    data = model.createData()
    pin.framesForwardKinematics(model, data, q0)
    rotation = np.array(data.oMf[model.getFrameId(HAND)].rotation)
    robot = embodik.RobotModel(urdf, [f"panda_joint{i}" for i in range(1, 8)])
    solver = embodik.KinematicsSolver(robot)
    solver.dt = dt
    tasks = [solver.add_frame_task("position", HAND, embodik.TaskType.FRAME_POSITION),
             solver.add_frame_task("orientation", HAND, embodik.TaskType.FRAME_ORIENTATION),
             solver.add_posture_task("posture")]  # fmt: skip
    for priority, task in enumerate(tasks):
        task.priority = priority
    tasks[0].set_target_position(FAR_TARGET)
    tasks[1].set_target_orientation(np.asfortranarray(rotation))
    tasks[2].set_target_configuration(q0)
    return EmbodikPanda(robot, solver, q0.copy(), dt)


def random_bounded_problem(
    rng: np.random.Generator, n: int = 14, rows: tuple[int, ...] = (6, 2, 3, 14)
) -> tuple[
    list[tuple[NDArray[np.float64], NDArray[np.float64]]], NDArray[np.float64], NDArray[np.float64]
]:
    """4 levels over ``n`` variables with ``rows`` rows, targets large enough that bounds bind;
    one level in three is rank deficient (a product of thin factors)."""
    levels = []
    for m in rows:
        if m == n:
            A = np.eye(n)
        elif rng.integers(3) == 0 and m > 1:
            rank = int(rng.integers(1, m))
            A = rng.normal(size=(m, rank)) @ rng.normal(size=(rank, n))
        else:
            A = rng.normal(size=(m, n))
        levels.append((A, rng.normal(size=m) * 3.0))
    lower = -rng.uniform(0.1, 1.0, size=n)
    upper = rng.uniform(0.1, 1.0, size=n)
    return levels, lower, upper
