"""The makers' published tables (wbc.limits.makers): the numbers as published, mapped onto a
model by joint name, and a MotionLimit only where acceleration and jerk are published."""

from __future__ import annotations

import math

import example_robot_data
import numpy as np
import pinocchio as pin
import pytest

from wbc import InvalidArgumentError, UnknownNameError
from wbc.limits import FR3, PANDA, UR5E, PublishedTable

#: Franka FCI docs, "Limits for Franka Research 3", joint space (rad, rad/s, rad/s^2, rad/s^3).
FR3_PUBLISHED = {
    "q_max": (2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159),
    "q_min": (-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159),
    "velocity": (2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26),
    "acceleration": (10.0,) * 7,
    "jerk": (5000.0,) * 7,
}


def revolute_chain(names: list[str]) -> pin.Model:
    """A chain of revolute joints with the given names (no limits of its own)."""
    model, parent = pin.Model(), 0
    for name in names:
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3.Identity(), name)
    return model


@pytest.mark.parametrize("table", [PANDA, FR3, UR5E], ids=lambda t: t.robot)
def test_every_table_cites_its_source(table: PublishedTable):
    assert table.source and table.url.startswith("https://")
    assert len({joint.name for joint in table.joints}) == len(table.joints) in (6, 7)


def test_fr3_is_the_published_table():
    for field, values in FR3_PUBLISHED.items():
        assert tuple(getattr(joint, field) for joint in FR3.joints) == values, field
    limits = FR3.limits(revolute_chain([f"fr3_joint{k}" for k in range(1, 8)]))
    np.testing.assert_array_equal(limits.q_min, FR3_PUBLISHED["q_min"])


def test_panda_maps_onto_example_robot_data_by_name():
    panda = example_robot_data.load("panda")
    fingers = [panda.model.getJointId(f"panda_finger_joint{i}") for i in (1, 2)]
    model = pin.buildReducedModel(panda.model, fingers, panda.q0)
    limits = PANDA.limits(model)
    # the URDF carries the same position and velocity limits
    np.testing.assert_allclose(limits.q_min, model.lowerPositionLimit, atol=1e-4)
    np.testing.assert_allclose(limits.velocity, model.velocityLimit, atol=1e-9)
    assert PANDA.motion_limit(model, rate_margin=0.05).limits.jerk[0] == 7500.0
    with pytest.raises(UnknownNameError, match="unknown Panda joint 'panda_finger_joint1'"):
        PANDA.limits(panda.model)


def test_ur5e_publishes_range_and_speed_only():
    model = example_robot_data.load("ur5").model  # the same joint names as UR's URDF
    limits = UR5E.limits(model)
    np.testing.assert_allclose(limits.q_max, 2.0 * math.pi)
    np.testing.assert_allclose(limits.velocity, math.pi)
    assert np.isinf(limits.acceleration).all() and np.isinf(limits.jerk).all()
    with pytest.raises(InvalidArgumentError, match="publishes no acceleration or jerk limit"):
        UR5E.motion_limit(model)


def test_prefixes_map_a_two_arm_model():
    model = revolute_chain([f"{side}fr3_joint{k}" for side in ("l_", "r_") for k in range(1, 8)])
    limits = FR3.limits(model, prefixes=("l_", "r_"))
    np.testing.assert_array_equal(limits.velocity, FR3_PUBLISHED["velocity"] * 2)


#: The FR3's robot URDF as libfranka 0.21 ships it for its tests (test/fr3.urdf): per joint
#: <limit lower upper> and <position_based_velocity_limits velocity_offset deceleration_limit>.
FR3_URDF_ENVELOPE = (
    (-2.750100, 2.75010, 0.30, 6.0),
    (-1.791800, 1.79180, 0.20, 2.585),
    (-2.906500, 2.90650, 0.20, 3.50),
    (-3.048100, -0.1458, 0.30, 4.00),
    (-2.810100, 2.81010, 0.35, 17.0),
    (0.54092, 4.52050, 0.35, 5.5),
    (-3.019600, 3.01960, 0.35, 17.0),
)


def test_the_fr3_envelope_is_the_robot_urdf_s():
    rows = tuple((j.q_lower, j.q_upper, j.velocity_offset, j.deceleration) for j in FR3.envelope)
    assert rows == FR3_URDF_ENVELOPE
    assert [j.name for j in FR3.envelope] == [j.name for j in FR3.joints]
    assert "joint_velocity_limits.h" in FR3.envelope_source
    assert (
        PANDA.envelope == () and PANDA.velocity_envelope(revolute_chain(["panda_joint1"])) is None
    )


def test_renamed_moves_a_table_onto_other_joint_names():
    table = FR3.renamed("fr3_", "panda_")
    model = revolute_chain([f"panda_joint{k}" for k in range(1, 8)])
    np.testing.assert_array_equal(table.limits(model).q_max, FR3_PUBLISHED["q_max"])
    envelope = table.velocity_envelope(model)
    assert envelope is not None and envelope.q_upper[3] == -0.1458
    with pytest.raises(InvalidArgumentError, match="does not start with 'ur_'"):
        FR3.renamed("ur_", "x_")
