"""Two Franka Pandas (example-robot-data) on a table, holding one paddle disk with both hands.

World frame: the centre of the table's bottom face. Arm 1 ("left") stands at (0, -0.5, 1), arm 2
("right") at (0, 0.5, 1), both on the table top. The paddle frame sits on arm 2's hand: the hand
frame moved by the paddle radius along the hand's approach (z) axis; the disk's normal is the
paddle frame's x axis, so the disk lies in the frame's y-z plane. Arm 1's hand holds the opposite
rim: its target placement in the paddle frame is ``p = (0, 0, r)`` and a rotation ``Rot_x(pi)`` by
default, so both hands' approach axes point at the paddle centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import example_robot_data
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from wbc import (
    Configuration,
    Controller,
    InvalidArgumentError,
    PostureTask,
    RelativePoseTask,
    UnknownNameError,
)
from wbc.models import Arm, HeldObject, ObjectShape, compose_dual_arm
from wbc.validation import as_positive

#: The original program's start configuration (rad), arm 1 then arm 2 (facts file).
ORIGINAL_START_LEFT = (
    1.83440752,
    -0.92643959,
    -0.18857625,
    -2.16194522,
    0.18794602,
    2.79983044,
    0.45735174,
)
ORIGINAL_START_RIGHT = (
    -1.41122959,
    -0.91086732,
    -0.13188468,
    -2.15150518,
    0.38338125,
    2.7772215,
    0.31997865,
)
LEFT_BASE = (0.0, -0.5, 1.0)
RIGHT_BASE = (0.0, 0.5, 1.0)
TABLE_SIZE = (1.0, 2.0, 1.0)
TABLE_CENTER = (0.0, 0.0, 0.5)
PADDLE_THICKNESS = 0.01
#: The paddle disk's mass (kg): the MuJoCo scene's body, and each arm's load (half each) on a pair.
PADDLE_MASS = 0.5
HAND_FRAMES = ("panda_hand_tcp", "panda_hand")


@dataclass(frozen=True)
class DualPanda:
    """The merged 14-DOF robot and its named frames.

    Attributes
    ----------
    model, visual_model, collision_model:
        Pinocchio model (nq = nv = 14: arm 1's joints 0-6, arm 2's 7-13) and geometry models
        (both arms' meshes, the paddle disk ``"paddle_disk"``, the table box ``"table"``).
    q_home:
        Start configuration (14,) that satisfies the closed chain, found by :mod:`wbc`.
    q_original_start:
        The original program's start values (14,); they need not close the chain on this model.
    grip_transform_paddle_to_left_hand:
        Desired placement of the left hand frame in the paddle frame (the closed chain's target).
    """

    model: pin.Model
    visual_model: pin.GeometryModel
    collision_model: pin.GeometryModel
    q_home: NDArray[np.float64]
    q_original_start: NDArray[np.float64]
    paddle_radius: float
    left_hand_frame: str
    right_hand_frame: str
    paddle_frame: str
    grip_transform_paddle_to_left_hand: pin.SE3

    @property
    def left_joints(self) -> slice:
        """Velocity indices of arm 1 (left)."""
        return slice(0, 7)

    @property
    def right_joints(self) -> slice:
        """Velocity indices of arm 2 (right)."""
        return slice(7, 14)

    def make_closed_chain_task(self, config: Configuration, gain: float = 20.0) -> RelativePoseTask:
        """The primary task: left hand held at its grip placement in the paddle frame."""
        return RelativePoseTask(
            config, self.left_hand_frame, self.paddle_frame,
            target=self.grip_transform_paddle_to_left_hand, gain=gain, name="closed_chain",
        )  # fmt: skip


def _panda() -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel, str]:
    """One Panda with its fingers locked open at 0 (model, visual, collision) and its SRDF."""
    robot, _, _, srdf = example_robot_data.load_full("panda")
    model = robot.model
    finger_joints = [model.getJointId(name) for name in model.names if "finger" in name]
    reduced, (visual, collision) = pin.buildReducedModel(
        model, [robot.visual_model, robot.collision_model], finger_joints, pin.neutral(model)
    )
    return reduced, visual, collision, srdf


def _panda_arms() -> tuple[Arm, Arm]:
    """The left and right Pandas, standing at their bases; each arm's own collision pairs come
    from its SRDF. The URDF (with its meshes, ~1.2 s) is read once for both: the composition
    takes each arm from its own prefixed copy."""
    model, visual, collision, srdf = _panda()
    return tuple(  # type: ignore[return-value]
        Arm(model, collision, prefix, pin.SE3(np.eye(3), np.array(base)), visual, srdf)
        for prefix, base in (("left_", LEFT_BASE), ("right_", RIGHT_BASE))
    )


def load_dual_panda(
    paddle_radius: float = 0.15,
    grip_rotation: ArrayLike | None = None,
    hand_frame: str = "panda_hand_tcp",
    home_tolerance: float = 1e-9,
) -> DualPanda:
    """Build the dual-arm Panda with its paddle and table; see the module docstring.

    The arms and the paddle are composed by :func:`wbc.models.compose_dual_arm`, with each
    arm's own pairs and the pairs between the arms (the setter's pairs are chosen in
    :mod:`robots.collision`).

    Parameters
    ----------
    paddle_radius:
        Paddle disk radius (m), > 0: 0.15 as in the report (the original program used 0.25).
    grip_rotation:
        Rotation (3, 3) of the left hand frame in the paddle frame; ``Rot_x(pi)`` by default
        (the original program's value; the report prints ``Rot_x(pi/2)``).
    hand_frame:
        Which Panda frame is the "hand": ``"panda_hand_tcp"`` (between the fingertips, where a
        grip holds the rim; default) or ``"panda_hand"`` (the hand's base).
    home_tolerance:
        Closed-chain error (m and rad) that ``q_home`` must reach.
    """
    paddle_radius = as_positive(paddle_radius, "paddle_radius")
    if hand_frame not in HAND_FRAMES:
        raise UnknownNameError("hand frame", hand_frame, HAND_FRAMES)
    rotation = (
        pin.rpy.rpyToMatrix(np.pi, 0.0, 0.0)
        if grip_rotation is None
        else np.asarray(grip_rotation, dtype=float)
    )
    if rotation.shape != (3, 3) or not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-9):
        raise InvalidArgumentError("grip_rotation must be a 3x3 rotation matrix")

    disk = ObjectShape(
        "paddle_disk", coal.Cylinder(paddle_radius, PADDLE_THICKNESS),
        pin.SE3(pin.rpy.rpyToMatrix(0.0, np.pi / 2, 0.0), np.zeros(3)), (0.85, 0.35, 0.1, 1.0),
    )  # fmt: skip
    paddle = HeldObject(
        "paddle", fixed_to="right_" + hand_frame, held_by="left_" + hand_frame,
        placement=pin.SE3(np.eye(3), np.array([0.0, 0.0, paddle_radius])),
        grip=pin.SE3(rotation, np.array([0.0, 0.0, paddle_radius])), shapes=(disk,),
    )  # fmt: skip
    arms = compose_dual_arm(
        *_panda_arms(), paddle,
        pair_kinds=("self", "between"),
    )  # fmt: skip
    model, visual, collision = arms.model, arms.visual_model, arms.collision_model
    if visual is None:  # the Panda arms have visual models, so the composition keeps one
        raise InvalidArgumentError("the composed Panda lost its visual model")
    for geometry_model in (visual, collision):
        table = pin.GeometryObject(
            "table", 0, 0, pin.SE3(np.eye(3), np.array(TABLE_CENTER)), coal.Box(*TABLE_SIZE)
        )
        table.meshColor = np.array((0.55, 0.45, 0.35, 1.0))
        geometry_model.addGeometryObject(table)

    q_start = np.concatenate([ORIGINAL_START_LEFT, ORIGINAL_START_RIGHT])
    robot = DualPanda(
        model=model,
        visual_model=visual,
        collision_model=collision,
        q_home=q_start,
        q_original_start=q_start.copy(),
        paddle_radius=float(paddle_radius),
        left_hand_frame="left_" + hand_frame,
        right_hand_frame="right_" + hand_frame,
        paddle_frame="paddle",
        grip_transform_paddle_to_left_hand=paddle.grip,
    )
    q_home = converge_home(robot, q_start, tolerance=home_tolerance)
    return DualPanda(**{**robot.__dict__, "q_home": q_home})


def converge_home(
    robot: DualPanda,
    q_start: ArrayLike,
    tolerance: float = 1e-9,
    dt: float = 0.01,
    max_steps: int = 3000,
) -> NDArray[np.float64]:
    """Close the chain from ``q_start`` with wbc's own hierarchy; return the configuration.

    Two levels, solved with joint-limit bounds: the closed chain (exact), then a posture pull
    towards ``q_start``, so the result stays as close to the start values as the chain allows.
    """
    config = Configuration(robot.model, q_start)
    chain = robot.make_closed_chain_task(config)
    posture = PostureTask(config, gain=1.0)
    controller = Controller(config, [chain, posture], solver="qp")
    for _ in range(max_steps):
        error = chain.compute_error(config)
        if np.max(np.abs(error)) < tolerance:
            return np.array(config.q)
        result = controller.compute_velocity(config, dt)
        config.update(config.integrate(result.q_dot, dt))
    raise InvalidArgumentError(
        f"the closed chain did not converge from q_start within {max_steps} steps "
        f"(error {np.max(np.abs(chain.compute_error(config))):.2e}); is the grip reachable?"
    )
