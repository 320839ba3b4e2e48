"""Joint-velocity damping: the least-norm level, ``q_dot -> 0``."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from .task import BuiltInTask


class DampingTask(BuiltInTask):
    """Ask for zero joint velocity: ``J = I`` (nv, nv), error 0, desired velocity 0.

    As the last level of a stack it picks, among the velocities that serve every higher level
    equally well, the one of least norm ``||q_dot||`` (units mixed as the velocity vector's:
    rad/s and m/s): a regulariser that removes the drift of redundant joints and keeps the
    solution unique. It has no gain (the error is always zero), so ``gain`` only labels it.

    How it differs from :class:`PostureTask`, also ``J = I``: the posture task asks for
    ``gain * (q_d - q)`` and pulls the joints towards a configuration, so it keeps moving them
    while they are away from it; the damping task asks for no motion at all, so it never moves a
    joint on its own and never fights a higher level for a position. Use a posture to choose
    *where* the redundant joints rest, damping to make them *stop*. (Unlike the solver's
    ``damping`` argument, a Tikhonov term added to every level, this task acts on its own level
    only and cannot perturb the higher ones.)

    Parameters
    ----------
    config:
        Gives the size ``nv``; the task works with any model of that size.
    weight:
        The rows' weight in their level: a number or ``nv`` (:attr:`Task.weight
        <wbc.tasks.task.Task.weight>`; per joint: which joints to keep still first).
    """

    @checked_arguments
    def __init__(
        self, config: Configuration, name: str = "damping", weight: ArrayLike = 1.0
    ) -> None:
        self.dimension = config.nv
        self.allocate_block(config.nv)
        super().__init__(0.0, name, None, weight)
        self._identity = np.eye(config.nv)
        self._identity.setflags(write=False)

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """Zero, shape ``(nv,)`` (rad, m): there is no target configuration."""
        return np.zeros(self.dimension)

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """The identity, shape ``(nv, nv)`` (shared, read-only)."""
        return self._identity

    def compute_desired_velocity(self, config: Configuration) -> NDArray[np.float64]:
        """Zero, shape ``(nv,)`` (rad/s, m/s)."""
        return np.zeros(self.dimension)
