"""What a Panda reports each cycle, in the setter's terms: :class:`ArmState` per arm and
:class:`PairCycle` for both, read from a ``RobotState`` (pylibfranka's, or the simulated arms')."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

#: The arms, in the dual-arm model's joint order (left: velocity coordinates 0-6).
ARMS = ("left", "right")


class RobotStateLike(Protocol):
    """The fields of libfranka's ``RobotState`` the driver reads (sequences of floats)."""

    @property
    def q(self) -> Any: ...

    @property
    def dq(self) -> Any: ...

    @property
    def q_d(self) -> Any: ...

    @property
    def dq_d(self) -> Any: ...

    @property
    def tau_J(self) -> Any: ...  # noqa: N802 (libfranka's name)

    @property
    def tau_ext_hat_filtered(self) -> Any: ...

    @property
    def O_F_ext_hat_K(self) -> Any: ...  # noqa: N802 (libfranka's name)

    @property
    def time(self) -> Any: ...  # a Duration (``to_sec``) or seconds

    @property
    def control_command_success_rate(self) -> Any: ...


def seconds(clock: Any) -> float:
    """A robot's clock in seconds: libfranka's ``Duration`` (``to_sec``) or a number."""
    return float(clock.to_sec()) if hasattr(clock, "to_sec") else float(clock)


@dataclass(frozen=True)
class ArmState:
    """One arm's state in one cycle.

    ``q``, ``dq``: measured joint positions (rad) and velocities (rad/s), (7,); ``q_d``,
    ``dq_d``: the robot's own setpoints, which its joint impedance tracks, (7,); ``tau_J``: the
    measured joint torques (N.m), (7,); ``tau_ext``: the estimated external joint torques
    (N.m), (7,) (``tau_ext_hat_filtered``); ``wrench_ext``: the estimated external wrench at
    the hand, force (N) then torque (N.m) in the base frame, (6,) (``O_F_ext_hat_K``).
    """

    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    q_d: NDArray[np.float64]
    dq_d: NDArray[np.float64]
    tau_J: NDArray[np.float64]  # noqa: N815 (libfranka's name)
    tau_ext: NDArray[np.float64]
    wrench_ext: NDArray[np.float64]
    time: float = math.nan
    success_rate: float = math.nan

    @classmethod
    def of(cls, state: RobotStateLike) -> ArmState:
        """Copy the fields of a ``RobotState``."""
        clock = seconds(getattr(state, "time", math.nan))
        rate = float(getattr(state, "control_command_success_rate", math.nan))
        return cls(
            np.array(state.q, dtype=float), np.array(state.dq, dtype=float),
            np.array(state.q_d, dtype=float), np.array(state.dq_d, dtype=float),
            np.array(state.tau_J, dtype=float), np.array(state.tau_ext_hat_filtered, dtype=float),
            np.array(state.O_F_ext_hat_K, dtype=float), clock, rate,
        )  # fmt: skip


@dataclass(frozen=True)
class PairCycle:
    """Both arms' states in one cycle and the time since the previous cycle (s): libfranka's
    ``Duration`` per arm, 1 ms when no cycle was missed, a multiple of it otherwise."""

    left: ArmState
    right: ArmState
    periods: tuple[float, float]

    @property
    def period(self) -> float:
        """The cycle's period (s): the longer of the two arms'."""
        return max(self.periods)

    def joined(self, name: str) -> NDArray[np.float64]:
        """A field of both arms, left then right: (14,) for the joint fields, (12,) for
        ``wrench_ext``."""
        return np.concatenate([getattr(self.left, name), getattr(self.right, name)])
