"""Each Franka generation's published joint limits on the dual-arm model, from the library's
tables.

The tables are :data:`wbc.limits.PANDA` (Franka's FCI documentation, "Limits for Panda": positions
rad, velocity rad/s, acceleration rad/s^2, jerk rad/s^3, joints 1-7) and :data:`wbc.limits.FR3`
("Limits for Franka Research 3", with its position-based velocity envelope). example-robot-data's
Panda URDF carries the Panda's position and velocity limits but no acceleration or jerk limits.
The dual-arm model is a Panda's; an FR3 has the same kinematic chain (the same
Denavit-Hartenberg parameters in the FCI docs), so its limits go onto the same joints
(:data:`FRANKA_TABLES`). This module adds the demo's defaults: the two arms' name prefixes and a
5% rate margin.
"""

from __future__ import annotations

import pinocchio as pin

from wbc import InvalidArgumentError, KinematicLimits, MotionLimit
from wbc.limits import FR3, PANDA, JointLimit, PublishedTable

#: The Panda's seven arm joints (:data:`wbc.limits.PANDA`'s rows).
PANDA_JOINT_LIMITS: tuple[JointLimit, ...] = PANDA.joints

#: The fraction of the published velocity, acceleration and jerk limits that
#: :func:`panda_motion_limit` keeps clear of by default: commands stay at or below 95% of them,
#: so one round-off or one filtered sample is never a libfranka abort (docs/panda-limits.md).
PANDA_RATE_MARGIN = 0.05

#: Name prefixes of the dual-arm model's joints (``robots.dual_panda``).
DUAL_PANDA_PREFIXES = ("left_", "right_")

#: Each generation's published table on the dual-arm model's joint names (``panda_joint1`` ...),
#: keyed by robot model (``experiments.franka.backend.RobotModel``'s values).
FRANKA_TABLES: dict[str, PublishedTable] = {"panda": PANDA, "fr3": FR3.renamed("fr3_", "panda_")}


def panda_joint_limits(
    model: pin.Model, prefixes: tuple[str, ...] = DUAL_PANDA_PREFIXES
) -> KinematicLimits:
    """The Panda limits per velocity coordinate of ``model`` (nv,), found by joint name.

    Every joint of ``model`` must be a Panda arm joint, possibly behind one of ``prefixes``
    (the dual-arm model: ``left_panda_joint1`` ... ``right_panda_joint7``, velocity coordinates
    0-13; its fingers are locked, so not in the model).
    """
    return PANDA.limits(model, prefixes)


def franka_motion_limit(
    model: pin.Model,
    robot_model: str = "panda",
    rate_margin: float = PANDA_RATE_MARGIN,
    position_margin: float = 1e-6,
) -> MotionLimit:
    """A :class:`~wbc.MotionLimit` with ``robot_model``'s published limits (``panda`` or ``fr3``,
    :data:`FRANKA_TABLES`; the FR3's with its velocity envelope), shrunk by the margins:
    velocity, acceleration and jerk (and the envelope) by the fraction ``rate_margin`` (in
    [0, 0.5); 5% by default, :data:`PANDA_RATE_MARGIN`), positions by ``position_margin`` (rad).
    Its ``check`` still judges commands against the published limits."""
    if robot_model not in FRANKA_TABLES:
        raise InvalidArgumentError(
            f"unknown robot model {robot_model!r}; valid models are: {', '.join(FRANKA_TABLES)}"
        )
    return FRANKA_TABLES[robot_model].motion_limit(
        model, DUAL_PANDA_PREFIXES, rate_margin=rate_margin, position_margin=position_margin
    )


def panda_motion_limit(
    model: pin.Model, rate_margin: float = PANDA_RATE_MARGIN, position_margin: float = 1e-6
) -> MotionLimit:
    """:func:`franka_motion_limit` for a Panda."""
    return franka_motion_limit(model, "panda", rate_margin, position_margin)
