"""The dual-Panda scene in MuJoCo, built in code from the same description as the Pinocchio model.

:func:`build_scene` reads example-robot-data's ``panda.urdf`` (the ``<visual>`` elements dropped,
MuJoCo reads no DAE; the ``package://`` mesh paths made absolute), so each arm keeps the URDF's
inertias, joint ranges and STL collision meshes. The fingers are locked (their joints removed, as
:func:`robots.load_dual_panda` locks them at 0). Both arms stand at ``robots.dual_panda``'s bases
with the prefixes ``left_`` / ``right_``, on the table box. The paddle is a disk fixed to the right
hand at the Pinocchio paddle frame (normal: the frame's x axis) and welded (a ``weld`` equality on
two sites) to the left hand at the closed chain's grip placement. The ball is a free sphere.

The ball touches the paddle disk when its centre reaches the paddle frame's plane: the disk's
front face sits one ball radius behind that plane. This is the setter's point-ball contact rule
(the kinematic world's): the planner puts the ball's centre at the paddle centre at the impact.

Collisions: the ball against the paddle, the table, the floor and both arms; nothing else (the
setter keeps the arms apart, and Pinocchio checks the clearance on the log). The ball's geom has a
contact ``gap``: MuJoCo reports what comes within it without a force
(:mod:`~experiments.mujoco.ball_contacts`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import example_robot_data
import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robots import DualPanda
from robots.dual_panda import (
    LEFT_BASE,
    PADDLE_MASS,
    PADDLE_THICKNESS,
    RIGHT_BASE,
    TABLE_CENTER,
    TABLE_SIZE,
)

from .ball_contacts import LOOKAHEAD_GAP
from .contact import BALL_MASS, BALL_RADIUS, ContactParameters
from .options import JointDynamics

#: The collision disk's depth (m) behind its front face: deeper than the ball ever sinks into
#: the soft contact (a thin disk would let the ball's centre pass its mid-plane and flip the
#: contact's normal). Only the ball collides with it.
PADDLE_COLLISION_DEPTH = 0.1
#: The normal physics step (s) and the servo's period (the Panda's 1 kHz); near the ball's
#: contacts the world steps at :data:`~experiments.mujoco.contact.CONTACT_STEP`.
PHYSICS_STEP = 0.001
PREFIXES = ("left_", "right_")
ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
#: The collision bits: the ball collides with every geom of the world, nothing else does.
_BALL_BITS, _WORLD_BITS = 1, 2


def panda_urdf_text() -> str:
    """example-robot-data's ``panda.urdf`` made loadable by MuJoCo (no visuals, absolute paths)."""
    root = Path(example_robot_data.getModelPath("panda_description/urdf/panda.urdf"))
    description = root / "panda_description"
    text = (description / "urdf" / "panda.urdf").read_text()
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.DOTALL)
    return text.replace("package://example-robot-data/robots/panda_description/", f"{description}/")


@dataclass(frozen=True)
class SceneIndex:
    """Addresses into the compiled model: the 14 arm joints in the Pinocchio model's order
    (``qpos``/``qvel`` addresses and their motors, (14,) each), the ball's free joint, and the
    named elements."""

    qpos: NDArray[np.intp]
    qvel: NDArray[np.intp]
    motors: NDArray[np.intp]
    ball_qpos: int
    ball_qvel: int
    ball_body: int
    ball_geom: int
    paddle_geom: int
    paddle_site: int
    hand_sites: tuple[int, int]
    weld: int


def _site_pose(placement: pin.SE3) -> tuple[list[float], list[float]]:
    quat = pin.Quaternion(placement.rotation)
    return list(placement.translation), [quat.w, quat.x, quat.y, quat.z]


def _add_site(body: mujoco.MjsBody, name: str, placement: pin.SE3) -> None:
    pos, quat = _site_pose(placement)
    body.add_site(name=name, pos=pos, quat=quat, size=[0.005, 0.005, 0.005])


def _arm_spec(
    prefix: str, robot: DualPanda, tau_max: NDArray[np.float64], joints: JointDynamics
) -> mujoco.MjSpec:
    """One Panda: fingers locked, collision geoms hit only by the ball, a site at the hand, a
    torque motor on each joint whose total torque (its command plus the gravity compensation,
    as the robot's own) is clamped to ``tau_max`` (7,) N.m, the joints' ``joints`` dynamics."""
    spec = mujoco.MjSpec.from_string(panda_urdf_text())
    for joint in list(spec.joints):
        if "finger" in joint.name:
            spec.delete(joint)
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = _WORLD_BITS, _BALL_BITS
    for body in spec.bodies:
        body.gravcomp = 1.0
    for name, limit in zip(ARM_JOINTS, tau_max, strict=True):
        joint = spec.joint(name)
        joint.actgravcomp = True
        joint.armature = joints.armature
        joint.damping = [joints.damping, 0.0, 0.0]  # linear damping only
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.actfrcrange = [-float(limit), float(limit)]
        motor = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        motor.set_to_motor()
    hand_name = robot.left_hand_frame.removeprefix(PREFIXES[0])
    hand = robot.model.frames[robot.model.getFrameId(prefix + hand_name)]
    _add_site(spec.body("panda_link7"), "hand", hand.placement)
    return spec


def _add_paddle(link7: mujoco.MjsBody, robot: DualPanda) -> None:
    """The paddle body at the paddle frame: its sites (centre, left grip) and the disk."""
    model = robot.model
    placement = model.frames[model.getFrameId(robot.paddle_frame)].placement
    pos, quat = _site_pose(placement)
    # the disk's axis along the paddle normal (x), its front face a ball radius behind the plane
    depth = BALL_RADIUS + 0.5 * PADDLE_COLLISION_DEPTH
    radius = robot.paddle_radius
    axial, transverse = 0.5 * radius**2, 0.25 * radius**2 + PADDLE_THICKNESS**2 / 12.0
    centre = BALL_RADIUS + 0.5 * PADDLE_THICKNESS  # the mass: a 1 cm disk behind the plane
    paddle = link7.add_body(
        name="paddle", pos=pos, quat=quat, mass=PADDLE_MASS, ipos=[-centre, 0.0, 0.0],
        inertia=[PADDLE_MASS * axial, PADDLE_MASS * transverse, PADDLE_MASS * transverse],
        gravcomp=1.0,
    )  # fmt: skip
    _add_site(paddle, "paddle", pin.SE3.Identity())
    _add_site(paddle, "paddle_grip", robot.grip_transform_paddle_to_left_hand)
    disk = pin.SE3(pin.rpy.rpyToMatrix(0.0, np.pi / 2, 0.0), np.array([-depth, 0.0, 0.0]))
    pos, quat = _site_pose(disk)
    paddle.add_geom(
        name="paddle_disk", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[radius, 0.5 * PADDLE_COLLISION_DEPTH, 0.0], pos=pos, quat=quat, mass=0.0,
        contype=_WORLD_BITS, conaffinity=_BALL_BITS, rgba=[0.85, 0.35, 0.1, 1.0],
    )  # fmt: skip


def build_scene(
    robot: DualPanda,
    gravity: float,
    contact: ContactParameters,
    tau_max: NDArray[np.float64],
    physics_step: float = PHYSICS_STEP,
    joints: JointDynamics | None = None,
) -> tuple[mujoco.MjModel, SceneIndex]:
    """Compile the scene for ``robot`` at gravity ``gravity`` (m/s^2 along -z), the ball's
    contacts with ``contact`` (solref/solimp, frictionless), the joints' torque limits
    ``tau_max`` (7,) N.m, the step ``physics_step`` (s) and the arm joints' armature and
    damping ``joints`` (default :class:`JointDynamics`)."""
    joints = joints or JointDynamics()
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.timestep = physics_step
    spec.option.gravity = [0.0, 0.0, -float(gravity)]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    world = spec.worldbody
    world.add_geom(
        name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.5 * s for s in TABLE_SIZE],
        pos=list(TABLE_CENTER), contype=_WORLD_BITS, conaffinity=_BALL_BITS,
    )  # fmt: skip
    world.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5.0, 5.0, 0.1],
        contype=_WORLD_BITS, conaffinity=_BALL_BITS,
    )  # fmt: skip
    for prefix, base in zip(PREFIXES, (LEFT_BASE, RIGHT_BASE), strict=True):
        frame = world.add_frame(pos=list(base))
        arm = _arm_spec(prefix, robot, tau_max, joints)
        frame.attach_body(arm.body("panda_link0"), prefix, "")
    _add_paddle(spec.body("right_panda_link7"), robot)
    ball = world.add_body(name="ball", pos=[0.0, 0.0, 3.0])
    ball.add_freejoint(name="ball")
    ball.add_geom(
        name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[BALL_RADIUS, 0, 0], mass=BALL_MASS,
        contype=_BALL_BITS, conaffinity=_WORLD_BITS, condim=1, priority=1, gap=LOOKAHEAD_GAP,
        solref=list(contact.solref), solimp=list(contact.solimp), rgba=[1.0, 0.55, 0.0, 1.0],
    )  # fmt: skip
    weld = spec.add_equality(
        name="grip", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_SITE,
        name1="paddle_grip", name2="left_hand",
    )  # fmt: skip
    weld.solref = [2.0 * physics_step, 1.0]
    model = spec.compile()
    return model, _index(model)


def _index(model: mujoco.MjModel) -> SceneIndex:
    joint = model.joint
    names = [prefix + name for prefix in PREFIXES for name in ARM_JOINTS]
    return SceneIndex(
        qpos=np.array([joint(n).qposadr[0] for n in names], dtype=np.intp),
        qvel=np.array([joint(n).dofadr[0] for n in names], dtype=np.intp),
        motors=np.array([model.actuator(n).id for n in names], dtype=np.intp),
        ball_qpos=int(joint("ball").qposadr[0]),
        ball_qvel=int(joint("ball").dofadr[0]),
        ball_body=model.body("ball").id,
        ball_geom=model.geom("ball").id,
        paddle_geom=model.geom("paddle_disk").id,
        paddle_site=model.site("paddle").id,
        hand_sites=(model.site("left_hand").id, model.site("right_hand").id),
        weld=model.equality("grip").id,
    )
