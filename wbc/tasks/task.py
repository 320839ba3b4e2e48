"""The task interface: an error to drive to zero, its Jacobian, and the target's own velocity.

A task of dimension ``m`` gives, at a configuration:

- ``compute_error(config)``: target minus current, shape ``(m,)`` (task units);
- ``compute_jacobian(config)``: shape ``(m, nv)``, ``d(current)/dt = J q_dot``;
- ``compute_feedforward(config)``: the target's own velocity, shape ``(m,)`` (zero by default).

The *desired task velocity* is ``feedforward + gain * error`` (:meth:`Task.compute_desired_velocity`)
and a solver looks for ``q_dot`` with ``J q_dot ~= desired``: with a perfect solution the error
decays as ``exp(-gain t)``. Sign convention: near the target, ``d(error)/dt = feedforward - J q_dot``.

The controller calls exactly two methods per task and tick, ``compute_jacobian`` and
``compute_desired_velocity``, so overriding any public method is honoured. A task that shares
work between its error and its Jacobian keeps it in a per-configuration cache
(:meth:`Configuration.revision <wbc.configuration.Configuration.revision>` tells when it is stale).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..configuration import Configuration
from ..validation import as_nonnegative


class Task(ABC):
    """Base class of every task. Subclasses set ``dimension`` and implement two methods.

    Parameters
    ----------
    gain:
        Error feedback gain (1/s), >= 0.
    name:
        Label used in diagnostics.
    model:
        The Pinocchio model the task was built for (its frame indices refer to it), or None for
        a task that works with any model; a controller refuses a task built for another model.
    """

    dimension: int

    def __init__(self, gain: float, name: str, model: pin.Model | None = None) -> None:
        self.gain = as_nonnegative(gain, "gain")
        self.name = str(name)
        self.model = model

    @abstractmethod
    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """Target minus current, shape ``(dimension,)``."""

    @abstractmethod
    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """Task Jacobian, shape ``(dimension, nv)``."""

    def compute_feedforward(self, config: Configuration) -> NDArray[np.float64]:
        """Velocity of the target itself, shape ``(dimension,)``; zero unless set."""
        return np.zeros(self.dimension)

    def compute_desired_velocity(self, config: Configuration) -> NDArray[np.float64]:
        """Desired task velocity ``feedforward + gain * error``, shape ``(dimension,)``.

        The feed-forward is added only when :meth:`compute_feedforward` is overridden (by the
        task's class or on the instance; the default is zero).
        """
        desired = self.compute_error(config) * self.gain
        feedforward = self.compute_feedforward  # overridden by the class or on the instance?
        if getattr(feedforward, "__func__", None) is not Task.compute_feedforward:
            desired += feedforward(config)
        return desired

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, gain={self.gain})"
