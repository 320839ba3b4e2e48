"""Typed results of the solvers: per-level statuses, reports and the whole solution."""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray


class LevelStatus(StrEnum):
    """What happened to one level (string-valued, so logs and JSON stay readable)."""

    #: Closed form: the level's optimum keeps every bound inactive (no QP iterations).
    SOLVED_INTERIOR = "SOLVED_INTERIOR"
    #: A bound is active: the compiled active-set method solved the level exactly (its answer
    #: passed the KKT check; ``LevelReport.iterations`` counts its steps).
    SOLVED_ACTIVE_SET = "SOLVED_ACTIVE_SET"
    #: The QP backend solved the level (some bound may be active).
    SOLVED_QP = "SOLVED_QP"
    #: No bounds at all: linear least squares by SVD.
    SOLVED_LEAST_SQUARES = "SOLVED_LEAST_SQUARES"
    #: The damped null-space method's closed form.
    SOLVED_CLOSED_FORM = "SOLVED_CLOSED_FORM"
    #: The higher levels left no freedom: nothing to solve.
    NO_FREE_DIRECTION = "NO_FREE_DIRECTION"
    #: The level has no rows.
    EMPTY = "EMPTY"
    #: The QP backend failed (its own status in ``LevelReport.detail``).
    FAILED = "FAILED"
    #: The solution was not finite.
    NON_FINITE = "NON_FINITE"
    #: A higher level failed, so this one was not solved.
    NOT_ATTEMPTED = "NOT_ATTEMPTED"

    @property
    def solved(self) -> bool:
        """Whether the level's solution is usable."""
        return self not in UNSOLVED


#: The statuses of a level whose solution is not usable.
UNSOLVED = frozenset({LevelStatus.FAILED, LevelStatus.NON_FINITE, LevelStatus.NOT_ATTEMPTED})


class LevelReport(NamedTuple):
    """Diagnostics of one level of a lexicographic solve (an immutable named tuple: one is
    built per level and tick, so it must be cheap).

    Attributes
    ----------
    residual:
        ``||A x - b||`` at the *final* solution (task units).
    violation:
        ``||max(C x - d, 0)||`` at the final solution: how far the level's inequality rows are
        from being met (0 when met, or when the level has none).
    status:
        What happened (:class:`LevelStatus`).
    detail:
        The backend's own status (e.g. ``"PROXQP_SOLVED"``), or why it failed; ``""`` if none.
    iterations:
        QP or active-set iterations (0 for closed forms).
    solve_time:
        The level's wall time (s); levels solved in closed form in one compiled call share that
        call's time equally.
    free_dimension:
        The number of free directions the level could use.
    rank:
        How many of them it fixed.
    """

    residual: float
    violation: float
    status: LevelStatus
    detail: str
    iterations: int
    solve_time: float
    free_dimension: int
    rank: int

    @property
    def solved(self) -> bool:
        """Whether the level's solution is usable."""
        return self.status.solved


class LexicographicResult:
    """Result of a lexicographic (or null-space) solve.

    Attributes
    ----------
    x:
        The solution, shape ``(n,)``: the last successfully solved level's optimum.
    levels:
        One :class:`LevelReport` per level, in priority order (built on first access when the
        solver gave its fields, :meth:`deferred`: a control loop that reads only ``x``, the
        statuses or the residuals never builds them).
    """

    __slots__ = ("_fields", "_levels", "_residuals", "_violations", "_x")

    def __init__(self, x: NDArray[np.float64], levels: Sequence[LevelReport]) -> None:
        self._x = x
        self._levels: tuple[LevelReport, ...] | None = tuple(levels)
        self._fields: Sequence[Sequence[Any]] = [level[2:] for level in self._levels]
        self._residuals: list[float] = [level.residual for level in self._levels]
        self._violations: list[float] = [level.violation for level in self._levels]

    @classmethod
    def deferred(
        cls,
        x: NDArray[np.float64],
        fields: Sequence[Sequence[Any]],
        residuals: list[float],
        violations: list[float],
    ) -> LexicographicResult:
        """A result whose reports are built when first read: per level, the fields of a
        :class:`LevelReport` after its residual and violation (status first), its residual
        and its violation."""
        result = cls.__new__(cls)
        result._x = x
        result._levels = None
        result._fields = fields
        result._residuals = residuals
        result._violations = violations
        return result

    @property
    def x(self) -> NDArray[np.float64]:
        """The solution, shape ``(n,)``."""
        return self._x

    @property
    def levels(self) -> tuple[LevelReport, ...]:
        """One :class:`LevelReport` per level, in priority order."""
        if self._levels is None:
            self._levels = tuple(
                [
                    LevelReport(residual, violation, *fields)
                    for residual, violation, fields in zip(
                        self._residuals, self._violations, self._fields, strict=True
                    )
                ]
            )
        return self._levels

    @property
    def residuals(self) -> NDArray[np.float64]:
        """``||A_k x - b_k||`` for every level, shape ``(p,)``."""
        return np.array(self._residuals, dtype=np.float64)

    @property
    def violations(self) -> NDArray[np.float64]:
        """``||max(C_k x - d_k, 0)||`` for every level, shape ``(p,)``."""
        return np.array(self._violations, dtype=np.float64)

    @property
    def statuses(self) -> tuple[LevelStatus, ...]:
        """The status of every level."""
        return tuple([fields[0] for fields in self._fields])

    @property
    def solve_times(self) -> tuple[float, ...]:
        """Every level's wall time (s), as in its report."""
        return tuple([fields[3] for fields in self._fields])

    @property
    def solved(self) -> bool:
        """True when every level was solved."""
        return UNSOLVED.isdisjoint(self.statuses)

    @property
    def failed_level(self) -> int | None:
        """Index of the first level not solved (counted from 0), or None."""
        for index, status in enumerate(self.statuses):
            if not status.solved:
                return index
        return None

    @property
    def status(self) -> str:
        """``"solved"``, or ``"failed at level k: <status> (<detail>)"`` (k counted from 0)."""
        index = self.failed_level
        if index is None:
            return "solved"
        level = self.levels[index]
        detail = f" ({level.detail})" if level.detail else ""
        return f"failed at level {index}: {level.status}{detail}"

    def __repr__(self) -> str:
        return f"LexicographicResult(x={self.x!r}, levels={self.levels!r})"
