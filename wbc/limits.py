"""Bounds on the joint velocity from joint position limits over one step and velocity limits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ._kernels import velocity_box
from ._validation import as_finite_vector, as_positive
from .exceptions import InvalidArgumentError


@dataclass(frozen=True)
class VelocityBounds:
    """Box ``lower <= q_dot <= upper`` (rad/s or m/s, shape ``(nv,)`` each)."""

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]


class JointLimits:
    """Joint position and velocity limits of a model, turned into one tick's velocity box.

    Only joints with one degree of freedom in both ``q`` and ``v`` (revolute, prismatic) are
    bounded; other joints (free flyers, spherical) are left unbounded.

    Parameters
    ----------
    model:
        The Pinocchio model; its ``lowerPositionLimit``, ``upperPositionLimit`` and
        ``velocityLimit`` are used unless overridden.
    velocity_limit:
        Override of the velocity limits, shape ``(nv,)`` (rad/s); ``inf`` disables a limit.
    position_margin:
        Keep this far (rad) inside the position limits.
    """

    def __init__(
        self,
        model: pin.Model,
        velocity_limit: ArrayLike | None = None,
        position_margin: float = 0.0,
    ) -> None:
        nv = model.nv
        self.q_min = np.full(nv, -np.inf)
        self.q_max = np.full(nv, np.inf)
        self._q_index = np.zeros(nv, dtype=np.int64)
        self._bounded = np.zeros(nv, dtype=bool)
        for joint in model.joints[1:]:
            if joint.nq == 1 and joint.nv == 1:
                self._q_index[joint.idx_v] = joint.idx_q
                self._bounded[joint.idx_v] = True
                self.q_min[joint.idx_v] = model.lowerPositionLimit[joint.idx_q] + position_margin
                self.q_max[joint.idx_v] = model.upperPositionLimit[joint.idx_q] - position_margin
        if np.any(self.q_min > self.q_max):
            raise InvalidArgumentError("position_margin leaves an empty range for some joint")
        if velocity_limit is None:
            limit = np.array(model.velocityLimit, dtype=float)
            limit[limit <= 0.0] = np.inf  # models without velocity limits store zeros
        else:
            limit = np.asarray(velocity_limit, dtype=float)
            if limit.shape != (nv,) or np.any(np.isnan(limit)) or np.any(limit <= 0.0):
                raise InvalidArgumentError(
                    f"velocity_limit must have shape ({nv},) with entries > 0, got {limit}"
                )
        limit.setflags(write=False)
        self._velocity_limit = limit

    @property
    def velocity_limit(self) -> NDArray[np.float64]:
        """Velocity limit of every joint (nv,), rad/s or m/s; ``inf`` where none (read-only)."""
        return self._velocity_limit

    def velocity_bounds(self, q: ArrayLike, dt: float) -> VelocityBounds:
        """Velocity box for one forward-Euler step of ``dt`` seconds from ``q`` (nq,).

        Inside the limits: ``q + q_dot dt`` stays within ``[q_min, q_max]`` and ``|q_dot|`` within
        the velocity limits. Outside a position limit, the box moves the joint back towards the
        range (at most at its velocity limit) and never further out.
        """
        return self._velocity_bounds_checked(as_finite_vector(q, None, "q"), as_positive(dt, "dt"))

    def _velocity_bounds_checked(self, q: NDArray[np.float64], dt: float) -> VelocityBounds:
        """:meth:`velocity_bounds` for a finite float ``q`` (nq,) and a finite ``dt > 0``."""
        # Clipping both position bounds into the velocity box keeps lower <= upper (clip is
        # monotone and q_min <= q_max). Beyond a limit by more than one step at full speed, both
        # bounds clip to the same velocity limit: recover at full speed, never faster.
        return VelocityBounds(
            *velocity_box(q, self._q_index, self.q_min, self.q_max, self._velocity_limit, dt)
        )

    def violation(self, q: ArrayLike) -> float:
        """Largest distance (rad) by which ``q`` is outside the position limits (0 if inside)."""
        q_arr = as_finite_vector(q, None, "q")
        position = np.where(self._bounded, q_arr[self._q_index], 0.0)
        excess = np.maximum(self.q_min - position, position - self.q_max)
        return float(max(0.0, np.max(excess, initial=0.0)))
