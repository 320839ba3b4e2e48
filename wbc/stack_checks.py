"""The stack's checks of what its tasks return: shapes (:func:`check_rows`) and values
(:func:`name_non_finite`), with errors that name the task and the method or quantity."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from .configuration import Configuration
from .exceptions import NonFiniteTaskError, TaskShapeError
from .solver import LevelLayout
from .tasks.task import Task


def name_non_finite(
    slots: Sequence[tuple[str, int]],
    layout: LevelLayout,
    jacobians: NDArray[np.float64],
    targets: NDArray[np.float64],
) -> None:
    """Raise :class:`~wbc.exceptions.NonFiniteTaskError` for the first task whose rows of the
    stacked ``jacobians`` (m, nv) or desired velocities ``targets`` (m,) are not finite
    (``slots``: each stack item's task name and row count, in the order of the rows); return
    when every task's rows are finite (the fault is then a constraint's, which the solver's
    check names)."""
    starts = np.asarray(layout.row_starts)
    row = 0
    for name, count in slots:
        rows = slice(row, row + count)
        level = int(np.searchsorted(starts, row, side="right")) - 1
        for quantity, values in (
            ("desired velocity (compute_desired_velocity: gain x error + feed-forward)",
             targets[rows]),
            ("Jacobian (compute_jacobian)", jacobians[rows]),
        ):  # fmt: skip
            if not np.isfinite(values).all():
                raise NonFiniteTaskError(
                    f"task {name!r} ({layout.label(level)}): its {quantity} is not finite at "
                    f"this configuration: {np.array2string(values, threshold=12)}. Check its "
                    f"target (set_target) and the configuration; no command was computed, so "
                    f"the robot must be stopped or commanded by the caller this tick"
                )
        row += count


def check_rows(
    task: Task,
    outputs: object,
    config: Configuration,
    jacobian_shape: tuple[int, int],
    target_shape: tuple[int],
) -> None:
    """Refuse ``compute_rows`` outputs that are not a Jacobian and a desired velocity; the
    message names ``compute_jacobian`` or ``compute_desired_velocity`` when that method gives
    the wrong shape too (``compute_rows`` calls it), else ``compute_rows``."""
    if not (isinstance(outputs, tuple) and len(outputs) == 2):
        raise TaskShapeError(
            f"task {task.name!r}: compute_rows must return a tuple (Jacobian, desired "
            f"velocity), got {type(outputs).__name__}"
        )
    methods = ("compute_jacobian", "compute_desired_velocity")
    for method, value, shape in zip(methods, outputs, (jacobian_shape, target_shape), strict=True):
        actual = getattr(value, "shape", None)
        if actual != shape:
            called = getattr(getattr(task, method)(config), "shape", None)
            name = method if called != shape else "compute_rows"
            raise TaskShapeError(
                f"task {task.name!r}: {name} must return an array of shape {shape}, got "
                f"{type(value).__name__} of shape {actual}"
            )
