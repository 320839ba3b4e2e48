"""Typed results of the solvers: per-level statuses, reports and the whole solution."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import NamedTuple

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


@dataclass(frozen=True)
class LexicographicResult:
    """Result of a lexicographic (or null-space) solve.

    Attributes
    ----------
    x:
        The solution, shape ``(n,)``: the last successfully solved level's optimum.
    levels:
        One :class:`LevelReport` per level, in priority order.
    """

    x: NDArray[np.float64]
    levels: tuple[LevelReport, ...]

    @property
    def residuals(self) -> NDArray[np.float64]:
        """``||A_k x - b_k||`` for every level, shape ``(p,)``."""
        return np.array([level.residual for level in self.levels])

    @property
    def violations(self) -> NDArray[np.float64]:
        """``||max(C_k x - d_k, 0)||`` for every level, shape ``(p,)``."""
        return np.array([level.violation for level in self.levels])

    @property
    def solved(self) -> bool:
        """True when every level was solved."""
        return UNSOLVED.isdisjoint([level.status for level in self.levels])

    @property
    def failed_level(self) -> int | None:
        """Index of the first level not solved (counted from 0), or None."""
        for index, level in enumerate(self.levels):
            if not level.solved:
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

    @property
    def statuses(self) -> tuple[LevelStatus, ...]:
        """The status of every level."""
        return tuple(level.status for level in self.levels)
