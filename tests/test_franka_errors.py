"""StopReason from libfranka's real message texts: the bracketed error list, not the words
("motion aborted by reflex!" is in every abort)."""

from __future__ import annotations

import pytest

from experiments.franka.errors import RobotStoppedError, StopReason, error_names

#: Messages as libfranka writes them: its ``createControlException`` (``Move command aborted:
#: motion aborted by reflex!`` and the bracketed ``Errors`` list), as quoted in its
#: troubleshooting pages and issues, and as pylibfranka 0.21.3 raised them against franka-sim
#: here (the two-name list); NetworkException's texts from libfranka's network.cpp.
REAL_MESSAGES = [
    ('libfranka: Move command aborted: motion aborted by reflex! '
     '["communication_constraints_violation"]', StopReason.COMMUNICATION,
     ("communication_constraints_violation",)),
    ('libfranka: Move command aborted: motion aborted by reflex! ["cartesian_reflex"]',
     StopReason.REFLEX, ("cartesian_reflex",)),
    ('libfranka: Move command aborted: motion aborted by reflex! ["joint_velocity_violation"]',
     StopReason.COMMAND_REJECTED, ("joint_velocity_violation",)),
    ('libfranka: Move command aborted: motion aborted by reflex! ["joint_velocity_violation", '
     '"joint_motion_generator_velocity_limits_violation"]', StopReason.COMMAND_REJECTED,
     ("joint_velocity_violation", "joint_motion_generator_velocity_limits_violation")),
    ('libfranka: Move command aborted: motion aborted by reflex! '
     '["joint_motion_generator_acceleration_discontinuity"]', StopReason.COMMAND_REJECTED,
     ("joint_motion_generator_acceleration_discontinuity",)),
    ('libfranka: Move command aborted: motion aborted by reflex! ["joint_reflex", '
     '"communication_constraints_violation"]', StopReason.REFLEX,
     ("joint_reflex", "communication_constraints_violation")),
    ("libfranka: UDP receive: Timeout", StopReason.NETWORK, ()),
    ("libfranka: TCP connection got interrupted", StopReason.NETWORK, ()),
    ("libfranka: Connection error: Connection refused", StopReason.NETWORK, ()),
    ('libfranka: Move command rejected: command not possible in the current mode ("Reflex")!',
     StopReason.OTHER, ()),
]  # fmt: skip


@pytest.mark.parametrize(("message", "reason", "names"), REAL_MESSAGES, ids=lambda v: str(v)[:60])
def test_the_reason_comes_from_the_bracketed_list(message, reason, names):
    assert error_names(message) == names
    assert StopReason.of(message) is reason


def test_every_abort_says_reflex_yet_only_a_collision_is_one():
    rejected = 'motion aborted by reflex! ["joint_motion_generator_velocity_discontinuity"]'
    assert "reflex" in rejected and StopReason.of(rejected) is not StopReason.REFLEX


def test_the_error_names_its_arm_reason_and_libfrankas_words():
    message = REAL_MESSAGES[0][0]
    error = RobotStoppedError("right", message)
    assert (error.arm, error.reason, error.message) == ("right", StopReason.COMMUNICATION, message)
    assert error.errors == ("communication_constraints_violation",)
    assert "right" in str(error) and "communication" in str(error)


def test_a_reason_given_overrides_the_parse():
    error = RobotStoppedError("left", "no state from the left arm for 0.20 s", StopReason.NETWORK)
    assert error.reason is StopReason.NETWORK
