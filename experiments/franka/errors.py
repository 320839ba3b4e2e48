"""How a Panda's motion ends early: :class:`RobotStoppedError`, with the libfranka reason sorted into
a :class:`StopReason`."""

from __future__ import annotations

from enum import StrEnum

from wbc import WbcError


class StopReason(StrEnum):
    """Why a Panda stopped its motion (libfranka's error names, grouped)."""

    #: A collision threshold was reached (``joint_reflex``, ``cartesian_reflex``).
    REFLEX = "reflex"
    #: The command broke one of Franka's rules (a velocity, acceleration or jerk limit, a
    #: discontinuity): ``joint_motion_generator_*``, ``joint_velocity_violation`` ...
    COMMAND_REJECTED = "command_rejected"
    #: Too many cycles were lost in a row (``communication_constraints_violation``).
    COMMUNICATION = "communication"
    #: Anything else libfranka reports.
    OTHER = "other"

    @classmethod
    def of(cls, message: str) -> StopReason:
        """The reason named in libfranka's exception message."""
        if "reflex" in message:
            return cls.REFLEX
        if "communication_constraints_violation" in message:
            return cls.COMMUNICATION
        rules = ("motion_generator", "discontinuity", "velocity_violation", "limits_violation")
        if any(rule in message for rule in rules):
            return cls.COMMAND_REJECTED
        return cls.OTHER


class RobotStoppedError(WbcError):
    """An arm stopped its motion; the driver has stopped the other arm too (the common stop).

    ``arm``: the arm that reported it (``left`` / ``right``); ``reason``: the sorted reason;
    ``message``: libfranka's own words.
    """

    def __init__(self, arm: str, message: str) -> None:
        self.arm = arm
        self.reason = StopReason.of(message)
        self.message = message
        super().__init__(f"the {arm} arm stopped ({self.reason}): {message}; both arms are stopped")
