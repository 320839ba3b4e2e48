"""Some rows of a task: one task split over several priority levels."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..arguments import checked_arguments
from ..exceptions import InvalidArgumentError
from .task import Task


class TaskRows:
    """A view of rows ``rows`` of ``task`` for a level of their own (e.g. a position's height
    above its x-y position).

    Not a task: the controller evaluates the parent ``task`` (once per tick, however many
    ``TaskRows`` of it the stack holds) and keeps these rows of its Jacobian and desired
    velocity; the parent's gain and weight apply.

    Parameters
    ----------
    task:
        The parent task (dimension ``m``).
    rows:
        Distinct row indices in ``[0, m)``, in the order wanted.
    name:
        Label; ``"<parent name>[rows]"`` by default.
    """

    @checked_arguments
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
        self.rows: NDArray[np.intp] = np.array(indices, dtype=np.intp)
        self.rows.setflags(write=False)
        self.name = name or f"{task.name}{indices}"

    @property
    def dimension(self) -> int:
        """Number of rows kept."""
        return int(self.rows.shape[0])

    def __repr__(self) -> str:
        return f"TaskRows({self.task!r}, rows={self.rows.tolist()}, name={self.name!r})"
