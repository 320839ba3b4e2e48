"""A priority stack of tasks plus a solver: one control tick's joint velocity and diagnostics."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ._validation import as_nonnegative, as_positive
from .configuration import Configuration
from .exceptions import InvalidArgumentError, UnknownNameError
from .lexicographic import LexicographicResult, LexicographicSolver
from .limits import JointLimits, VelocityBounds
from .nullspace import solve_nullspace
from .qp_backends import QPBackend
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
        Joint limits used by ``"qp"``; built from the model when omitted.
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
        limits: JointLimits | None = None,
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
        self.limits = limits if limits is not None else JointLimits(config.model)
        default_damping = 0.0 if solver == "qp" else 0.1
        self.damping = as_nonnegative(default_damping if damping is None else damping, "damping")
        self._qp = LexicographicSolver(backend, self.damping) if solver == "qp" else None

    def compute_velocity(self, config: Configuration, dt: float) -> TickResult:
        """Joint velocity for one step of ``dt`` seconds from ``config`` (already updated).

        Never returns NaN: when a level is not solved the higher levels' solution is applied
        (``fallback`` says so), and a non-finite solution is replaced by zero velocity.
        """
        dt = as_positive(dt, "dt")
        start = time.perf_counter()
        jacobians = []
        targets = []
        for level in self.levels:
            if len(level.tasks) == 1:  # a copy, as vstack would give, without its overhead
                task = level.tasks[0]
                jacobians.append(np.array(task.compute_jacobian(config), dtype=float))
                targets.append(np.array(task.compute_target_velocity(config), dtype=float))
                continue
            jacobians.append(np.vstack([task.compute_jacobian(config) for task in level.tasks]))
            targets.append(
                np.concatenate([task.compute_target_velocity(config) for task in level.tasks])
            )
        assembled = time.perf_counter()
        pairs = list(zip(jacobians, targets, strict=True))
        bounds: VelocityBounds | None = None
        if self._qp is not None:
            bounds = self.limits.velocity_bounds(config.q, dt)
            solution = self._qp.solve(pairs, bounds.lower, bounds.upper)
        else:
            solution = solve_nullspace(pairs, self.damping)
        solved = time.perf_counter()
        q_dot = solution.x
        fallback = "" if solution.solved else solution.status
        if not np.isfinite(q_dot).all():
            q_dot = np.zeros(self.nv)
            fallback = fallback or "non-finite solution"
        if bounds is not None:
            q_dot = np.clip(q_dot, bounds.lower, bounds.upper)
        timings = TickTimings(
            assembly=assembled - start,
            solve=solved - assembled,
            solve_per_level=tuple(level.solve_time for level in solution.levels),
        )
        return TickResult(
            q_dot=q_dot,
            solution=solution,
            level_names=tuple(level.name for level in self.levels),
            jacobians=tuple(jacobians),
            targets=tuple(targets),
            bounds=bounds,
            fallback=fallback,
            timings=timings,
        )
