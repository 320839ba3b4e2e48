"""Joint position limits over one step: ``q + q_dot dt`` stays within ``[q_min, q_max]``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .._validation import as_finite_vector, as_nonnegative
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from .kernels import position_box
from .limit import CommandHistory, VelocityBounds


def scalar_joint_indices(model: pin.Model) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """For every velocity coordinate (nv,): the index of its position coordinate, and whether it
    belongs to a joint with one degree of freedom in both ``q`` and ``v`` (revolute, prismatic)."""
    q_index = np.zeros(model.nv, dtype=np.int64)
    scalar = np.zeros(model.nv, dtype=bool)
    for joint in model.joints[1:]:
        if joint.nq == 1 and joint.nv == 1:
            q_index[joint.idx_v] = joint.idx_q
            scalar[joint.idx_v] = True
    return q_index, scalar


class PositionLimit:
    """Keep every bounded joint inside ``[q_min, q_max]`` after one forward-Euler step.

    Joints with one degree of freedom in ``q`` and ``v`` (revolute, prismatic) are bounded by the
    model's ``lowerPositionLimit``/``upperPositionLimit``; other joints (free flyers, spherical)
    are left unbounded. Outside a limit the box moves the joint back towards its range (any speed
    the other limits allow) and never further out.

    Parameters
    ----------
    model:
        The Pinocchio model.
    margin:
        Keep this far (rad or m) inside the position limits, >= 0.
    """

    name = "position"

    def __init__(self, model: pin.Model, margin: float = 0.0) -> None:
        margin = as_nonnegative(margin, "margin")
        self._q_index, self._bounded = scalar_joint_indices(model)
        lower = np.array(model.lowerPositionLimit, dtype=float)[self._q_index] + margin
        upper = np.array(model.upperPositionLimit, dtype=float)[self._q_index] - margin
        self.q_min = np.where(self._bounded, lower, -np.inf)
        self.q_max = np.where(self._bounded, upper, np.inf)
        empty = np.flatnonzero(self.q_min > self.q_max)
        if empty.size:
            raise InvalidArgumentError(
                f"margin {margin} leaves an empty position range for velocity coordinates "
                f"{empty.tolist()}: it must be at most half of each joint's range"
            )
        self.q_min.setflags(write=False)
        self.q_max.setflags(write=False)

    def bounds(self, config: Configuration, dt: float, history: CommandHistory) -> VelocityBounds:
        """``(q_min - q) / dt <= q_dot <= (q_max - q) / dt`` on the bounded joints (nv,)."""
        return VelocityBounds(*position_box(config.q, self._q_index, self.q_min, self.q_max, dt))

    def joint_positions(self, q: ArrayLike) -> NDArray[np.float64]:
        """The position of every velocity coordinate's joint (nv,); 0 where unbounded."""
        q_arr = as_finite_vector(q, None, "q")
        return np.where(self._bounded, q_arr[self._q_index], 0.0)

    def violation(self, q: ArrayLike) -> float:
        """Largest distance (rad or m) by which ``q`` (nq,) is outside the limits (0 inside)."""
        position = self.joint_positions(q)
        excess = np.maximum(self.q_min - position, position - self.q_max)
        return float(max(0.0, np.max(excess, initial=0.0)))
