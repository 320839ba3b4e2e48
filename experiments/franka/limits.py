"""Each generation's published joint limits as one arm's arrays, from the makers' tables in
:mod:`wbc.limits` (:data:`~wbc.limits.FR3`, :data:`~wbc.limits.PANDA`): the arm process brakes
within them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wbc.limits import FR3, PANDA, VelocityEnvelope

from .backend import RobotModel


@dataclass(frozen=True)
class ArmLimits:
    """One arm's limits per joint (7,): ``velocity`` rad/s, ``acceleration`` rad/s^2, ``jerk``
    rad/s^3, positions ``lower`` / ``upper`` rad."""

    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    jerk: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    #: The position-based velocity envelope per joint (None: the generation publishes none).
    envelope: VelocityEnvelope | None = None


def arm_limits(model: RobotModel) -> ArmLimits:
    """The published limits of ``model``."""
    table = FR3 if model is RobotModel.FR3 else PANDA
    joints = table.joints

    def column(name: str) -> NDArray[np.float64]:
        return np.array([getattr(joint, name) for joint in joints], dtype=float)

    rows = table.envelope
    envelope = None
    if rows:
        envelope = VelocityEnvelope.of(
            [row.q_lower for row in rows], [row.q_upper for row in rows],
            [row.velocity_offset for row in rows], [row.deceleration for row in rows],
        )  # fmt: skip
    return ArmLimits(
        column("velocity"), column("acceleration"), column("jerk"), column("q_min"),
        column("q_max"), envelope,
    )  # fmt: skip
