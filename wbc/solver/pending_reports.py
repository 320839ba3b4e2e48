"""Per-level reports of the lexicographic solver before the final residuals are known."""

from __future__ import annotations

from typing import NamedTuple

from .backends import QPOutcome
from .level_rules import Outcome
from .results import LevelStatus


class Pending(NamedTuple):
    """A level's report before the final residuals are known."""

    status: LevelStatus
    detail: str
    iterations: int
    solve_time: float
    free_dimension: int
    rank: int


#: A :class:`Pending`'s fields as a plain tuple (what the hot path builds: it is cheaper).
PendingFields = tuple[LevelStatus, str, int, float, int, int]

#: Why the compiled active-set method handed a level to the backend (none: it was off).
GAVE_UP_REASONS = {
    Outcome.ITERATION_CAP: "iteration cap",
    Outcome.KKT_FAILED: "KKT check failed",
}

#: The report of each :class:`~wbc.solver.level_rules.Outcome` of a level the descent passed.
KIND_STATUS = {
    outcome: LevelStatus[outcome.name]
    for outcome in (
        Outcome.SOLVED_INTERIOR, Outcome.NO_FREE_DIRECTION, Outcome.EMPTY,
        Outcome.SOLVED_ACTIVE_SET,
    )
}  # fmt: skip

#: The outcomes of a level the descent solved.
SOLVED_OUTCOMES = (Outcome.SOLVED_INTERIOR, Outcome.SOLVED_ACTIVE_SET)


def handed_on(kind: int, iterations: int) -> str:
    """The detail of a level the compiled active-set method handed to the backend (``kind``:
    its :class:`~wbc.solver.level_rules.Outcome`), or ""."""
    reason = GAVE_UP_REASONS.get(Outcome(kind))
    return "" if reason is None else f"active set: {reason} after {iterations} iterations"


def backend_report(outcome: QPOutcome, bounded: bool, free: int, rank: int, note: str) -> Pending:
    """The report of a level solved outside the compiled descent (residual filled in later);
    ``note`` (if any) is appended to the backend's status in ``detail``."""
    if not outcome.solved:
        status = LevelStatus.NON_FINITE if outcome.status == "non-finite" else LevelStatus.FAILED
    elif outcome.interior:
        status = LevelStatus.SOLVED_INTERIOR
    else:
        status = LevelStatus.SOLVED_QP if bounded else LevelStatus.SOLVED_LEAST_SQUARES
    detail = f"{outcome.status}; {note}" if note else outcome.status
    return Pending(
        status, detail, outcome.iterations, outcome.solve_time, free,
        rank if outcome.solved else 0,
    )  # fmt: skip
