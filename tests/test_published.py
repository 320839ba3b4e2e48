"""Published joint limits mapped by joint name onto a model's velocity coordinates."""

from __future__ import annotations

import math

import example_robot_data
import numpy as np
import pytest

from wbc import InvalidArgumentError, MotionLimit, UnknownNameError
from wbc.limits import JointLimit, published_limits, published_motion_limit

UR5_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
              "wrist_2_joint", "wrist_3_joint")  # fmt: skip


def table(scale: float = 1.0) -> tuple[JointLimit, ...]:
    """A made-up table for the tests: joint k gets limits growing with k."""
    return tuple(
        JointLimit(name, -3.0 - k, 3.0 + k, scale * (1.0 + k), 5.0 + k, 200.0 + k)
        for k, name in enumerate(reversed(UR5_JOINTS))  # not in the model's order
    )


@pytest.fixture(scope="module")
def ur5():
    return example_robot_data.load("ur5").model


def test_rows_follow_the_model_velocity_order(ur5):
    limits = published_limits(ur5, table())
    by_name = {joint.name: joint for joint in table()}
    for joint_id in range(1, ur5.njoints):
        row = by_name[ur5.names[joint_id]]
        index = ur5.joints[joint_id].idx_v
        got = [
            getattr(limits, f)[index]
            for f in ("q_min", "q_max", "velocity", "acceleration", "jerk")
        ]
        assert got == [row.q_min, row.q_max, row.velocity, row.acceleration, row.jerk]


def test_prefixes_are_removed_and_the_motion_limit_keeps_the_values(ur5):
    prefixed = ur5.copy()
    for joint_id in range(1, prefixed.njoints):
        prefixed.names[joint_id] = "a_" + prefixed.names[joint_id]
    limits = published_limits(prefixed, table(), prefixes=("a_",))
    np.testing.assert_array_equal(limits.velocity, published_limits(ur5, table()).velocity)
    motion = published_motion_limit(prefixed, table(), ("a_",), rate_margin=0.01)
    assert isinstance(motion, MotionLimit)
    np.testing.assert_array_equal(motion.limits.jerk, limits.jerk)
    np.testing.assert_allclose(motion.admitted_limits.jerk, 0.99 * limits.jerk)


def test_unknown_joint_names_the_table(ur5):
    with pytest.raises(
        UnknownNameError, match=r"unknown UR5 joint 'elbow_joint'.*shoulder_pan_joint"
    ):
        published_limits(ur5, [row for row in table() if row.name != "elbow_joint"], robot="UR5")


@pytest.mark.parametrize(
    ("row", "message"),
    [
        (("j", -1.0, 1.0, 0.0, 1.0, 1.0), "finite and > 0"),
        (("j", -1.0, 1.0, math.inf, 1.0, 1.0), "finite and > 0"),
        (("j", 1.0, -1.0, 1.0, 1.0, 1.0), "q_min < q_max"),
        (("j", math.nan, 1.0, 1.0, 1.0, 1.0), "q_min < q_max"),
    ],
    ids=["zero-velocity", "infinite-velocity", "reversed-range", "nan-position"],
)
def test_bad_rows_are_refused(row, message):
    with pytest.raises(InvalidArgumentError, match=message):
        JointLimit(*row)


def test_a_repeated_joint_is_refused(ur5):
    with pytest.raises(InvalidArgumentError, match="names a joint twice"):
        published_limits(ur5, table() + table()[:1])
