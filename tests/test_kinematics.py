"""The frame Jacobians of wbc.kinematics against Pinocchio's, and each joint's support columns."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc import Configuration
from wbc.kinematics import frame_jacobian, joint_supports


def test_joint_supports_are_the_nonzero_columns_of_each_joint_jacobian(dual_panda):
    humanoid = pin.buildSampleModelHumanoidRandom()  # a free flyer: joints of nv 6 too
    bounds = -np.ones(humanoid.nq), np.ones(humanoid.nq)
    cases = [
        (dual_panda.model, dual_panda.q_home),
        (humanoid, pin.randomConfiguration(humanoid, *bounds)),
    ]
    for robot_model, q in cases:
        data = robot_model.createData()
        pin.computeJointJacobians(robot_model, data, q)
        support = joint_supports(robot_model)
        assert support.shape == (robot_model.njoints, robot_model.nv) and not support[0].any()
        for joint in range(1, robot_model.njoints):
            jacobian = pin.getJointJacobian(robot_model, data, joint, pin.ReferenceFrame.WORLD)
            nonzero = np.abs(jacobian).max(axis=0) > 0.0
            assert not (nonzero & ~support[joint]).any()
            np.testing.assert_array_equal(
                np.where(support[joint], data.J, 0.0), jacobian, err_msg=str(joint)
            )


def _models(dual_panda):
    humanoid = pin.buildSampleModelHumanoidRandom()  # free flyer, spherical-free, nv 6 joints
    single = pin.Model()  # one revolute joint: Pinocchio's data.J is (6,) for nv = 1
    joint = single.addJoint(0, pin.JointModelRY(), pin.SE3.Random(), "joint")
    single.addJointFrame(joint)
    single.addFrame(pin.Frame("tip", joint, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    return {"dual_panda": dual_panda.model, "humanoid": humanoid, "single_joint": single}


@pytest.mark.parametrize("name", ["dual_panda", "humanoid", "single_joint"])
def test_every_frame_jacobian_equals_pinocchios_bit_for_bit(dual_panda, rng, name):
    model = _models(dual_panda)[name]
    bounds = -np.ones(model.nq), np.ones(model.nq)
    config = Configuration(model)
    for _ in range(3):
        config.update(pin.randomConfiguration(model, *bounds))
        for frame in range(model.nframes):
            reference = pin.getFrameJacobian(
                model, config.data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            ).reshape(6, model.nv)  # Pinocchio gives (6,) for nv = 1; the library (6, 1)
            computed = frame_jacobian(
                config.joint_jacobians, config.frame_placements[frame], config.frame_support(frame)
            )
            np.testing.assert_array_equal(computed, reference, err_msg=model.frames[frame].name)
            np.testing.assert_array_equal(config.get_frame_jacobian(frame), reference)


def test_the_joint_jacobians_are_a_read_only_view_that_follows_every_update(dual_panda, rng):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    view = config.joint_jacobians
    assert view.shape == (6, config.nv) and not view.flags.writeable
    config.update(dual_panda.q_home + rng.uniform(-0.3, 0.3, config.nv))
    assert config.joint_jacobians is view
    np.testing.assert_array_equal(view, config.data.J)
