"""The priority stack: levels of tasks and inequality constraints, checked against a model, and
assembled once per tick."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .arguments import checked_dataclass
from .configuration import Configuration
from .constraints import InequalityConstraint
from .constraints.tick import CollisionRows, compiled_collision
from .exceptions import InvalidArgumentError, ModelMismatchError, TaskShapeError
from .solver import LevelLayout, StackedLevels
from .stack_checks import check_rows, name_non_finite
from .tasks.rows import TaskRows
from .tasks.slots import SlotTable, assemble_rows
from .tasks.task import Task, as_weight
from .validation import upper_rows_valid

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


class StackAssembly:
    """The levels' rows in one stacked array per tick: every task evaluated once.

    The tasks are a slot table (:class:`~wbc.tasks.slots.SlotTable`): the built-in tasks'
    rows come from one compiled kernel (:func:`~wbc.tasks.slots.assemble_rows`, run inside the
    solver's compiled tick by the controller, or alone by :meth:`assemble`); a prepared task's
    rows from the pre-pass (:meth:`prepare`). A task met more than once (several ``TaskRows``
    of one parent, or the same task in two levels) is evaluated once per tick.
    """

    def __init__(self, levels: Sequence[Level], config: Configuration) -> None:
        self.levels = tuple(levels)
        self.nv = config.nv
        self.layout = LevelLayout(
            [level.dimension for level in self.levels], [level.name for level in self.levels]
        )
        self.names = tuple(level.name for level in self.levels)
        self.rows = self.layout.rows
        items: list[tuple[Task, NDArray[np.intp] | None]] = [
            (item.task, item.rows) if isinstance(item, TaskRows) else (item, None)
            for level in self.levels
            for item in level.tasks
            if isinstance(item, (Task, TaskRows))
        ]
        for task in {id(task): task for task, _ in items}.values():
            check_task(task, config)
        self.constraints = tuple(level.constraints for level in self.levels)
        for constraints in self.constraints:
            for constraint in constraints:
                check_constraint(constraint, config)
        self.has_constraints = any(self.constraints)
        #: The stack's collision constraint when its rows come from the solver's compiled
        #: call (:func:`~wbc.constraints.tick.compiled_collision`), else None.
        self.collision: CollisionRows | None = compiled_collision(
            self.constraints, self.layout.row_counts, self.names
        )
        self._layouts: dict[tuple[int, ...], LevelLayout] = {}
        self.slots = SlotTable(items, config)
        #: Each stack item's task name and row count, in the order of the rows (for messages).
        self._row_names = [
            (task.name, task.dimension if rows is None else rows.shape[0]) for task, rows in items
        ]
        self._prepared = [
            (task, first, first + task.dimension, (task.dimension, self.nv), (task.dimension,))
            for task, first in self.slots.prepared
        ]

    def prepare(self, config: Configuration, dt: float, compiled: bool = True) -> StackedLevels:
        """The pre-pass at ``config`` for a step of ``dt`` s: every prepared task's rows, the
        parameters gathered and the constraints' rows (but :attr:`collision`'s with
        ``compiled``: the solver's compiled call counts them, the levels returned have none).
        The levels returned hold the constraints' rows and arrays for the tasks' rows, which
        :func:`assemble_rows` fills (with :meth:`kernel_arguments`; then :meth:`check` if it
        found a non-finite value)."""
        slots = self.slots
        for task, first, end, jacobian_shape, target_shape in self._prepared:
            outputs = task.compute_rows(config)
            if (
                type(outputs) is not tuple
                or len(outputs) != 2
                or getattr(outputs[0], "shape", None) != jacobian_shape
                or getattr(outputs[1], "shape", None) != target_shape
            ):  # the common case checked inline; the error names the method and shapes
                check_rows(task, outputs, config, jacobian_shape, target_shape)
            slots.jacobians[first:end] = outputs[0]
            slots.velocities[first:end] = outputs[1]
        slots.gather()
        A = np.empty((self.rows, self.nv))
        b = np.empty(self.rows)
        if not self.has_constraints:
            return StackedLevels.filled(A, b, self.layout)
        if self.collision is not None and compiled:
            self.collision.prepare(config, dt)  # its rows: in the compiled call
            return StackedLevels.filled(A, b, self.layout)
        C, d, counts = self._inequalities(config, dt)
        layout = self._layouts.get(counts)
        if layout is None:
            layout = self._layouts[counts] = LevelLayout(
                self.layout.row_counts, self.layout.names, counts
            )
        return StackedLevels.filled(A, b, layout, C, d)

    def kernel_arguments(self, config: Configuration) -> tuple[Any, ...]:
        """The arguments of :func:`~wbc.tasks.slots.assemble_rows` but ``A`` and ``b``, at
        ``config`` (after :meth:`prepare`)."""
        slots = self.slots
        return (
            slots.table, slots.row_map, slots.parameters, config.frame_placements,
            config.joint_jacobians, config.joint_supports, config.q, slots.jacobians,
            slots.velocities,
        )  # fmt: skip

    def assemble(self, config: Configuration, dt: float) -> StackedLevels:
        """Every task's Jacobian and desired velocity and every constraint's rows at ``config``
        for a step of ``dt`` seconds, stacked and validated (the pre-pass and the assembly
        kernel, outside the solver's tick: the null-space method)."""
        problem = self.prepare(config, dt, compiled=False)
        slots = self.slots
        finite = assemble_rows(
            slots.table, slots.row_map, slots.parameters, config.frame_placements,
            config.joint_jacobians, config.joint_supports, config.q, slots.jacobians,
            slots.velocities, problem.A, problem.b,
        )  # fmt: skip
        if not finite or (
            problem.layout.inequality_rows and not upper_rows_valid(problem.C, problem.d)
        ):
            self.check(problem)
        return problem

    def check(self, problem: StackedLevels) -> None:
        """Raise for a non-finite value of ``problem``, naming the task (or the level of a
        constraint's row): :class:`~wbc.exceptions.NonFiniteTaskError` or
        :class:`~wbc.exceptions.InvalidArgumentError`."""
        name_non_finite(self._row_names, self.layout, problem.A, problem.b)
        problem.check_values()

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
