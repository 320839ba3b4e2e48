"""Position of a frame's origin in the world: 3 rows."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from .formulas import position_terms
from .point_target import PointTarget
from .task import CompiledTask


class PositionTask(PointTarget, CompiledTask):
    """Move the origin of ``frame`` to a target point.

    ``e = p_d - p`` (m), ``J = J_v`` (3, nv) with world axes, feed-forward ``v_d`` (m/s).
    The target defaults to the frame's position at construction; ``weight`` is the rows' weight
    in their level (a number or 3 numbers, see :attr:`Task.weight <wbc.tasks.task.Task.weight>`).
    """

    dimension = 3

    @checked_arguments
    def __init__(
        self,
        config: Configuration,
        frame: str,
        gain: float = 20.0,
        name: str = "position",
        weight: ArrayLike = 1.0,
    ) -> None:
        self.allocate_block(3, target=3, velocity=3)
        super().__init__(gain, name, config.model, weight)
        self.frame_id = config.get_frame_id(frame)
        self._support = config.frame_support(self.frame_id)
        self.frame = frame
        self._target = self.field("target")
        self._velocity = self.field("velocity")
        self._target[:] = config.get_frame_position(self.frame_id)

    def compute_position(self, config: Configuration) -> NDArray[np.float64]:
        """The frame's origin in the world, shape ``(3,)`` (m)."""
        return config.get_frame_position(self.frame_id).copy()

    def terms(self, config: Configuration) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:func:`~wbc.tasks.formulas.position_terms`: ``J_v`` (3, nv) and the error,
        feed-forward and desired velocity (3, 3)."""
        return position_terms(
            config.frame_placements[self.frame_id], config.joint_jacobians, self._support,
            self.parameters, 0,
        )  # fmt: skip
