"""Limits: boxes on the next joint-velocity command, one :class:`Limit` per kind.

The controller intersects the boxes of its limits in priority order (:func:`intersect`); the
built-in limits are :class:`VelocityLimit` and :class:`PositionLimit` (in that order by
default: a joint outside its position range comes back at most at its velocity limit).
"""

import pinocchio as pin

from .limit import CommandHistory, Limit, VelocityBounds, intersect
from .position import PositionLimit
from .velocity import VelocityLimit


def default_limits(model: pin.Model) -> list[Limit]:
    """The model's own limits: velocity, then position."""
    return [VelocityLimit(model), PositionLimit(model)]


__all__ = [
    "CommandHistory",
    "Limit",
    "PositionLimit",
    "VelocityBounds",
    "VelocityLimit",
    "default_limits",
    "intersect",
]
