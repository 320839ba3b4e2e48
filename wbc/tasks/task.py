"""The task interface: an error to drive to zero, its Jacobian, and the target's own velocity.

A task of dimension ``m`` gives, at a configuration:

- ``compute_error(config)``: target minus current, shape ``(m,)`` (task units);
- ``compute_jacobian(config)``: shape ``(m, nv)``, ``d(current)/dt = J q_dot``;
- ``compute_feedforward(config)``: the target's own velocity, shape ``(m,)`` (zero by default).

The *desired task velocity* is ``feedforward + gain * error`` (:meth:`Task.compute_desired_velocity`)
and a solver looks for ``q_dot`` with ``J q_dot ~= desired``: with a perfect solution the error
decays as ``exp(-gain t)``. Sign convention: near the target, ``d(error)/dt = feedforward - J q_dot``.

The controller calls one method per task and tick, :meth:`Task.compute_rows`: the Jacobian and
the desired velocity together. By default it calls ``compute_jacobian`` and
``compute_desired_velocity``; a task class may also define ``fused_rows``, which computes the
same two arrays in one step (several built-in tasks do it in one compiled call). ``compute_rows``
uses ``fused_rows`` only while no ``compute_*`` method of the class that defines it is overridden,
by a subclass or on the instance, so overriding any public method is honoured. A task that
shares work between its error and its Jacobian keeps it in a per-configuration cache
(:meth:`Configuration.revision <wbc.configuration.Configuration.revision>` tells when it is stale).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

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

    #: Whether :meth:`compute_rows` may call :meth:`fused_rows` (set per class, see the module's
    #: docstring); the names of the methods whose override on an instance turns it off.
    fused: ClassVar[bool] = False
    fused_methods: ClassVar[frozenset[str]] = frozenset()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        owner = next(klass for klass in cls.__mro__ if "fused_rows" in vars(klass))
        methods = frozenset(name for name in dir(owner) if name.startswith("compute_"))
        cls.fused_methods = methods - {"compute_rows"}
        cls.fused = owner is not Task and all(
            getattr(cls, name) is getattr(owner, name) for name in methods
        )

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

    def compute_rows(
        self, config: Configuration
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Jacobian ``(dimension, nv)`` and desired velocity ``(dimension,)`` at ``config``: what
        the controller calls, once per task and tick.

        :meth:`fused_rows` when the task's class may use it and no ``compute_*`` method is
        overridden on the instance; else ``compute_jacobian`` and ``compute_desired_velocity``.
        """
        if self.uses_fused_rows():
            return self.fused_rows(config)
        return self.compute_jacobian(config), self.compute_desired_velocity(config)

    def uses_fused_rows(self) -> bool:
        """Whether :meth:`compute_rows` calls :meth:`fused_rows`: the class may, and no
        ``compute_*`` method is overridden on this instance."""
        return self.fused and not (self.fused_methods & self.__dict__.keys())

    def fused_rows(self, config: Configuration) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``compute_jacobian`` and ``compute_desired_velocity`` computed together; a task class
        overrides it with a faster step that gives the same arrays."""
        return self.compute_jacobian(config), self.compute_desired_velocity(config)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, gain={self.gain})"
