"""The priority stack: levels of tasks and inequality constraints, checked against a model, and
assembled once per tick."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .arguments import checked_dataclass
from .configuration import Configuration
from .constraints import InequalityConstraint
from .exceptions import InvalidArgumentError, ModelMismatchError, TaskShapeError
from .solver import LevelLayout, StackedLevels
from .stack_checks import check_rows, name_non_finite
from .tasks.rows import TaskRows
from .tasks.task import Task, as_weight

#: What a level may hold: tasks, some rows of a task, or inequality constraints.
StackItem = Task | TaskRows | InequalityConstraint

#: How closely a task's ``compute_rows`` must agree with its ``compute_jacobian`` and
#: ``compute_desired_velocity`` at construction (relative and absolute).
AGREEMENT = 1e-9


def check_item(item: object) -> StackItem:
    """``item`` if it is a usable stack item; a clear error otherwise."""
    if isinstance(item, TaskRows):
        return item
    if not isinstance(item, Task):
        if isinstance(item, InequalityConstraint):
            return item
        raise InvalidArgumentError(
            f"a level holds Task, TaskRows or InequalityConstraint objects, got "
            f"{type(item).__name__} {item!r}"
        )
    if not all(hasattr(item, attribute) for attribute in ("name", "gain", "model", "row_weight")):
        raise InvalidArgumentError(
            f"the {type(item).__name__} object was not initialised as a Task: its __init__ must "
            f"call super().__init__(gain, name) (or super().__init__(gain, name, config.model))"
        )
    return item


@checked_dataclass
@dataclass(frozen=True)
class Level:
    """One priority level: tasks (or rows of tasks) stacked into one least-squares objective."""

    tasks: tuple[StackItem, ...]
    name: str

    @classmethod
    def of(cls, tasks: StackItem | Sequence[StackItem], name: str | None = None) -> Level:
        """A level from one item or a sequence of them; named after its items by default."""
        single = isinstance(tasks, (Task, TaskRows, InequalityConstraint))
        items: tuple[object, ...] = (tasks,) if single else tuple(tasks)  # type: ignore[arg-type]
        if not items:
            raise InvalidArgumentError(f"a level needs one or more tasks, got {tasks!r}")
        checked = tuple(check_item(item) for item in items)
        return cls(checked, name or "+".join(item.name for item in checked))

    @property
    def dimension(self) -> int:
        """Number of equality rows of the level (its tasks' rows)."""
        return sum(item.dimension for item in self.tasks if isinstance(item, (Task, TaskRows)))

    @property
    def constraints(self) -> tuple[InequalityConstraint, ...]:
        """The level's inequality constraints."""
        return tuple(item for item in self.tasks if not isinstance(item, (Task, TaskRows)))


def check_constraint(constraint: InequalityConstraint, config: Configuration) -> None:
    """Refuse a constraint built for another model, or with a bad ``max_rows``."""
    model = constraint.model
    if model is not None and model is not config.model and model != config.model:
        raise ModelMismatchError(
            f"constraint {constraint.name!r} was built for another model than the "
            f"controller's ({config.model.name!r}, nv = {config.nv})"
        )
    if not isinstance(constraint.max_rows, int) or constraint.max_rows < 0:
        raise InvalidArgumentError(
            f"constraint {constraint.name!r}: max_rows must be an integer >= 0, got "
            f"{constraint.max_rows!r}"
        )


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
    as_weight(task.weight, task.dimension, f"task {task.name!r}: weight")
    rows = task.compute_rows(config)
    check_rows(task, rows, config, (task.dimension, config.nv), (task.dimension,))
    methods = (task.compute_jacobian(config), task.compute_desired_velocity(config))
    for method, value, reference in zip(
        ("Jacobian", "desired velocity"), rows, methods, strict=True
    ):
        if not np.allclose(value, reference, rtol=AGREEMENT, atol=AGREEMENT):
            raise InvalidArgumentError(
                f"task {task.name!r}: compute_rows' {method} differs from compute_jacobian's and "
                f"compute_desired_velocity's (by up to "
                f"{float(np.max(np.abs(np.subtract(value, reference)))):.3g}): a built-in task "
                f"computes its rows in one compiled call, so a method set on an instance is not "
                f"seen; subclass the task (or Task) and override the method instead"
            )


class _Slot(NamedTuple):
    """One stack item in the assembly, in the order of the stacked rows: the task evaluated,
    which of its rows are kept (None: all), whether its outputs are shared with other slots."""

    task: Task
    rows: NDArray[np.intp] | None
    shared: bool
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

        def source(item: Task | TaskRows) -> Task:
            return item.task if isinstance(item, TaskRows) else item

        task_items = [
            [item for item in level.tasks if isinstance(item, (Task, TaskRows))]
            for level in self.levels
        ]
        unique = {id(source(item)): source(item) for items in task_items for item in items}
        for task in unique.values():
            check_task(task, config)
        self.constraints = tuple(level.constraints for level in self.levels)
        for constraints in self.constraints:
            for constraint in constraints:
                check_constraint(constraint, config)
        self.has_constraints = any(self.constraints)
        self._layouts: dict[tuple[int, ...], LevelLayout] = {}
        uses = Counter(id(source(item)) for items in task_items for item in items)
        self._slots = []
        for items in task_items:
            for item in items:
                task = source(item)
                rows = item.rows if isinstance(item, TaskRows) else None
                self._slots.append(
                    _Slot(
                        task, rows, uses[id(task)] > 1, (task.dimension, self.nv),
                        (task.dimension,),
                    )
                )  # fmt: skip

    def assemble(self, config: Configuration, dt: float) -> StackedLevels:
        """Every task's Jacobian and desired velocity and every constraint's rows at ``config``
        for a step of ``dt`` seconds, stacked and validated."""
        jacobians: list[NDArray[np.float64]] = []
        targets: list[NDArray[np.float64]] = []
        weights: list[tuple[int, int, float | NDArray[np.float64], NDArray[np.intp] | None]] = []
        row = 0
        shared: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        for task, rows, is_shared, jacobian_shape, target_shape in self._slots:
            outputs = shared.get(id(task)) if is_shared else None
            if outputs is None:
                outputs = task.compute_rows(config)
                if (
                    type(outputs) is not tuple
                    or len(outputs) != 2
                    or getattr(outputs[0], "shape", None) != jacobian_shape
                    or getattr(outputs[1], "shape", None) != target_shape
                ):  # the common case checked inline; the error names the method and shapes
                    check_rows(task, outputs, config, jacobian_shape, target_shape)
                if is_shared:
                    shared[id(task)] = outputs
            jacobian, target = outputs
            if rows is None:
                jacobians.append(jacobian)
                targets.append(target)
                end = row + target_shape[0]
            else:
                jacobians.append(jacobian[rows])
                targets.append(target[rows])
                end = row + rows.shape[0]
            weight = task.row_weight
            if weight is not None:
                weights.append((row, end, weight, rows))
            row = end
        # One copy per stack (into C-ordered float64 arrays, whatever the tasks' layouts).
        jacobian_stack = np.empty((self.rows, self.nv))
        target_stack = np.empty(self.rows)
        if jacobians:
            np.concatenate(jacobians, out=jacobian_stack)
            np.concatenate(targets, out=target_stack)
        for start, end, weight, rows in weights:
            if isinstance(weight, float):
                target_stack[start:end] *= weight
                jacobian_stack[start:end] *= weight
                continue
            scale = weight if rows is None else weight[rows]
            target_stack[start:end] *= scale
            jacobian_stack[start:end] *= scale[:, None]
        try:
            if not self.has_constraints:
                return StackedLevels.assembled(jacobian_stack, target_stack, self.layout)
            C, d, counts = self._inequalities(config, dt)
            layout = self._layouts.get(counts)
            if layout is None:
                layout = self._layouts[counts] = LevelLayout(
                    self.layout.row_counts, self.layout.names, counts
                )
            return StackedLevels.assembled(jacobian_stack, target_stack, layout, C, d)
        except InvalidArgumentError:  # a non-finite value: say which task or constraint
            slots = [(slot.task.name, slot.target_shape[0] if slot.rows is None
                      else slot.rows.shape[0]) for slot in self._slots]  # fmt: skip
            name_non_finite(slots, self.layout, jacobian_stack, target_stack)
            raise

    def _inequalities(
        self, config: Configuration, dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], tuple[int, ...]]:
        """Every level's constraint rows stacked, and how many each level has."""
        matrices = []
        bounds = []
        counts = []
        for constraints in self.constraints:
            count = 0
            for constraint in constraints:
                C, d = constraint.compute_inequalities(config, dt)
                shape = getattr(C, "shape", None)
                rows = shape[0] if isinstance(shape, tuple) and len(shape) == 2 else -1
                if (
                    rows < 0
                    or shape != (rows, self.nv)
                    or getattr(d, "shape", None) != (rows,)
                    or rows > constraint.max_rows
                ):
                    raise TaskShapeError(
                        f"constraint {constraint.name!r}: compute_inequalities must return C of "
                        f"shape (k, {self.nv}) and d of shape (k,) with k <= max_rows = "
                        f"{constraint.max_rows}, got {getattr(C, 'shape', None)} and "
                        f"{getattr(d, 'shape', None)}"
                    )
                matrices.append(C)
                bounds.append(d)
                count += rows
            counts.append(count)
        if not matrices:
            return np.zeros((0, self.nv)), np.zeros(0), tuple(counts)
        return (
            np.concatenate(matrices, dtype=np.float64),
            np.concatenate(bounds, dtype=np.float64),
            tuple(counts),
        )
