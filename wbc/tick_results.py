"""What one control tick returns: the command and its diagnostics (:class:`TickResult`), the
tick's times (:class:`TickTimings`), what a failed level fell back to (:class:`Fallback`), and the
protocol of a velocity controller (:class:`VelocityController`), :class:`~wbc.Controller`'s."""

from __future__ import annotations

from enum import StrEnum
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from .configuration import Configuration
from .exceptions import InvalidArgumentError
from .limits import CommandHistory
from .solver import Box, LexicographicResult, StackedLevels
from .stack import Level


class Fallback(StrEnum):
    """Whether the tick applied the full solution, and if not, what it applied instead."""

    #: The full solution was applied.
    NONE = "none"
    #: A level was not solved: the higher levels' solution was applied.
    HIGHER_LEVELS = "higher_levels"
    #: The solution was not finite: zero velocity (clipped into the box) was applied.
    ZERO_VELOCITY = "zero_velocity"

    def __bool__(self) -> bool:
        return self is not Fallback.NONE


class TickTimings:
    """Wall time of the phases of one tick (s); ``solve_per_level`` has one entry per level.

    ``assembly``: the stack's Python pre-pass (prepared tasks, the blocks gathered, the
    constraints' rows; the ``"qp"`` solver assembles the built-in tasks' rows inside the
    compiled call, counted in ``solve``). ``solve_per_level`` is given, or read from the
    ``solution`` (:attr:`~wbc.solver.LexicographicResult.solve_times`) when first asked for: a
    control loop that never reads it does not pay for it. Read-only; equal when the three
    values are."""

    __slots__ = ("_assembly", "_per_level", "_solution", "_solve")

    def __init__(
        self,
        assembly: float,
        solve: float,
        solve_per_level: tuple[float, ...] | None = None,
        solution: LexicographicResult | None = None,
    ) -> None:
        if solve_per_level is None and solution is None:
            raise InvalidArgumentError("TickTimings needs solve_per_level or the solution")
        self._assembly = assembly
        self._solve = solve
        self._per_level = solve_per_level
        self._solution = solution

    @property
    def assembly(self) -> float:
        """The stack's Python pre-pass (s)."""
        return self._assembly

    @property
    def solve(self) -> float:
        """The solve, the limits' box and the built-in tasks' rows (s)."""
        return self._solve

    @property
    def solve_per_level(self) -> tuple[float, ...]:
        """Every level's solve time (s), in priority order."""
        if self._per_level is None:
            assert self._solution is not None
            self._per_level = self._solution.solve_times
            self._solution = None
        return self._per_level

    def __reduce__(self) -> tuple[type[TickTimings], tuple[float, float, tuple[float, ...]]]:
        """Pickled (and copied) with its per-level times read."""
        return TickTimings, (self._assembly, self._solve, self.solve_per_level)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TickTimings):
            return NotImplemented
        return (self._assembly, self._solve, self.solve_per_level) == (
            other.assembly, other.solve, other.solve_per_level,
        )  # fmt: skip

    def __hash__(self) -> int:
        return hash((self._assembly, self._solve, self.solve_per_level))

    def __repr__(self) -> str:
        return (
            f"TickTimings(assembly={self._assembly!r}, solve={self._solve!r}, "
            f"solve_per_level={self.solve_per_level!r})"
        )


class TickResult(NamedTuple):
    """One tick's command and diagnostics (an immutable named tuple: one is built per tick).

    Attributes
    ----------
    q_dot:
        Joint velocity to apply, shape ``(nv,)``; always finite and inside ``bounds``.
    solution:
        The solver's :class:`~wbc.solver.LexicographicResult` (residuals, statuses).
    level_names:
        Names of the levels, in priority order.
    problem:
        The levels solved: every level's stacked Jacobian and desired task velocity (see
        :attr:`jacobians` and :attr:`desired_velocities`).
    bounds:
        The velocity box used (``None`` for the unbounded null-space method).
    fallback:
        :attr:`Fallback.NONE` when the full solution was applied (false in a boolean test).
    timings:
        Wall times of the tick's phases.
    """

    q_dot: NDArray[np.float64]
    solution: LexicographicResult
    level_names: tuple[str, ...]
    problem: StackedLevels
    bounds: Box | None
    fallback: Fallback
    timings: TickTimings

    @property
    def residuals(self) -> NDArray[np.float64]:
        """``||J_k q_dot - x_dot_k||`` per level, shape ``(p,)``."""
        return self.solution.residuals

    @property
    def jacobians(self) -> tuple[NDArray[np.float64], ...]:
        """Each level's stacked Jacobian ``(m_k, nv)`` (views of :attr:`problem`)."""
        return tuple(self.problem.level(k)[0] for k in range(len(self.problem)))

    @property
    def desired_velocities(self) -> tuple[NDArray[np.float64], ...]:
        """Each level's desired task velocity ``(m_k,)`` (views of :attr:`problem`)."""
        return tuple(self.problem.level(k)[1] for k in range(len(self.problem)))


class VelocityController(Protocol):
    """What runs a control loop: a stack of levels turned into a joint velocity each tick.

    ``history`` holds the commands the robot received (the last one and its difference; the
    limits that need them read it); :meth:`reset` is called when the robot is at rest.
    """

    levels: tuple[Level, ...]
    history: CommandHistory

    def compute_velocity(self, config: Configuration, dt: float) -> TickResult:
        """The joint velocity for a step of ``dt`` seconds from ``config`` (already updated)."""
        ...

    def reset(self) -> None:
        """The robot is at rest: forget any state kept between ticks (``history`` included)."""
        ...
