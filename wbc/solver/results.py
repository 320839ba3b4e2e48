"""Typed results of the solvers: per-level statuses, reports and the whole solution."""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..validation import finite_vector
from .level_rules import Outcome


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


#: Every level status by its code in a tick's record (:mod:`wbc.solver.tick`): the compiled
#: descent's solved outcomes first, under the codes of :class:`~wbc.solver.level_rules.Outcome`
#: (the descent hands its other outcomes back, so they never stay in a record), then the
#: statuses only Python gives, after the last ``Outcome``.
STATUS_OF_CODE: tuple[LevelStatus | None, ...] = tuple(
    LevelStatus[outcome.name] if outcome.name in LevelStatus.__members__ else None
    for outcome in Outcome
) + tuple(status for status in LevelStatus if status.name not in Outcome.__members__)
#: The code of every status in a tick's record.
STATUS_CODES: dict[LevelStatus, int] = {
    status: code for code, status in enumerate(STATUS_OF_CODE) if status is not None
}
#: Every status by its code as the record's float.
_STATUS_OF_FLOAT = {float(code): status for status, code in STATUS_CODES.items()}
#: The codes of the outcomes the compiled descent solves a level with (they share its time),
#: as the record's floats (an ``IntEnum`` compares far slower).
_SHARING = frozenset({float(Outcome.SOLVED_INTERIOR), float(Outcome.SOLVED_ACTIVE_SET)})


class LexicographicResult:
    """Result of a lexicographic (or null-space) solve.

    Attributes
    ----------
    x:
        The solution, shape ``(n,)``: the last successfully solved level's optimum.
    levels:
        One :class:`LevelReport` per level, in priority order (built on first access when the
        solver gave a tick's record, :meth:`recorded`: a control loop that reads only ``x``,
        ``solved``, the statuses or the residuals never builds them).
    """

    __slots__ = (
        "_details", "_finite", "_levels", "_own_times", "_record", "_shares", "_solved", "_x",
    )  # fmt: skip

    def __init__(self, x: NDArray[np.float64], levels: Sequence[LevelReport]) -> None:
        self._x = x
        self._levels: tuple[LevelReport, ...] | None = tuple(levels)
        self._record: NDArray[np.float64] | None = None
        self._solved: bool | None = None
        self._details: dict[int, str] | None = None
        self._shares: tuple[tuple[int, int, float], ...] = ()
        self._own_times: dict[int, float] | None = None
        self._finite: bool | None = None

    @classmethod
    def recorded(
        cls,
        x: NDArray[np.float64],
        record: NDArray[np.float64],
        solved: bool,
        shares: tuple[tuple[int, int, float], ...],
        details: dict[int, str] | None = None,
        own_times: dict[int, float] | None = None,
        finite: bool | None = None,
    ) -> LexicographicResult:
        """A result read from a tick's ``record`` (p, 6) (columns of :mod:`wbc.solver.tick`:
        status code of :data:`STATUS_OF_CODE`, iterations, free dimension, rank, residual,
        violation), owned by the result. ``solved``: whether every level was solved.
        ``shares``: ``(first, last, share)`` per compiled call, whose levels ``first:last``
        solved there took ``share`` s each; ``details`` and ``own_times``: the backend's status
        and wall time (s) of the levels Python solved, by level; ``finite``: whether ``x`` is
        finite (None: not known yet)."""
        result = cls.__new__(cls)
        result._x = x
        result._levels = None
        result._record = record
        result._solved = solved
        result._shares = shares
        result._details = details
        result._own_times = own_times
        result._finite = finite
        return result

    @property
    def x(self) -> NDArray[np.float64]:
        """The solution, shape ``(n,)``."""
        return self._x

    @property
    def levels(self) -> tuple[LevelReport, ...]:
        """One :class:`LevelReport` per level, in priority order."""
        if self._levels is None:
            assert self._record is not None
            details = self._details or {}
            statuses, times = self.statuses, self.solve_times
            levels = []
            for k, row in enumerate(self._record.tolist()):
                _, iterations, free, rank, residual, violation = row
                fields = (statuses[k], details.get(k, ""), int(iterations), times[k])
                levels.append(LevelReport(residual, violation, *fields, int(free), int(rank)))
            self._levels = tuple(levels)
        return self._levels

    @property
    def residuals(self) -> NDArray[np.float64]:
        """``||A_k x - b_k||`` for every level, shape ``(p,)``."""
        if self._record is not None:
            return self._record[:, 4].copy()
        return np.array([level.residual for level in self.levels], dtype=np.float64)

    @property
    def violations(self) -> NDArray[np.float64]:
        """``||max(C_k x - d_k, 0)||`` for every level, shape ``(p,)``."""
        if self._record is not None:
            return self._record[:, 5].copy()
        return np.array([level.violation for level in self.levels], dtype=np.float64)

    @property
    def statuses(self) -> tuple[LevelStatus, ...]:
        """The status of every level."""
        if self._levels is not None:
            return tuple([level.status for level in self._levels])
        assert self._record is not None
        return tuple([_STATUS_OF_FLOAT[code] for code in self._record[:, 0].tolist()])

    @property
    def solve_times(self) -> tuple[float, ...]:
        """Every level's wall time (s), as in its report."""
        if self._levels is not None:
            return tuple([level.solve_time for level in self._levels])
        assert self._record is not None
        codes = self._record[:, 0].tolist()
        if self._own_times is None and len(self._shares) == 1:  # one compiled call did all
            share = self._shares[0][2]
            return tuple([share if code in _SHARING else 0.0 for code in codes])
        times = [0.0] * len(codes)
        for first, last, share in self._shares:
            for k in range(first, last):
                if codes[k] in _SHARING:
                    times[k] = share
        for k, time in (self._own_times or {}).items():
            times[k] = time
        return tuple(times)

    @property
    def solved(self) -> bool:
        """True when every level was solved."""
        if self._solved is None:
            self._solved = UNSOLVED.isdisjoint(self.statuses)
        return self._solved

    @property
    def finite(self) -> bool:
        """Whether every entry of ``x`` is finite."""
        if self._finite is None:
            self._finite = finite_vector(self._x)
        return self._finite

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
