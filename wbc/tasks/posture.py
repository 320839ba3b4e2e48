"""Joint posture: pull every joint towards a reference configuration."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..validation import as_finite_vector, as_positive
from .formulas import posture_error, posture_velocity
from .task import BuiltInTask


class PostureTask(BuiltInTask):
    """``q_dot = gain * (q_d - q)``: ``e = difference(q, q_d)`` (nv,), ``J = I`` (nv, nv).

    The gradient flow of ``C = 1/2 ||q_d - q||^2``. The target defaults to the configuration at
    construction. ``weight`` is the rows' weight in their level, a number or ``nv``
    (:attr:`Task.weight <wbc.tasks.task.Task.weight>`).

    ``max_speed`` (rad/s, None: no bound) bounds the correction: when a joint of
    ``gain * (q_d - q)`` would move faster, the whole desired velocity is scaled down (its
    direction kept) so that the fastest joint moves at ``max_speed``. Far from its target the
    posture then moves the joints at a steady speed instead of asking for far more than the
    joints can give, which a bounded solver would clip to the joints' velocity limits.
    """

    @checked_arguments
    def __init__(
        self,
        config: Configuration,
        gain: float = 10.0,
        name: str = "posture",
        weight: ArrayLike = 1.0,
        max_speed: float | None = None,
    ) -> None:
        self.dimension = config.nv
        self.allocate_block(config.nv, target=config.nq, max_speed=1)
        super().__init__(gain, name, config.model, weight)
        self.max_speed = max_speed
        self._identity = np.eye(config.nv)
        self._identity.setflags(write=False)
        self._nq = config.nq
        #: Every joint a vector space (``nq == nv``: revolute, prismatic, ...): the error is
        #: ``q_d - q``, as ``pinocchio.difference`` gives it there; else Pinocchio's.
        self.vector_joints = config.nq == config.nv
        self._target = self.field("target")
        self._target[:] = config.q

    def set_target(self, q: ArrayLike) -> None:
        """Reference configuration, shape ``(nq,)``."""
        self._target[:] = as_finite_vector(q, self._nq, "target q")

    @property
    def target_q(self) -> NDArray[np.float64]:
        """Reference configuration ``q_d`` (nq,) (a copy; set it or use :meth:`set_target`)."""
        return self._target.copy()

    @target_q.setter
    def target_q(self, q: ArrayLike) -> None:
        self.set_target(q)

    @property
    def max_speed(self) -> float | None:
        """The correction's bound in its fastest joint (rad/s), None: no bound (the block holds
        ``inf`` then)."""
        speed = float(self.field("max_speed")[0])
        return None if speed == math.inf else speed

    @max_speed.setter
    def max_speed(self, speed: float | None) -> None:
        self.field("max_speed")[0] = math.inf if speed is None else as_positive(speed, "max_speed")

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """``q_d - q`` on the configuration manifold, shape ``(nv,)``: the difference of the
        vectors when every joint is a vector space, else ``pinocchio.difference``."""
        if self.vector_joints:
            return posture_error(config.q, self.parameters, 0)
        return np.asarray(pin.difference(config.model, config.q, self._target))

    def compute_desired_velocity(self, config: Configuration) -> NDArray[np.float64]:
        """The correction ``gain * (q_d - q)``, scaled down to ``max_speed`` in its fastest
        joint if given, plus the feed-forward; shape ``(nv,)`` (rad/s)."""
        velocity = posture_velocity(self.compute_error(config), self.parameters, 0, self._nq)
        return velocity + self.compute_feedforward(config)

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """The identity, shape ``(nv, nv)`` (shared, read-only)."""
        return self._identity
