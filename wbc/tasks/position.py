"""Position of a frame's origin in the world: 3 rows."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..configuration import Configuration
from ..validation import as_finite_vector
from .kernels import gained_error
from .task import Task


class PositionTask(Task):
    """Move the origin of ``frame`` to a target point.

    ``e = p_d - p`` (m), ``J = J_v`` (3, nv) with world axes, feed-forward ``v_d`` (m/s).
    The target defaults to the frame's position at construction.
    """

    dimension = 3

    def __init__(
        self, config: Configuration, frame: str, gain: float = 20.0, name: str = "position"
    ) -> None:
        super().__init__(gain, name, config.model)
        self.frame_id = config.get_frame_id(frame)
        self.frame = frame
        self.target_position = np.array(config.data.oMf[self.frame_id].translation)
        self.feedforward_velocity = np.zeros(3)

    def set_target(self, position: ArrayLike, velocity: ArrayLike | None = None) -> None:
        """Target point ``p_d`` (m, world) and its velocity ``v_d`` (m/s, world; zero if omitted)."""
        self.target_position = as_finite_vector(position, 3, "position")
        self.feedforward_velocity = (
            np.zeros(3) if velocity is None else as_finite_vector(velocity, 3, "velocity")
        )

    def compute_position(self, config: Configuration) -> NDArray[np.float64]:
        """The frame's origin in the world, shape ``(3,)`` (m)."""
        return config.get_frame_position(self.frame_id).copy()

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """``p_d - p``, shape ``(3,)`` (m)."""
        return self.target_position - self.compute_position(config)

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """``J_v``, shape ``(3, nv)``."""
        return np.asarray(config.get_frame_jacobian(self.frame_id)[:3])

    def compute_feedforward(self, config: Configuration) -> NDArray[np.float64]:
        """``v_d``, shape ``(3,)`` (m/s)."""
        return self.feedforward_velocity

    def fused_rows(self, config: Configuration) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``compute_jacobian`` and ``compute_desired_velocity`` together (one compiled call)."""
        return config.get_frame_jacobian(self.frame_id)[:3], gained_error(
            self.target_position, config.get_frame_position(self.frame_id),
            self.feedforward_velocity, self.gain,
        )  # fmt: skip
