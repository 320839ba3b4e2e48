"""The extension point for inequality rows: each :class:`InequalityConstraint` contributes
``C q_dot <= d`` on the next joint-velocity command.

A level of the strict hierarchy is ``(A, b)`` or ``(A, b, C, d)``; an inequality constraint
supplies the ``(C, d)`` part from the current :class:`~wbc.Configuration` and the step ``dt``.
Rows are in joint-velocity space: ``C`` has shape ``(k, nv)`` (each row's units are those of
the constrained quantity per unit joint velocity, e.g. m/s per rad/s for a distance rate) and
``d`` has shape ``(k,)`` (the constrained quantity's rate, e.g. m/s). ``k`` changes from tick
to tick (0 when nothing is near its bound) and never exceeds :attr:`max_rows`.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..configuration import Configuration


@runtime_checkable
class InequalityConstraint(Protocol):
    """Rows ``C q_dot <= d`` on the joint velocity ``q_dot`` (nv,).

    Attributes
    ----------
    name:
        Labels the constraint in diagnostics.
    model:
        The Pinocchio model the constraint was built for (its indices refer to it), or None
        when it works with any model.
    max_rows:
        Upper bound on the number ``k`` of rows :meth:`compute_inequalities` returns, so a
        solver can preallocate its buffers.
    """

    name: str
    model: pin.Model | None
    max_rows: int

    def compute_inequalities(
        self, config: Configuration, dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(C, d)``: shapes ``(k, nv)`` and ``(k,)``, ``0 <= k <= max_rows``, for a step of
        ``dt`` seconds from ``config`` (``config.update`` has run for this tick)."""
        ...


def no_inequalities(nv: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The empty ``(C, d)``: shapes ``(0, nv)`` and ``(0,)``."""
    return np.zeros((0, nv)), np.zeros(0)
