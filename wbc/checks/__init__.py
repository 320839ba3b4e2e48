"""Offline checks of logged motions: would a robot accept them, how close did they come.

Nothing here runs in the control tick. :func:`check_commands` checks a logged joint-velocity
command stream against a robot's :class:`~wbc.limits.KinematicLimits` the way Franka's FCI does
(a :class:`CommandCheck` with its :class:`Violation` list); :func:`min_pair_distances` gives the
minimum distance of each geometry pair along a log of configurations (:class:`PairMinimum`), and
:func:`closest_pair` only the closest approach, with a broad phase.
"""

from .clearance import closest_pair
from .commands import CommandCheck, Violation, check_commands
from .pair_distances import PairMinimum, min_pair_distances

__all__ = [
    "CommandCheck",
    "PairMinimum",
    "Violation",
    "check_commands",
    "closest_pair",
    "min_pair_distances",
]
