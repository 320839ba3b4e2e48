"""Joint posture: pull every joint towards a reference configuration (report III.D)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .._validation import as_finite_vector
from ..configuration import Configuration
from .task import Task


class PostureTask(Task):
    """``q_dot = gain * (q_d - q)``: ``e = difference(q, q_d)`` (nv,), ``J = I`` (nv, nv).

    This is the report's ``-lambda_q grad C(q)`` with ``C = 1/2 ||q_d - q||^2``. The target
    defaults to the configuration at construction.
    """

    def __init__(self, config: Configuration, gain: float = 10.0, name: str = "posture") -> None:
        super().__init__(gain, name)
        self.dimension = config.nv
        self._model = config.model
        self._identity = np.eye(config.nv)
        self._identity.setflags(write=False)
        self.target_q = np.array(config.q)

    def set_target(self, q: ArrayLike) -> None:
        """Reference configuration, shape ``(nq,)``."""
        self.target_q = as_finite_vector(q, self._model.nq, "target q")

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """``q_d - q`` on the configuration manifold, shape ``(nv,)``."""
        return np.asarray(pin.difference(self._model, config.q, self.target_q))

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """The identity, shape ``(nv, nv)`` (shared, read-only)."""
        return self._identity

    def compute_jacobian_and_target(
        self, config: Configuration
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The identity ``(nv, nv)`` and ``gain * (q_d - q)`` ``(nv,)`` (no feed-forward)."""
        target_velocity = self.compute_error(config)
        target_velocity *= self.gain
        return self._identity, target_velocity
