"""The Panda's published joint limits on the dual-arm model, from the library's table.

The table is :data:`wbc.limits.PANDA` (Franka's FCI documentation, "Limits for Panda": positions
rad, velocity rad/s, acceleration rad/s^2, jerk rad/s^3, joints 1-7). example-robot-data's Panda
URDF carries the same position and velocity limits but no acceleration or jerk limits. This
module adds the demo's defaults: the two arms' name prefixes and a 5% rate margin.
"""

from __future__ import annotations

import pinocchio as pin

from wbc import KinematicLimits, MotionLimit
from wbc.limits import PANDA, JointLimit

#: The Panda's seven arm joints (:data:`wbc.limits.PANDA`'s rows).
PANDA_JOINT_LIMITS: tuple[JointLimit, ...] = PANDA.joints

#: The fraction of the published velocity, acceleration and jerk limits that
#: :func:`panda_motion_limit` keeps clear of by default: commands stay at or below 95% of them,
#: so one round-off or one filtered sample is never a libfranka abort (docs/panda-limits.md).
PANDA_RATE_MARGIN = 0.05

#: Name prefixes of the dual-arm model's joints (``robots.dual_panda``).
DUAL_PANDA_PREFIXES = ("left_", "right_")


def panda_joint_limits(
    model: pin.Model, prefixes: tuple[str, ...] = DUAL_PANDA_PREFIXES
) -> KinematicLimits:
    """The Panda limits per velocity coordinate of ``model`` (nv,), found by joint name.

    Every joint of ``model`` must be a Panda arm joint, possibly behind one of ``prefixes``
    (the dual-arm model: ``left_panda_joint1`` ... ``right_panda_joint7``, velocity coordinates
    0-13; its fingers are locked, so not in the model).
    """
    return PANDA.limits(model, prefixes)


def panda_motion_limit(
    model: pin.Model, rate_margin: float = PANDA_RATE_MARGIN, position_margin: float = 1e-6
) -> MotionLimit:
    """A :class:`~wbc.MotionLimit` with the Panda's published limits, shrunk by the margins:
    velocity, acceleration and jerk by the fraction ``rate_margin`` (in [0, 0.5); 5% by default,
    :data:`PANDA_RATE_MARGIN`), positions by ``position_margin`` (rad). Its ``check`` still
    judges commands against the published limits."""
    return PANDA.motion_limit(
        model, DUAL_PANDA_PREFIXES, rate_margin=rate_margin, position_margin=position_margin
    )
