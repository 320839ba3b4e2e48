"""One arm's connection to its robot, as its own arm process uses it: the protocol both Franka
generations implement.

A pair runs one process per arm, each clocked by its own robot (docs/real-robot.md). Inside that
process an :class:`ArmBackend` is the only thing that talks to libfranka:

- an FR3 (robot system >= 5.9) through ``pylibfranka`` (libfranka >= 0.18);
- a Panda (FER) through panda-py's bundled libfranka 0.9.2 (the FER takes libfranka < 0.10 only).

The backend configures the arm, reads it outside a motion, and runs one joint velocity motion
by calling a :data:`CycleFunction` once per 1 kHz cycle, whichever way its libfranka drives the
loop (``readOnce``/``writeOnce`` for pylibfranka, a control callback for libfranka 0.9). The
cycle function is the arm process's own (the newest setpoint, libfranka's low-pass against
``dq_d``, the watchdog, the cross-arm fault flag, the log): the backend adds nothing to it, so
both generations share every line of the cycle.

Every libfranka failure leaves a backend as :class:`~experiments.franka.errors.RobotStoppedError`
with libfranka's own message.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from .arm_state import ArmState, RobotStateLike


class RobotModel(StrEnum):
    """Which Franka generation an arm is: it picks the backend and the published limits."""

    #: Franka Research 3: pylibfranka (libfranka >= 0.18, robot system >= 5.9).
    FR3 = "fr3"
    #: Panda (FER): libfranka < 0.10 (panda-py ships 0.9.2).
    PANDA = "panda"


class CycleFunction(Protocol):
    """One cycle of a motion, in two calls around the write of its command."""

    def __call__(self, state: RobotStateLike, duration: float) -> tuple[NDArray[np.float64], bool]:
        """Given libfranka's ``RobotState`` this cycle, as the backend read it (nothing
        converted: the cycle copies what it needs into its own buffers), and libfranka's
        ``Duration`` since the previous cycle (s; 0.001 when no cycle was lost): the joint
        velocities to send (7,) rad/s and whether this is the motion's last command
        (``motion_finished``)."""
        ...

    def record(self, state: RobotStateLike, duration: float) -> None:
        """The same cycle once its command is written (or, for a callback-driven libfranka,
        handed back): the rest of the state logged and published."""
        ...


@dataclass(frozen=True)
class Load:
    """What an arm carries beyond its flange (libfranka's ``setLoad``): ``mass`` (kg), the
    centre of mass in the flange frame ``com`` (3,) m and the inertia about it ``inertia``
    (3, 3) kg.m^2, row-major when sent."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True)
class ArmConfiguration:
    """What an arm is given before its motion: collision thresholds, joints (7,) N.m and
    Cartesian (6,) N, N.m (lower = upper); the joint impedance (7,) N.m/rad; its share of the
    paddle (None: nothing mounted)."""

    joint_thresholds: tuple[float, ...]
    cartesian_thresholds: tuple[float, ...]
    stiffness: tuple[float, ...]
    load: Load | None = None


class ArmBackend(Protocol):
    """One arm's libfranka connection (the module docstring). Used only inside its arm process."""

    #: The generation this backend drives.
    model: RobotModel

    def configure(self, configuration: ArmConfiguration) -> None:
        """Set the collision behaviour, the joint impedance and the load (outside a motion)."""
        ...

    def read_once(self) -> ArmState:
        """The arm's state now, outside a motion."""
        ...

    def run_velocity_motion(self, cycle: CycleFunction) -> None:
        """Run one joint velocity motion under the joint impedance controller, calling
        ``cycle`` every cycle until it returns ``finished``; returns when the motion has ended
        and the control is released (a new motion can start)."""
        ...

    def recover(self) -> None:
        """libfranka's ``automatic_error_recovery``."""
        ...

    def stop(self) -> None:
        """Stop any motion (an arm already stopped is left so)."""
        ...
