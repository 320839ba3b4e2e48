"""The merged dual-Panda model: joints, base placements, paddle frame, grip, home, geometry."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from robots import load_dual_panda
from robots.dual_panda import ORIGINAL_START_LEFT, ORIGINAL_START_RIGHT
from tests.helpers import random_configuration
from wbc import Configuration, InvalidArgumentError, UnknownNameError

#: The facts file's start configuration, arm 1 then arm 2 (rad).
FACTS_START = np.concatenate(
    [
        [1.83440752, -0.92643959, -0.18857625, -2.16194522, 0.18794602, 2.79983044, 0.45735174],
        [-1.41122959, -0.91086732, -0.13188468, -2.15150518, 0.38338125, 2.7772215, 0.31997865],
    ]
)


@pytest.fixture(scope="module")
def large_paddle():
    """The original program's radius (0.25 m)."""
    return load_dual_panda(paddle_radius=0.25)


def chain_error(robot, q):
    """Pose error (m, rad) of the left hand against its grip in the paddle frame, computed here
    from the frame placements (not through the library's task)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    paddle = data.oMf[robot.model.getFrameId(robot.paddle_frame)]
    left = data.oMf[robot.model.getFrameId(robot.left_hand_frame)]
    mismatch = robot.grip_transform_paddle_to_left_hand.actInv(paddle.actInv(left))
    rotation_error = float(np.linalg.norm(pin.log3(mismatch.rotation)))
    return float(np.linalg.norm(mismatch.translation)), rotation_error


def test_fourteen_joints_without_fingers(dual_panda):
    model = dual_panda.model
    assert (model.nq, model.nv) == (14, 14)
    assert model.njoints == 15  # the universe and 14 revolute joints
    names = list(model.names)[1:]
    assert names == [f"left_panda_joint{i}" for i in range(1, 8)] + [
        f"right_panda_joint{i}" for i in range(1, 8)
    ]
    assert not any("finger" in name for name in model.names)
    assert all(joint.nq == 1 and joint.nv == 1 for joint in model.joints[1:])
    assert dual_panda.left_joints == slice(0, 7) and dual_panda.right_joints == slice(7, 14)
    # arm 1's joints move only arm 1's frames
    data = model.createData()
    pin.computeJointJacobians(model, data, dual_panda.q_home)
    right_hand = pin.getFrameJacobian(
        model, data, model.getFrameId(dual_panda.right_hand_frame), pin.LOCAL_WORLD_ALIGNED
    )
    left_hand = pin.getFrameJacobian(
        model, data, model.getFrameId(dual_panda.left_hand_frame), pin.LOCAL_WORLD_ALIGNED
    )
    assert np.all(right_hand[:, :7] == 0.0) and np.all(left_hand[:, 7:] == 0.0)


@pytest.mark.parametrize(
    ("prefix", "base"), [("left_", (0.0, -0.5, 1.0)), ("right_", (0.0, 0.5, 1.0))]
)
def test_base_placements(dual_panda, rng, prefix, base):
    model = dual_panda.model
    data = model.createData()
    link0 = model.getFrameId(prefix + "panda_link0")
    first_joint = model.getJointId(prefix + "panda_joint1")
    assert model.frames[link0].parentJoint == 0  # fixed to the world
    assert model.parents[first_joint] == 0
    for q in (dual_panda.q_home, random_configuration(dual_panda, rng)):
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(data.oMf[link0].translation, base, atol=1e-12)
        np.testing.assert_allclose(data.oMf[link0].rotation, np.eye(3), atol=1e-12)
    # joint 1 sits 0.333 m above link0 (the Panda's own offset), in the same axes
    np.testing.assert_allclose(
        model.jointPlacements[first_joint].translation, np.add(base, (0.0, 0.0, 0.333)), atol=1e-9
    )


def test_paddle_radius_parameter(dual_panda, large_paddle):
    assert dual_panda.paddle_radius == 0.15
    assert large_paddle.paddle_radius == 0.25
    for robot in (dual_panda, large_paddle):
        disk = robot.visual_model.geometryObjects[robot.visual_model.getGeometryId("paddle_disk")]
        assert isinstance(disk.geometry, coal.Cylinder)
        assert disk.geometry.radius == pytest.approx(robot.paddle_radius)


@pytest.mark.parametrize("robot_name", ["dual_panda", "large_paddle"])
def test_paddle_frame_and_disk_normal(request, rng, robot_name):
    robot = request.getfixturevalue(robot_name)
    model = robot.model
    data = model.createData()
    visual_data = pin.GeometryData(robot.visual_model)
    paddle = model.getFrameId(robot.paddle_frame)
    hand = model.getFrameId(robot.right_hand_frame)
    disk_id = robot.visual_model.getGeometryId("paddle_disk")
    assert model.frames[paddle].parentJoint == model.getJointId("right_panda_joint7")
    r = robot.paddle_radius
    for q in [robot.q_home] + [random_configuration(robot, rng) for _ in range(10)]:
        pin.framesForwardKinematics(model, data, q)
        hand_placement = data.oMf[hand]
        paddle_placement = data.oMf[paddle]
        # the hand frame moved by r along its own z (approach) axis, same axes
        np.testing.assert_allclose(
            paddle_placement.translation,
            hand_placement.translation + r * hand_placement.rotation[:, 2],
            atol=1e-12,
        )
        np.testing.assert_allclose(paddle_placement.rotation, hand_placement.rotation, atol=1e-12)
        # the disk (a cylinder along its z) is centred on the paddle frame, axis = paddle x
        pin.updateGeometryPlacements(model, data, robot.visual_model, visual_data, q)
        disk = visual_data.oMg[disk_id]
        np.testing.assert_allclose(disk.translation, paddle_placement.translation, atol=1e-12)
        np.testing.assert_allclose(
            np.abs(disk.rotation[:, 2] @ paddle_placement.rotation[:, 0]), 1.0, atol=1e-12
        )
    # the normal task's default axis is the paddle's x: at home the paddle faces up
    config = Configuration(model, robot.q_home)
    assert config.get_transform_frame_to_world(robot.paddle_frame).rotation[2, 0] > 0.99


def test_left_hand_grip(dual_panda, large_paddle):
    for robot in (dual_panda, large_paddle):
        grip = robot.grip_transform_paddle_to_left_hand
        np.testing.assert_allclose(grip.translation, (0.0, 0.0, robot.paddle_radius), atol=1e-15)
        rot_x_pi = np.diag([1.0, -1.0, -1.0])
        np.testing.assert_allclose(grip.rotation, rot_x_pi, atol=1e-12)
        # both approach axes point at the paddle centre: the left hand's z is the paddle's -z
        np.testing.assert_allclose(grip.rotation[:, 2], (0.0, 0.0, -1.0), atol=1e-12)
        assert robot.left_hand_frame == "left_panda_hand_tcp"
        assert robot.right_hand_frame == "right_panda_hand_tcp"


def test_grip_rotation_parameter():
    # the report's printed Rot_x(pi/2): a different but valid grip (chain closed to tolerance)
    rot_x_half_pi = pin.rpy.rpyToMatrix(np.pi / 2, 0.0, 0.0)
    robot = load_dual_panda(grip_rotation=rot_x_half_pi)
    np.testing.assert_allclose(robot.grip_transform_paddle_to_left_hand.rotation, rot_x_half_pi)
    position, rotation = chain_error(robot, robot.q_home)
    assert position < 1e-6 and rotation < 1e-6


@pytest.mark.parametrize("robot_name", ["dual_panda", "large_paddle"])
def test_home_closes_the_chain_inside_the_limits(request, robot_name):
    robot = request.getfixturevalue(robot_name)
    q_home = robot.q_home
    assert q_home.shape == (14,) and np.all(np.isfinite(q_home))
    assert np.all(q_home >= robot.model.lowerPositionLimit)
    assert np.all(q_home <= robot.model.upperPositionLimit)
    position, rotation = chain_error(robot, q_home)
    assert position < 1e-6 and rotation < 1e-6
    # ... which the original start values do not, on this model
    position, rotation = chain_error(robot, robot.q_original_start)
    assert max(position, rotation) > 1e-3


def test_home_is_found_from_the_original_start(dual_panda):
    np.testing.assert_array_equal(dual_panda.q_original_start, FACTS_START)
    np.testing.assert_array_equal(
        np.concatenate([ORIGINAL_START_LEFT, ORIGINAL_START_RIGHT]), FACTS_START
    )
    assert np.max(np.abs(dual_panda.q_home - FACTS_START)) < 0.05
    assert not np.array_equal(dual_panda.q_home, FACTS_START)


def test_table_and_paddle_geometry(dual_panda):
    for geometry_model in (dual_panda.visual_model, dual_panda.collision_model):
        names = [geometry.name for geometry in geometry_model.geometryObjects]
        assert "paddle_disk" in names and "table" in names
        assert any(name.startswith("left_panda_link") for name in names)
        assert any(name.startswith("right_panda_link") for name in names)
        table = geometry_model.geometryObjects[geometry_model.getGeometryId("table")]
        assert isinstance(table.geometry, coal.Box)
        np.testing.assert_allclose(2.0 * table.geometry.halfSide, (1.0, 2.0, 1.0))
        assert table.parentJoint == 0
        np.testing.assert_allclose(table.placement.translation, (0.0, 0.0, 0.5))
        np.testing.assert_allclose(table.placement.rotation, np.eye(3))
    # the table's top face is z = 1: the arms stand on it
    data = dual_panda.model.createData()
    pin.framesForwardKinematics(dual_panda.model, data, dual_panda.q_home)
    for prefix in ("left_", "right_"):
        link0 = data.oMf[dual_panda.model.getFrameId(prefix + "panda_link0")]
        assert link0.translation[2] == pytest.approx(0.5 + 0.5)


@pytest.mark.parametrize("radius", [0.0, -0.15, np.nan, np.inf])
def test_invalid_radius(radius):
    with pytest.raises(InvalidArgumentError, match="paddle_radius"):
        load_dual_panda(paddle_radius=radius)


def test_unknown_hand_frame():
    with pytest.raises(UnknownNameError) as caught:
        load_dual_panda(hand_frame="panda_link8_tip")
    message = str(caught.value)
    assert "panda_link8_tip" in message
    assert "panda_hand_tcp" in message and "panda_hand" in message


@pytest.mark.parametrize(
    "rotation",
    [np.eye(2), 2.0 * np.eye(3), np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])],
    ids=["2x2", "scaled", "sheared"],
)
def test_invalid_grip_rotation(rotation):
    with pytest.raises(InvalidArgumentError, match="grip_rotation"):
        load_dual_panda(grip_rotation=rotation)
