"""Joint posture: pull every joint towards a reference configuration."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..validation import as_finite_vector, as_positive
from .task import Task


class PostureTask(Task):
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
        super().__init__(gain, name, config.model, weight)
        self.max_speed = None if max_speed is None else as_positive(max_speed, "max_speed")
        self._identity = np.eye(config.nv)
        self._identity.setflags(write=False)
        self._nq = config.nq
        #: Every joint a vector space (``nq == nv``: revolute, prismatic, ...): the error is
        #: ``q_d - q``, as ``pinocchio.difference`` gives it there; else Pinocchio's.
        self._vector = config.nq == config.nv
        self.target_q = np.array(config.q)

    def set_target(self, q: ArrayLike) -> None:
        """Reference configuration, shape ``(nq,)``."""
        self.target_q = as_finite_vector(q, self._nq, "target q")

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """``q_d - q`` on the configuration manifold, shape ``(nv,)``: the difference of the
        vectors when every joint is a vector space, else ``pinocchio.difference``."""
        if self._vector:
            return np.subtract(self.target_q, config.q)
        return np.asarray(pin.difference(config.model, config.q, self.target_q))

    def compute_desired_velocity(self, config: Configuration) -> NDArray[np.float64]:
        """The correction ``gain * (q_d - q)``, scaled down to ``max_speed`` in its fastest
        joint if given, plus the feed-forward; shape ``(nv,)`` (rad/s)."""
        correction = self.gain * self.compute_error(config)
        if self.max_speed is not None:
            fastest = float(np.max(np.abs(correction), initial=0.0))
            if fastest > self.max_speed:
                correction *= self.max_speed / fastest
        return correction + self.compute_feedforward(config)

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """The identity, shape ``(nv, nv)`` (shared, read-only)."""
        return self._identity
