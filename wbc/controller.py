"""A priority stack of tasks plus a solver: one control tick's joint velocity and diagnostics."""

from __future__ import annotations

import itertools
import math
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ._kernels import all_finite, finite_vector
from ._validation import as_nonnegative, as_positive
from .configuration import Configuration
from .exceptions import InvalidArgumentError, UnknownNameError
from .lexicographic import LexicographicSolver
from .limits import CommandHistory, Limit, VelocityBounds, default_limits, intersect
from .nullspace import solve_nullspace
from .qp_backends import QPBackend
from .results import LexicographicResult
from .tasks.rows import TaskRows
from .tasks.task import Task

#: Names accepted by :class:`Controller` for ``solver``.
SOLVERS = ("qp", "nullspace")


@dataclass(frozen=True)
class Level:
    """One priority level: tasks stacked into a single least-squares objective."""

    tasks: tuple[Task, ...]
    name: str

    @classmethod
    def of(cls, tasks: Task | Sequence[Task], name: str | None = None) -> Level:
        """A level from one task or a sequence of tasks; named after its tasks by default."""
        task_tuple = (tasks,) if isinstance(tasks, Task) else tuple(tasks)
        if not task_tuple or not all(isinstance(task, Task) for task in task_tuple):
            raise InvalidArgumentError(f"a level needs one or more Task objects, got {tasks!r}")
        return cls(task_tuple, name or "+".join(task.name for task in task_tuple))

    @property
    def dimension(self) -> int:
        """Number of rows of the level."""
        return sum(task.dimension for task in self.tasks)


class _TaskSlot(NamedTuple):
    """One task of the stack in :meth:`Controller.compute_velocity`: what to evaluate (the task,
    or the parent of shared ``TaskRows``), which of its rows to keep (None: all), and where.
    (A named tuple: the tick unpacks it, which is cheaper than seven attribute reads.)"""

    task: Task
    rows: NDArray[np.intp] | None
    shared: bool
    first: int
    end: int
    jacobian_shape: tuple[int, int]
    target_shape: tuple[int]


@dataclass(frozen=True)
class TickTimings:
    """Wall time of the phases of one tick (seconds); ``solve_per_level`` has one per level."""

    assembly: float
    solve: float
    solve_per_level: tuple[float, ...]


@dataclass(frozen=True)
class TickResult:
    """One tick's command and diagnostics.

    Attributes
    ----------
    q_dot:
        Joint velocity to apply, shape ``(nv,)``; always finite and inside ``bounds``.
    solution:
        The solver's :class:`~wbc.lexicographic.LexicographicResult` (residuals, statuses).
    level_names:
        Names of the levels, in priority order.
    jacobians, targets:
        Each level's stacked Jacobian ``(m_k, nv)`` and desired task velocity ``(m_k,)``.
    bounds:
        The velocity box used (``None`` for the unbounded null-space method).
    fallback:
        Empty when the full solution was applied; otherwise why a safe command was used.
    """

    q_dot: NDArray[np.float64]
    solution: LexicographicResult
    level_names: tuple[str, ...]
    jacobians: tuple[NDArray[np.float64], ...]
    targets: tuple[NDArray[np.float64], ...]
    bounds: VelocityBounds | None
    fallback: str
    timings: TickTimings

    @property
    def residuals(self) -> NDArray[np.float64]:
        """``||J_k q_dot - x_dot_k||`` per level, shape ``(p,)``."""
        return self.solution.residuals


class Controller:
    """Strict-priority velocity controller over an ordered list of levels.

    Parameters
    ----------
    stack:
        The priority stack, most important first: each item a :class:`Level`, a task, or a
        sequence of tasks (stacked into one level). Reordering the list reorders priorities.
    solver:
        ``"qp"``: the lexicographic ProxQP hierarchy with joint-limit bounds; ``"nullspace"``: the
        report's damped null-space projections (no bounds).
    limits:
        The :class:`~wbc.limits.Limit` objects whose boxes bound ``q_dot`` (``"qp"`` only), in
        priority order; the model's velocity and position limits when omitted.
    damping:
        ``"qp"``: Tikhonov term of every level (0 by default); ``"nullspace"``: the report's gamma.
    backend:
        QP backend for ``"qp"``: ``"proxqp"`` or a ``qpsolvers`` solver name.
    """

    def __init__(
        self,
        config: Configuration,
        stack: Sequence[Level | Task | Sequence[Task]],
        solver: str = "qp",
        limits: Sequence[Limit] | None = None,
        damping: float | None = None,
        backend: str | QPBackend = "proxqp",
    ) -> None:
        if solver not in SOLVERS:
            raise UnknownNameError("solver", solver, SOLVERS)
        self.levels = tuple(item if isinstance(item, Level) else Level.of(item) for item in stack)
        if not self.levels:
            raise InvalidArgumentError("the priority stack needs at least one level")
        for level in self.levels:
            for task in level.tasks:
                if task.compute_jacobian(config).shape != (task.dimension, config.nv):
                    raise InvalidArgumentError(
                        f"task {task.name!r} gives a Jacobian of the wrong shape for this model"
                    )
        self.solver = solver
        self.nv = config.nv
        self.limits = tuple(default_limits(config.model) if limits is None else limits)
        for limit in self.limits:
            if not isinstance(limit, Limit):
                raise InvalidArgumentError(
                    f"limits must be Limit objects (a name and bounds(config, dt, history)), "
                    f"got {type(limit).__name__}"
                )
        self.history = CommandHistory(config.nv)
        default_damping = 0.0 if solver == "qp" else 0.1
        self.damping = as_nonnegative(default_damping if damping is None else damping, "damping")
        self._qp = LexicographicSolver(backend, self.damping) if solver == "qp" else None
        rows = np.cumsum([0] + [level.dimension for level in self.levels]).tolist()
        self._rows = rows[-1]
        self._level_rows = tuple(itertools.pairwise(rows))
        self._row_counts = tuple(level.dimension for level in self.levels)
        self._level_names = tuple(level.name for level in self.levels)
        self._task_rows = self._plan_rows()

    def _plan_rows(self) -> list[_TaskSlot]:
        """Where every task's rows go in the stacked arrays, and which tasks to evaluate once.

        A task met more than once in the stack (several ``TaskRows`` of one parent, or the same
        task object in two levels) is evaluated once per tick and its rows copied.
        """

        def source(task: Task) -> Task:
            return task.task if isinstance(task, TaskRows) else task

        uses = Counter(id(source(task)) for level in self.levels for task in level.tasks)
        slots = []
        first = 0
        for level in self.levels:
            for task in level.tasks:
                shared = uses[id(source(task))] > 1
                evaluated = source(task) if shared else task
                rows = task.rows if shared and isinstance(task, TaskRows) else None
                slots.append(
                    _TaskSlot(
                        evaluated, rows, shared, first, first + task.dimension,
                        (evaluated.dimension, self.nv), (evaluated.dimension,),
                    )
                )  # fmt: skip
                first += task.dimension
        return slots

    def _assemble_checked(
        self, config: Configuration
    ) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
        """Every level's Jacobian and target, stacked as given (for the solver to check)."""
        jacobians = []
        targets = []
        for level in self.levels:
            if len(level.tasks) == 1:  # a copy, as vstack would give
                task = level.tasks[0]
                jacobians.append(np.array(task.compute_jacobian(config), dtype=float))
                targets.append(np.array(task.compute_target_velocity(config), dtype=float))
                continue
            jacobians.append(np.vstack([task.compute_jacobian(config) for task in level.tasks]))
            targets.append(
                np.concatenate([task.compute_target_velocity(config) for task in level.tasks])
            )
        return jacobians, targets

    def reset(self) -> None:
        """The robot is at rest: forget the previous commands (see :class:`CommandHistory`)."""
        self.history.reset()

    def _bounds(self, config: Configuration, dt: float) -> VelocityBounds:
        return intersect([limit.bounds(config, dt, self.history) for limit in self.limits], self.nv)

    def compute_velocity(self, config: Configuration, dt: float) -> TickResult:
        """Joint velocity for one step of ``dt`` seconds from ``config`` (already updated).

        Never returns NaN: when a level is not solved the higher levels' solution is applied
        (``fallback`` says so), and a non-finite solution is replaced by zero velocity.
        """
        if not (type(dt) is float and 0.0 < dt < math.inf):  # the common case, checked cheaply
            dt = as_positive(dt, "dt")
        start = time.perf_counter()
        # Every level's rows go into one fresh stacked array (the levels' Jacobians and targets
        # are views of it): one finiteness check, and the residuals in one product.
        stacked_jacobian = np.empty((self._rows, self.nv))
        stacked_target = np.empty(self._rows)
        well_formed = True
        shared: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        for task, rows, is_shared, first, end, jacobian_shape, target_shape in self._task_rows:
            outputs = shared.get(id(task)) if is_shared else None
            if outputs is None:
                outputs = task.compute_jacobian_and_target(config)
                if is_shared:
                    shared[id(task)] = outputs
            jacobian, target = outputs
            if (
                getattr(jacobian, "shape", None) != jacobian_shape
                or getattr(target, "shape", None) != target_shape
            ):
                well_formed = False  # the solver's checks below say what is wrong
                break
            if rows is None:
                stacked_jacobian[first:end] = jacobian
                stacked_target[first:end] = target
            else:
                stacked_jacobian[first:end] = jacobian[rows]
                stacked_target[first:end] = target[rows]
        jacobians = [stacked_jacobian[first:last] for first, last in self._level_rows]
        targets = [stacked_target[first:last] for first, last in self._level_rows]
        assembled = time.perf_counter()
        bounds: VelocityBounds | None = None
        if not well_formed or not all_finite(stacked_jacobian, stacked_target):
            # Some task gave a malformed or non-finite level: the checked path (which raises
            # the usual error naming the level), with every level assembled as before.
            jacobians, targets = self._assemble_checked(config)
            pairs = list(zip(jacobians, targets, strict=True))
            if self._qp is not None:
                bounds = self._bounds(config, dt)
                solution = self._qp.solve(pairs, bounds.lower, bounds.upper)
            else:
                solution = solve_nullspace(pairs, self.damping)
        elif self._qp is not None:
            bounds = self._bounds(config, dt)
            solution = self._qp._solve_checked(
                list(zip(jacobians, targets, strict=True)), bounds.lower, bounds.upper,
                (stacked_jacobian, stacked_target), self._row_counts,
            )  # fmt: skip
        else:
            solution = solve_nullspace(list(zip(jacobians, targets, strict=True)), self.damping)
        solved = time.perf_counter()
        q_dot = solution.x  # inside the bounds: the solver clips every level's solution
        fallback = "" if solution.solved else solution.status
        if not finite_vector(q_dot):
            q_dot = np.zeros(self.nv)
            fallback = fallback or "non-finite solution"
            if bounds is not None:  # np.clip, without its overhead
                q_dot = np.minimum(np.maximum(q_dot, bounds.lower), bounds.upper)
        self.history.record(q_dot, dt)
        timings = TickTimings(
            assembly=assembled - start,
            solve=solved - assembled,
            solve_per_level=tuple(level.solve_time for level in solution.levels),
        )
        return TickResult(
            q_dot=q_dot,
            solution=solution,
            level_names=self._level_names,
            jacobians=tuple(jacobians),
            targets=tuple(targets),
            bounds=bounds,
            fallback=fallback,
            timings=timings,
        )
