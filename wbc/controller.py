"""A priority stack of tasks plus a solver: one control tick's joint velocity and diagnostics.

One tick (:meth:`Controller.compute_velocity`), each step in its own module:

1. the caller has run :meth:`Configuration.update` (the kinematics, once);
2. the stack's Python pre-pass (:meth:`~wbc.stack.StackAssembly.prepare`): the rows of the
   tasks that are Python's (a user's task, a subclass of a built-in one), the tasks' parameter
   blocks gathered, the constraints' rows;
3. the limits' Python pre-pass fills the rows of its table that are Python's (a user's limit,
   non-vector joints: :class:`~wbc.limits.LimitTable`);
4. in one compiled call, the built-in tasks' rows are assembled into the levels
   (:mod:`wbc.tasks.slots`), the limits' table is evaluated into the box and the levels are
   solved in priority order (:mod:`wbc.solver`);
5. the command is made safe and remembered (:class:`~wbc.limits.CommandHistory`), and
   returned with its diagnostics as a :class:`TickResult`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from .arguments import checked_arguments
from .configuration import Configuration
from .exceptions import InvalidArgumentError, SolverError, UnknownNameError
from .gates import BandGate
from .limits import CommandHistory, Limit, LimitTable, default_limits
from .solver import (
    Box,
    LexicographicResult,
    LexicographicSolver,
    QPBackend,
    StackedLevels,
    solve_nullspace_stacked,
)
from .stack import Level, StackAssembly, StackItem
from .tick_results import Fallback, TickResult, TickTimings
from .validation import as_nonnegative, as_positive

#: Names accepted by :class:`Controller` for ``solver``.
SOLVERS = ("qp", "nullspace")
#: The controller's singularity band (``singularity_band``), opened on stalled levels only.
DEFAULT_SINGULARITY_BAND = 0.1


class Controller:
    """Strict-priority velocity controller over an ordered list of levels.

    Parameters
    ----------
    config:
        The kinematics cache of the robot; every task must be built on this model (checked,
        as are the shapes of every task's outputs).
    stack:
        The priority stack, most important first: each item a :class:`~wbc.stack.Level`, a
        task, a :class:`~wbc.tasks.TaskRows`, or a sequence of them (stacked into one level).
    solver:
        ``"qp"``: the lexicographic hierarchy under the limits' box; ``"nullspace"``: damped
        null-space projections (no bounds).
    limits:
        :class:`~wbc.limits.Limit` objects whose boxes bound ``q_dot``, in priority order; the
        model's velocity and position limits when omitted. ``"qp"`` only: the null-space method
        has no bounds, so ``limits`` with ``solver="nullspace"`` is refused
        (:class:`~wbc.exceptions.InvalidArgumentError`) rather than ignored.
    damping:
        ``"qp"``: Tikhonov term of every level (0 by default); ``"nullspace"``: gamma (0.1).
    backend:
        QP backend for ``"qp"``: ``"proxqp"``, a ``qpsolvers`` solver name, or a backend object.
    strict:
        Raise :class:`~wbc.exceptions.SolverError` when a level is not solved, instead of
        applying the higher levels' solution.
    singularity_band:
        ``"qp"`` only, in ``[0, 1)`` (:data:`DEFAULT_SINGULARITY_BAND` by default): the widest
        singularity band of :class:`~wbc.solver.LexicographicSolver`, opened on a level only
        while that level stalls (:class:`~wbc.gates.BandGate`): an arm stretched toward an
        unreachable target settles, one that converges is solved exactly. 0: the exact
        hierarchy on every tick (docs/hierarchy.md).
    """

    @checked_arguments
    def __init__(
        self,
        config: Configuration,
        stack: Sequence[Level | StackItem | Sequence[StackItem]],
        solver: str = "qp",
        limits: Sequence[Limit] | None = None,
        damping: float | None = None,
        backend: str | QPBackend = "proxqp",
        strict: bool = False,
        singularity_band: float | None = None,
    ) -> None:
        if solver not in SOLVERS:
            raise UnknownNameError("solver", solver, SOLVERS)
        self.levels = tuple(item if isinstance(item, Level) else Level.of(item) for item in stack)
        if not self.levels:
            raise InvalidArgumentError("the priority stack needs at least one level")
        if solver == "nullspace" and limits is not None:
            raise InvalidArgumentError(
                "the null-space method has no bounds, so it cannot honour limits: use "
                "solver='qp' with limits, or omit limits with solver='nullspace'"
            )
        self.solver = solver
        self.nv = config.nv
        self.model = config.model
        self.strict = bool(strict)
        self.limits = tuple(default_limits(config.model) if limits is None else limits)
        for limit in self.limits:
            if not isinstance(limit, Limit):
                raise InvalidArgumentError(
                    f"limits must be Limit objects (a name and bounds(config, dt, history)), "
                    f"got {type(limit).__name__}"
                )
        default_damping = 0.0 if solver == "qp" else 0.1
        self.damping = as_nonnegative(default_damping if damping is None else damping, "damping")
        if solver == "nullspace" and singularity_band:
            raise InvalidArgumentError(
                "singularity_band is a rule of the 'qp' hierarchy: use solver='qp' with it, or "
                "omit it with solver='nullspace'"
            )
        band = DEFAULT_SINGULARITY_BAND if singularity_band is None else singularity_band
        self._qp = (
            LexicographicSolver(backend, self.damping, singularity_band=band)
            if solver == "qp"
            else None
        )
        self._gate = BandGate(self._qp.singularity_band) if self._qp is not None else None
        if self._gate is not None and self._gate.band == 0.0:
            self._gate = None  # the exact hierarchy: no band to open
        self._assembly = StackAssembly(self.levels, config)
        if solver == "nullspace" and self._assembly.has_constraints:
            raise InvalidArgumentError(
                "the null-space method has no inequality rows: use solver='qp' with "
                "inequality constraints"
            )
        self.history = CommandHistory(config.nv)
        self._limit_table = LimitTable(self.limits, config.nv)

    @property
    def band_gate(self) -> BandGate | None:
        """The gate that opens each level's singularity band while it stalls (None: the
        null-space method, or ``singularity_band=0``)."""
        return self._gate

    def reset(self) -> None:
        """The robot is at rest: forget the previous commands (see :class:`CommandHistory`)
        and the levels' progress (every singularity band closed)."""
        self.history.reset()
        if self._gate is not None:
            self._gate.reset()

    def compute_velocity(self, config: Configuration, dt: float) -> TickResult:
        """Joint velocity for one step of ``dt`` seconds (s) from ``config`` (already updated).

        Never returns NaN: when a level is not solved the higher levels' solution is applied
        (``fallback`` says so; with ``strict=True`` a :class:`SolverError` is raised instead).
        """
        if not (type(dt) is float and 0.0 < dt < math.inf):  # the common case, checked cheaply
            dt = as_positive(dt, "dt")
        if config.model is not self.model:
            raise InvalidArgumentError("config is a configuration of another model")
        start = time.perf_counter()
        if self._qp is None:
            problem = self._assembly.assemble(config, dt)
        else:
            problem = self._assembly.prepare(config, dt)  # the rows: in the compiled call
        assembled = time.perf_counter()
        bounds = None
        if self._qp is not None:
            if self._limit_table.has_pre_pass:
                self._limit_table.prepare(config, dt, self.history)
            bounds = Box(np.empty(self.nv), np.empty(self.nv))  # the compiled call writes it
        solution = self._solve(problem, bounds, dt, config)
        rows = self._assembly.collision
        if rows is not None and rows.last_problem is not None and self._qp is not None:
            problem = rows.last_problem  # with the tick's collision rows
        solved = time.perf_counter()
        q_dot, fallback = self._command(solution, bounds)
        self.history.record(q_dot, dt)
        timings = TickTimings(assembled - start, solved - assembled, None, solution)  # lazy
        return TickResult(q_dot, solution, self._assembly.names, problem, bounds, fallback, timings)

    def bounds(self, config: Configuration, dt: float) -> Box:
        """The intersection of the limits' boxes for a step of ``dt`` s from ``config``: the
        limits' table, as a tick evaluates it (:class:`~wbc.limits.LimitTable`)."""
        return self._limit_table.bounds(config, dt, self.history)

    def _solve(
        self, problem: StackedLevels, bounds: Box | None, dt: float, config: Configuration
    ) -> LexicographicResult:
        """The levels solved; with the ``"qp"`` solver the limits' table (its pre-pass done)
        is evaluated into ``bounds`` in the same compiled call."""
        if self._qp is None or bounds is None:
            return solve_nullspace_stacked(problem, self.damping)
        limits = self._limit_table.kernel_arguments(config, dt, self.history)
        assembly = self._assembly.kernel_arguments(config)
        rows = self._assembly.collision  # counted in the compiled call (resumed for coal)
        try:
            if self._gate is None:
                return self._qp.solve_stacked(
                    problem, bounds, limits=limits, assembly=assembly, rows=rows
                )
            state, bands = self._gate.prepare(len(self.levels))
            return self._qp.solve_gated(
                problem, bounds, state, bands, self._gate.band, dt, limits, assembly, rows
            )
        except InvalidArgumentError:  # a non-finite row: say which task or constraint
            self._assembly.check(problem)
            raise

    def _command(
        self, solution: LexicographicResult, bounds: Box | None
    ) -> tuple[NDArray[np.float64], Fallback]:
        """The command to apply: the solution (inside the box), or a safe one."""
        solved = solution.solved
        if not solved and self.strict:
            raise SolverError(f"the tick was not solved: {solution.status}")
        q_dot = solution.x
        fallback = Fallback.NONE if solved else Fallback.HIGHER_LEVELS
        if not solution.finite:
            if self.strict:
                raise SolverError("the solution is not finite")
            q_dot = np.zeros(self.nv)
            fallback = Fallback.ZERO_VELOCITY
            if bounds is not None:
                q_dot = np.minimum(np.maximum(q_dot, bounds.lower), bounds.upper)
        return q_dot, fallback
