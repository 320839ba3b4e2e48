"""Limits: boxes on the next joint-velocity command, one :class:`Limit` per kind.

The controller intersects the boxes (:class:`Box`) of its limits in priority order, as one table
(:class:`LimitTable`: rows of a compiled kernel, a user's limit filled in by a Python pre-pass;
:func:`intersect` for boxes at hand); the built-in limits are :class:`VelocityLimit` and :class:`PositionLimit` (in that order by
default: a joint outside its position range comes back at most at its velocity limit), and
:class:`MotionLimit` (position, velocity, acceleration and jerk with braking: replaces both for
a robot with acceleration and jerk limits, such as a Panda; optionally under a position-based
:class:`VelocityEnvelope`, an FR3's). :class:`KinematicLimits` are a robot's per-coordinate
limits (:func:`wbc.checks.check_commands` checks a logged command stream against them offline);
:func:`published_limits` builds them from a table of a robot's published :class:`JointLimit` by
joint name; :data:`PANDA`, :data:`FR3` and :data:`UR5E` are the makers' tables
(:class:`PublishedTable`, with their source).
"""

import pinocchio as pin

from .envelope import EnvelopeJoint, VelocityEnvelope, published_envelope
from .kinematic import KinematicLimits
from .limit import Box, CommandHistory, Limit, VelocityBounds
from .makers import FR3, PANDA, UR5E, PublishedTable
from .motion import MotionLimit
from .position import PositionLimit
from .published import JointLimit, published_limits, published_motion_limit
from .table import LimitTable, TableRow, TabulatedLimit, intersect
from .velocity import VelocityLimit


def default_limits(model: pin.Model) -> list[Limit]:
    """The model's own limits: velocity, then position."""
    return [VelocityLimit(model), PositionLimit(model)]


__all__ = [
    "FR3",
    "PANDA",
    "UR5E",
    "Box",
    "CommandHistory",
    "EnvelopeJoint",
    "JointLimit",
    "KinematicLimits",
    "Limit",
    "LimitTable",
    "MotionLimit",
    "PositionLimit",
    "PublishedTable",
    "TableRow",
    "TabulatedLimit",
    "VelocityBounds",
    "VelocityEnvelope",
    "VelocityLimit",
    "default_limits",
    "intersect",
    "published_envelope",
    "published_limits",
    "published_motion_limit",
]
