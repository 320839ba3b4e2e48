"""The solver's reports of the compiled descent's outcomes (wbc.solver.pending_reports)."""

from __future__ import annotations

import pytest

from wbc.solver.level_rules import Outcome
from wbc.solver.pending_reports import KIND_STATUS, SOLVED_OUTCOMES, handed_on
from wbc.solver.results import LevelStatus


def test_each_passed_level_reports_the_status_of_its_name():
    assert KIND_STATUS == {
        Outcome.SOLVED_INTERIOR: LevelStatus.SOLVED_INTERIOR,
        Outcome.NO_FREE_DIRECTION: LevelStatus.NO_FREE_DIRECTION,
        Outcome.EMPTY: LevelStatus.EMPTY,
        Outcome.SOLVED_ACTIVE_SET: LevelStatus.SOLVED_ACTIVE_SET,
    }
    assert all(KIND_STATUS[outcome].solved for outcome in SOLVED_OUTCOMES)
    assert KIND_STATUS[int(Outcome.EMPTY)] is LevelStatus.EMPTY  # read from an int64 array


@pytest.mark.parametrize(
    ("outcome", "detail"),
    [
        (Outcome.ITERATION_CAP, "active set: iteration cap after 7 iterations"),
        (Outcome.KKT_FAILED, "active set: KKT check failed after 7 iterations"),
        (Outcome.NEEDS_QP, ""),
    ],
)
def test_a_handed_on_level_says_why(outcome, detail):
    assert handed_on(int(outcome), 7) == detail
