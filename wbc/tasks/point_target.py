"""A target point and its velocity, (3,) each, held in a task's parameter block: the accessors
shared by :class:`~wbc.tasks.position.PositionTask` and :class:`~wbc.tasks.com.ComTask`."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..validation import as_finite_vector


class PointTarget:
    """Mixin over ``_target`` and ``_velocity``: views (3,) of the task's parameter block,
    written in place (the block stays the same array)."""

    _target: NDArray[np.float64]
    _velocity: NDArray[np.float64]

    def set_target(self, position: ArrayLike, velocity: ArrayLike | None = None) -> None:
        """Target point ``p_d`` (3,), m, world, and its velocity ``v_d`` (3,), m/s, world
        (zero if omitted)."""
        self._target[:] = as_finite_vector(position, 3, "position")
        if velocity is None:
            self._velocity[:] = 0.0
        else:
            self._velocity[:] = as_finite_vector(velocity, 3, "velocity")

    @property
    def target_position(self) -> NDArray[np.float64]:
        """Target point ``p_d`` (3,), m, world (a copy; set it or use :meth:`set_target`)."""
        return self._target.copy()

    @target_position.setter
    def target_position(self, position: ArrayLike) -> None:
        self._target[:] = as_finite_vector(position, 3, "target_position")

    @property
    def feedforward_velocity(self) -> NDArray[np.float64]:
        """The target's velocity ``v_d`` (3,), m/s, world (a copy)."""
        return self._velocity.copy()

    @feedforward_velocity.setter
    def feedforward_velocity(self, velocity: ArrayLike) -> None:
        self._velocity[:] = as_finite_vector(velocity, 3, "feedforward_velocity")
