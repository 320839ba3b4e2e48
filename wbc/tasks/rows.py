"""Some rows of a task: one task split over several priority levels."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from .task import Task


class TaskRows(Task):
    """Rows ``rows`` of ``task`` as a task of their own, e.g. a position's height above its x-y.

    Its error, Jacobian, feed-forward and target velocity are the parent task's rows (the
    parent's gain applies; ``gain`` is the parent's and cannot be set here). Inside a
    :class:`~wbc.controller.Controller`, a parent split over several levels is evaluated once
    per tick for all its ``TaskRows``.

    Parameters
    ----------
    task:
        The parent task (dimension ``m``).
    rows:
        Distinct row indices in ``[0, m)``, in the order wanted.
    name:
        Label; ``"<parent name>[rows]"`` by default.
    """

    def __init__(self, task: Task, rows: Sequence[int], name: str | None = None) -> None:
        if not isinstance(task, Task):
            raise InvalidArgumentError(f"task must be a Task, got {type(task).__name__}")
        indices = list(rows)
        if not indices or not all(
            isinstance(row, (int, np.integer)) and not isinstance(row, bool) for row in indices
        ):
            raise InvalidArgumentError(f"rows must be one or more integers, got {rows!r}")
        if len(set(indices)) != len(indices) or not all(
            0 <= row < task.dimension for row in indices
        ):
            raise InvalidArgumentError(
                f"rows must be distinct indices in [0, {task.dimension}) for task "
                f"{task.name!r}, got {indices}"
            )
        self.task = task
        self.rows = np.array(indices, dtype=np.intp)
        self.rows.setflags(write=False)
        self.dimension = len(indices)
        self.name = name or f"{task.name}{indices}"

    @property
    def gain(self) -> float:  # type: ignore[override]
        """The parent task's gain (1/s)."""
        return self.task.gain

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """The parent's error rows, shape ``(len(rows),)``."""
        return np.asarray(self.task.compute_error(config)[self.rows])

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """The parent's Jacobian rows, shape ``(len(rows), nv)``."""
        return np.asarray(self.task.compute_jacobian(config)[self.rows])

    def compute_feedforward(self, config: Configuration) -> NDArray[np.float64]:
        """The parent's feed-forward rows, shape ``(len(rows),)``."""
        return np.asarray(self.task.compute_feedforward(config)[self.rows])

    def compute_target_velocity(self, config: Configuration) -> NDArray[np.float64]:
        """The parent's target-velocity rows, shape ``(len(rows),)``."""
        return np.asarray(self.task.compute_target_velocity(config)[self.rows])

    def compute_jacobian_and_target(
        self, config: Configuration
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The rows of the parent's ``compute_jacobian_and_target``."""
        jacobian, target = self.task.compute_jacobian_and_target(config)
        return np.asarray(jacobian[self.rows]), np.asarray(target[self.rows])

    def __repr__(self) -> str:
        return f"TaskRows({self.task!r}, rows={self.rows.tolist()}, name={self.name!r})"
