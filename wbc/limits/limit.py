"""The extension point for limits: each :class:`Limit` contributes a box on the next command.

A control tick asks every limit of the controller for a box ``lower <= q_dot <= upper`` on the
joint velocity it is about to command (shape ``(nv,)``, rad/s or m/s) and intersects them (see
:func:`~wbc.limits.table.intersect`, the limits' table), a :class:`~wbc.solver.level_rules.Box` (``wbc.Box``), the one box type the
solver reads too. A limit sees the configuration, the step ``dt`` and the
:class:`CommandHistory`: what the controller commanded before (so acceleration and jerk limits
can bound the change of the command).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..solver.level_rules import Box

#: The former name of :class:`~wbc.solver.level_rules.Box` (the same class).
VelocityBounds = Box


class CommandHistory:
    """What the controller commanded at the previous ticks (its state between ticks).

    Attributes
    ----------
    velocity:
        The last command ``q_dot`` (nv,), rad/s; zero at rest.
    acceleration:
        Its backward difference ``(q_dot - q_dot_before) / dt`` (nv,), rad/s^2; zero at rest.
    ticks:
        Commands issued since the last :meth:`reset` (0: the robot is at rest).
    """

    @checked_arguments
    def __init__(self, nv: int) -> None:
        self.velocity = np.zeros(nv)
        self.acceleration = np.zeros(nv)
        self.ticks = 0

    def reset(self) -> None:
        """The robot is at rest: zero velocity and acceleration."""
        self.velocity = np.zeros(self.velocity.shape[0])
        self.acceleration = np.zeros(self.velocity.shape[0])
        self.ticks = 0

    def record(self, q_dot: NDArray[np.float64], dt: float) -> None:
        """Remember the command ``q_dot`` (nv,) just issued for a step of ``dt`` seconds."""
        acceleration = q_dot - self.velocity  # new arrays: a caller may hold the old ones
        acceleration /= dt
        self.acceleration = acceleration
        self.velocity = q_dot.copy()
        self.ticks += 1


@runtime_checkable
class Limit(Protocol):
    """A box on the next joint-velocity command.

    ``name`` labels the limit in diagnostics. :meth:`bounds` must return ``lower <= upper``
    (shape ``(nv,)`` each, infinite entries for joints it does not bound).
    """

    name: str

    def bounds(self, config: Configuration, dt: float, history: CommandHistory) -> Box:
        """The box for a step of ``dt`` seconds (s) from ``config`` after ``history``."""
        ...
