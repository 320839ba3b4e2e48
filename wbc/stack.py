"""The priority stack: levels of tasks, checked against a model, and assembled once per tick."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .configuration import Configuration
from .exceptions import InvalidArgumentError, ModelMismatchError, TaskShapeError
from .solver import LevelLayout, StackedLevels
from .tasks.rows import TaskRows
from .tasks.task import Task

#: What a level may hold: tasks, or some rows of a task.
StackItem = Task | TaskRows


def check_item(item: object) -> StackItem:
    """``item`` if it is a usable stack item; a clear error otherwise."""
    if isinstance(item, TaskRows):
        return item
    if not isinstance(item, Task):
        raise InvalidArgumentError(
            f"a level holds Task or TaskRows objects, got {type(item).__name__} {item!r}"
        )
    if not all(hasattr(item, attribute) for attribute in ("name", "gain", "model")):
        raise InvalidArgumentError(
            f"the {type(item).__name__} object was not initialised as a Task: its __init__ must "
            f"call super().__init__(gain, name) (or super().__init__(gain, name, config.model))"
        )
    return item


@dataclass(frozen=True)
class Level:
    """One priority level: tasks (or rows of tasks) stacked into one least-squares objective."""

    tasks: tuple[StackItem, ...]
    name: str

    @classmethod
    def of(cls, tasks: StackItem | Sequence[StackItem], name: str | None = None) -> Level:
        """A level from one item or a sequence of them; named after its items by default."""
        items = (tasks,) if isinstance(tasks, (Task, TaskRows)) else tuple(tasks)
        if not items:
            raise InvalidArgumentError(f"a level needs one or more tasks, got {tasks!r}")
        checked = tuple(check_item(item) for item in items)
        return cls(checked, name or "+".join(item.name for item in checked))

    @property
    def dimension(self) -> int:
        """Number of rows of the level."""
        return sum(item.dimension for item in self.tasks)


def check_task(task: Task, config: Configuration) -> None:
    """Refuse a task built for another model, or whose outputs have the wrong shapes."""
    if task.model is not None and task.model is not config.model and task.model != config.model:
        raise ModelMismatchError(
            f"task {task.name!r} was built for the model {task.model.name!r} (nv = "
            f"{task.model.nv}), not the controller's model {config.model.name!r} (nv = "
            f"{config.nv}): build it on a Configuration of the controller's model"
        )
    expected = {
        "compute_error": (task.dimension,),
        "compute_jacobian": (task.dimension, config.nv),
        "compute_feedforward": (task.dimension,),
        "compute_desired_velocity": (task.dimension,),
    }
    for method, shape in expected.items():
        value = getattr(task, method)(config)
        actual = getattr(value, "shape", None)
        if actual != shape:
            raise TaskShapeError(
                f"task {task.name!r}: {method} must return an array of shape {shape} "
                f"(dimension = {task.dimension}, nv = {config.nv}), got "
                f"{type(value).__name__} of shape {actual}"
            )


class _Slot(NamedTuple):
    """One stack item in the assembly: the task evaluated, which of its rows are kept (None:
    all), whether its outputs are shared with other slots, and where its rows go."""

    task: Task
    rows: NDArray[np.intp] | None
    shared: bool
    first: int
    end: int
    jacobian_shape: tuple[int, int]
    target_shape: tuple[int]


class StackAssembly:
    """The levels' rows in one stacked array per tick: every task evaluated once.

    A task met more than once (several ``TaskRows`` of one parent, or the same task in two
    levels) is evaluated once per tick and its rows copied.
    """

    def __init__(self, levels: Sequence[Level], config: Configuration) -> None:
        self.levels = tuple(levels)
        self.nv = config.nv
        self.layout = LevelLayout(
            [level.dimension for level in self.levels], [level.name for level in self.levels]
        )
        self.names = tuple(level.name for level in self.levels)
        self.rows = self.layout.rows

        def source(item: StackItem) -> Task:
            return item.task if isinstance(item, TaskRows) else item

        for task in {
            id(source(item)): source(item) for level in levels for item in level.tasks
        }.values():
            check_task(task, config)
        uses = Counter(id(source(item)) for level in self.levels for item in level.tasks)
        self._slots = []
        first = 0
        for level in self.levels:
            for item in level.tasks:
                task = source(item)
                rows = item.rows if isinstance(item, TaskRows) else None
                self._slots.append(
                    _Slot(
                        task, rows, uses[id(task)] > 1, first, first + item.dimension,
                        (task.dimension, self.nv), (task.dimension,),
                    )
                )  # fmt: skip
                first += item.dimension

    def assemble(self, config: Configuration) -> StackedLevels:
        """Every task's Jacobian and desired velocity at ``config``, stacked and validated."""
        jacobian_stack = np.empty((self.rows, self.nv))
        target_stack = np.empty(self.rows)
        shared: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        for task, rows, is_shared, first, end, jacobian_shape, target_shape in self._slots:
            outputs = shared.get(id(task)) if is_shared else None
            if outputs is None:
                outputs = (task.compute_jacobian(config), task.compute_desired_velocity(config))
                _check_shape(task, "compute_jacobian", outputs[0], jacobian_shape)
                _check_shape(task, "compute_desired_velocity", outputs[1], target_shape)
                if is_shared:
                    shared[id(task)] = outputs
            jacobian, target = outputs
            if rows is None:
                jacobian_stack[first:end] = jacobian
                target_stack[first:end] = target
            else:
                jacobian_stack[first:end] = jacobian[rows]
                target_stack[first:end] = target[rows]
        return StackedLevels(jacobian_stack, target_stack, self.layout)


def _check_shape(task: Task, method: str, value: object, shape: tuple[int, ...]) -> None:
    actual = getattr(value, "shape", None)
    if actual != shape:
        raise TaskShapeError(
            f"task {task.name!r}: {method} must return an array of shape {shape}, got "
            f"{type(value).__name__} of shape {actual}"
        )
