"""How a Panda's motion ends early: :class:`RobotStoppedError`, with the libfranka reason sorted into
a :class:`StopReason`."""

from __future__ import annotations

import re
from enum import StrEnum

from experiments.setter.errors import EpisodeHaltedError

#: libfranka's error names that are collision reflexes.
REFLEX_ERRORS = frozenset({"joint_reflex", "cartesian_reflex"})
#: Fragments of libfranka's error names for a command that broke one of Franka's rules.
RULE_FRAGMENTS = ("motion_generator", "discontinuity", "velocity_violation", "limits_violation",
                  "tau_j_range", "velocity_profile_safety")  # fmt: skip
#: Fragments of the messages of a lost connection (``NetworkException``: the 1 s UDP timeout,
#: a refused or closed TCP connection).
NETWORK_FRAGMENTS = ("UDP receive", "Connection", "connection", "Network", "network")


def error_names(message: str) -> tuple[str, ...]:
    """The error names in the last bracketed list of a libfranka message, e.g. ``("a", "b")``
    from ``... motion aborted by reflex! ["a", "b"]`` (empty: the message has no list)."""
    lists = re.findall(r"\[([^\[\]]*)\]", message)
    if not lists:
        return ()
    return tuple(re.findall(r'"?([A-Za-z0-9_]+)"?', lists[-1]))


class StopReason(StrEnum):
    """Why an arm stopped its motion: libfranka's error names (its bracketed list), grouped.
    "motion aborted by reflex!" is in every abort libfranka reports, so the words are not read:
    the names are."""

    #: A collision threshold was reached (``joint_reflex``, ``cartesian_reflex``).
    REFLEX = "reflex"
    #: The command broke one of Franka's rules (a velocity, acceleration or jerk limit, a
    #: discontinuity): ``joint_motion_generator_*``, ``joint_velocity_violation`` ...
    COMMAND_REJECTED = "command_rejected"
    #: Too many cycles were lost in a row (``communication_constraints_violation``).
    COMMUNICATION = "communication"
    #: The connection was lost (libfranka's ``NetworkException``: no state for 1 s, a closed
    #: connection), or an arm process stopped publishing.
    NETWORK = "network"
    #: The arm braked and finished its motion because the pair was asked to stop or its other
    #: arm stopped (the common stop), or its watchdog found the setpoints stale.
    BRAKED = "braked"
    #: Anything else libfranka reports.
    OTHER = "other"

    @classmethod
    def of(cls, message: str) -> StopReason:
        """The reason named in libfranka's exception message (module docstring)."""
        names = error_names(message)
        if any(name in REFLEX_ERRORS for name in names):
            return cls.REFLEX
        if "communication_constraints_violation" in names:
            return cls.COMMUNICATION
        if any(fragment in name for name in names for fragment in RULE_FRAGMENTS):
            return cls.COMMAND_REJECTED
        if not names and any(fragment in message for fragment in NETWORK_FRAGMENTS):
            return cls.NETWORK
        return cls.OTHER


class RobotStoppedError(EpisodeHaltedError):
    """An arm stopped its motion; the driver has stopped the other arm too (the common stop). In
    an episode it ends the control ticks (``ended``: ``aborted``) and the log is kept.

    ``arm``: the arm that reported it (``left`` / ``right``); ``reason``: the sorted reason;
    ``message``: libfranka's own words; ``errors``: the error names in its bracketed list.
    """

    def __init__(self, arm: str, message: str, reason: StopReason | None = None) -> None:
        self.arm = arm
        self.errors = error_names(message)
        self.reason = reason or StopReason.of(message)
        self.message = message
        super().__init__(f"the {arm} arm stopped ({self.reason}): {message}; both arms are stopped")
