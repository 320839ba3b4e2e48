"""Each Franka generation's published limits as data, mapped onto the dual-arm model's 14
joints (the Panda's by default, the FR3's with its envelope)."""

from __future__ import annotations

import example_robot_data
import numpy as np
import pytest

from robots import (
    PANDA_JOINT_LIMITS,
    PANDA_RATE_MARGIN,
    franka_motion_limit,
    panda_joint_limits,
    panda_motion_limit,
)
from tests.test_makers import revolute_chain
from wbc import InvalidArgumentError, UnknownNameError
from wbc.limits import FR3

# Franka Control Interface docs, "Limits for Panda" (joint space), joints 1-7
TABLE = {
    "q_max": (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973),
    "q_min": (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973),
    "velocity": (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61),
    "acceleration": (15, 7.5, 10, 12.5, 15, 20, 20),
    "jerk": (7500, 3750, 5000, 6250, 7500, 10000, 10000),
}


@pytest.mark.parametrize("field", list(TABLE))
def test_the_data_matches_the_published_table(field):
    assert [joint.name for joint in PANDA_JOINT_LIMITS] == [f"panda_joint{i}" for i in range(1, 8)]
    assert tuple(getattr(joint, field) for joint in PANDA_JOINT_LIMITS) == TABLE[field]


def test_the_dual_panda_gets_the_table_twice_in_velocity_order(dual_panda):
    limits = panda_joint_limits(dual_panda.model)
    assert limits.size == dual_panda.model.nv == 14
    for field, values in TABLE.items():
        for arm in (dual_panda.left_joints, dual_panda.right_joints):
            np.testing.assert_array_equal(getattr(limits, field)[arm], values)
    model = dual_panda.model
    for joint_id in range(1, model.njoints):
        name = model.names[joint_id].split("_", 1)[1]  # left_/right_ stripped
        number = int(name.removeprefix("panda_joint"))
        index = model.joints[joint_id].idx_v
        assert limits.acceleration[index] == TABLE["acceleration"][number - 1]


def test_the_urdf_position_and_velocity_limits_are_the_table(dual_panda):
    urdf = example_robot_data.load("panda").model
    arm = [urdf.getJointId(f"panda_joint{i}") for i in range(1, 8)]
    q_index = [urdf.joints[j].idx_q for j in arm]
    v_index = [urdf.joints[j].idx_v for j in arm]
    np.testing.assert_array_equal(urdf.lowerPositionLimit[q_index], TABLE["q_min"])
    np.testing.assert_array_equal(urdf.upperPositionLimit[q_index], TABLE["q_max"])
    np.testing.assert_array_equal(urdf.velocityLimit[v_index], TABLE["velocity"])
    limits = panda_joint_limits(dual_panda.model)  # and the merged model kept them
    np.testing.assert_array_equal(dual_panda.model.lowerPositionLimit, limits.q_min)
    np.testing.assert_array_equal(dual_panda.model.upperPositionLimit, limits.q_max)
    np.testing.assert_array_equal(dual_panda.model.velocityLimit, limits.velocity)


def test_the_motion_limit_carries_the_table(dual_panda):
    limit = panda_motion_limit(dual_panda.model)
    np.testing.assert_array_equal(limit.limits.jerk[7:], TABLE["jerk"])
    assert np.all(limit.admitted_limits.velocity < limit.limits.velocity)


@pytest.mark.parametrize("margin", [PANDA_RATE_MARGIN, 0.0, 0.2], ids=lambda m: f"margin={m:g}")
def test_the_motion_limit_keeps_its_margin_below_the_published_limits(dual_panda, margin):
    """By default the admitted velocity, acceleration and jerk are 95% of the published ones
    (settable); the limit's own check still judges against the published limits."""
    published = panda_joint_limits(dual_panda.model)
    limit = (
        panda_motion_limit(dual_panda.model)
        if margin == PANDA_RATE_MARGIN
        else panda_motion_limit(dual_panda.model, rate_margin=margin)
    )
    admitted = limit.admitted_limits
    for name in ("velocity", "acceleration", "jerk"):
        np.testing.assert_allclose(
            getattr(admitted, name), (1.0 - margin) * getattr(published, name), rtol=1e-15
        )
    np.testing.assert_array_equal(limit.limits.acceleration, published.acceleration)
    assert PANDA_RATE_MARGIN == 0.05


def test_a_model_with_other_joints_is_rejected():
    urdf = example_robot_data.load("panda").model  # with its finger joints
    with pytest.raises(UnknownNameError, match="panda_finger_joint1"):
        panda_joint_limits(urdf)


def test_the_fr3_s_limits_go_onto_the_same_joints(dual_panda):
    """franka_motion_limit(model, "fr3"): the FR3's table and envelope on the dual-arm model's
    Panda-named joints, both arms, in velocity order; the home pose is inside them."""
    limit = franka_motion_limit(dual_panda.model, "fr3")
    fr3 = FR3.limits(revolute_chain([f"fr3_joint{k}" for k in range(1, 8)]))
    for name in ("q_min", "q_max", "velocity", "acceleration", "jerk"):
        np.testing.assert_array_equal(getattr(limit.limits, name), np.tile(getattr(fr3, name), 2))
    assert limit.envelope is not None
    np.testing.assert_array_equal(limit.envelope.q_upper[:7], limit.envelope.q_upper[7:])
    assert limit.envelope.q_upper[0] == 2.7501 and limit.envelope.deceleration[1] == 2.585
    zero = np.zeros(14)
    assert limit.admits(dual_panda.q_home, zero, zero, 0.001)
    assert panda_motion_limit(dual_panda.model).envelope is None


def test_an_unknown_robot_model_is_refused(dual_panda):
    with pytest.raises(InvalidArgumentError, match="valid models are: panda, fr3"):
        franka_motion_limit(dual_panda.model, "kuka")
