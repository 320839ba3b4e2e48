"""The task interface: an error, a Jacobian and a desired task velocity.

A task of dimension ``m`` on a model with ``nv`` velocities provides

* ``compute_error(config)``: shape ``(m,)``, *target minus current*, in task units;
* ``compute_jacobian(config)``: shape ``(m, nv)``, maps a joint velocity to the task velocity;
* ``compute_feedforward(config)``: shape ``(m,)``, the target's own velocity (zero by default).

The desired task velocity is ``feedforward + gain * error`` and a solver looks for ``q_dot`` with
``J q_dot ~= desired``: with a perfect solution the error decays as ``exp(-gain t)``.
Sign convention: near the target, ``d(error)/dt = feedforward - J q_dot``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import NDArray

from .._validation import as_nonnegative
from ..configuration import Configuration

#: The methods that :meth:`Task.compute_jacobian_and_target` stands for.
_FUSED_METHODS = (
    "compute_error",
    "compute_jacobian",
    "compute_feedforward",
    "compute_target_velocity",
)


class Task(ABC):
    """Base class of every task. Subclasses set ``dimension`` and implement two methods.

    Parameters
    ----------
    gain:
        Error feedback gain (1/s), >= 0.
    name:
        Label used in diagnostics.
    """

    dimension: int

    def __init_subclass__(cls, **kwargs: object) -> None:
        """A subclass that overrides one of the separate methods but not the fused one gets the
        generic :meth:`compute_jacobian_and_target` (which calls its methods) back: a built-in
        task's shortcut must never bypass a user's override."""
        super().__init_subclass__(**kwargs)
        if "compute_jacobian_and_target" not in cls.__dict__ and any(
            name in cls.__dict__ for name in _FUSED_METHODS
        ):
            cls.compute_jacobian_and_target = Task.compute_jacobian_and_target  # type: ignore[method-assign]

    def __init__(self, gain: float, name: str) -> None:
        self.gain = as_nonnegative(gain, "gain")
        self.name = name

    @abstractmethod
    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """Target minus current, shape ``(dimension,)``."""

    @abstractmethod
    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """Task Jacobian, shape ``(dimension, nv)``."""

    def compute_feedforward(self, config: Configuration) -> NDArray[np.float64]:
        """Velocity of the target itself, shape ``(dimension,)``; zero unless set."""
        return np.zeros(self.dimension)

    def compute_target_velocity(self, config: Configuration) -> NDArray[np.float64]:
        """Desired task velocity ``feedforward + gain * error``, shape ``(dimension,)``."""
        return self.compute_feedforward(config) + self.gain * self.compute_error(config)

    def compute_jacobian_and_target(
        self, config: Configuration
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(compute_jacobian(config), compute_target_velocity(config))`` in one call.

        The controller calls this once per task and tick. Override it when the Jacobian and the
        error share intermediate quantities (the built-in tasks do), so they are computed once;
        the values must equal the two separate methods'. (A subclass that overrides a separate
        method without this one gets this generic version back, see ``__init_subclass__``.)
        """
        return self.compute_jacobian(config), self.compute_target_velocity(config)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, gain={self.gain})"
