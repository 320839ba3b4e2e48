"""wbc.solver.results: a result built eagerly and one read from a tick's record read alike."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.solver import LevelStatus, LexicographicSolver
from wbc.solver.level_rules import Outcome
from wbc.solver.results import STATUS_CODES, STATUS_OF_CODE, LevelReport, LexicographicResult


def _fields(status: LevelStatus, time: float) -> tuple[LevelStatus, str, int, float, int, int]:
    return (status, "detail" if status.name.endswith("QP") else "", 2, time, 5, 1)


@pytest.mark.parametrize(
    "statuses",
    [
        (LevelStatus.SOLVED_INTERIOR, LevelStatus.SOLVED_ACTIVE_SET),
        (LevelStatus.SOLVED_QP, LevelStatus.FAILED),
        (LevelStatus.FAILED, LevelStatus.NOT_ATTEMPTED),
    ],
    ids=["solved", "second-failed", "first-failed"],
)
def test_reports_read_from_a_record_equal_the_eager_ones(statuses):
    x = np.arange(3.0)
    fields = [_fields(status, 0.001 * (k + 1)) for k, status in enumerate(statuses)]
    residuals, violations = [0.5, 1.5], [0.0, 0.25]
    eager = LexicographicResult(
        x, [LevelReport(r, v, *f) for r, v, f in zip(residuals, violations, fields, strict=True)]
    )
    record = np.array(
        [
            [STATUS_CODES[f[0]], f[2], f[4], f[5], r, v]
            for f, r, v in zip(fields, residuals, violations, strict=True)
        ]
    )
    details = {k: f[1] for k, f in enumerate(fields)}
    times = {k: f[3] for k, f in enumerate(fields)}
    solved = all(status.solved for status in statuses)
    recorded = LexicographicResult.recorded(x, record, solved, (), details, times)
    assert recorded._levels is None  # nothing built yet
    for result in (eager, recorded):
        assert result.statuses == statuses
        assert result.solve_times == (0.001, 0.002)
        np.testing.assert_array_equal(result.residuals, residuals)
        np.testing.assert_array_equal(result.violations, violations)
        assert result.solved == solved and result.finite
    assert recorded.status == eager.status and recorded.failed_level == eager.failed_level
    assert recorded.levels == eager.levels
    assert recorded.levels is recorded.levels  # built once
    with pytest.raises(AttributeError):
        recorded.x = x  # type: ignore[misc]


def test_a_compiled_call_shares_its_time_among_the_levels_it_solved():
    codes = [STATUS_CODES[LevelStatus.SOLVED_INTERIOR], STATUS_CODES[LevelStatus.EMPTY]]
    record = np.array([[code, 0, 3, 1, 0.0, 0.0] for code in codes] * 2)
    record[2, 0] = STATUS_CODES[LevelStatus.SOLVED_QP]
    result = LexicographicResult.recorded(
        np.zeros(3), record, True, ((0, 2, 0.5), (3, 4, 0.25)), {2: "PROXQP_SOLVED"}, {2: 1.0}
    )
    assert result.solve_times == (0.5, 0.0, 1.0, 0.0)  # an empty level took no time
    assert result.levels[2].detail == "PROXQP_SOLVED" and result.levels[0].detail == ""


def test_the_status_codes_are_the_compiled_outcomes_then_the_rest():
    for outcome in Outcome:
        status = STATUS_OF_CODE[outcome]
        assert status is None or status.name == outcome.name
    assert set(STATUS_CODES) == set(LevelStatus)
    assert all(STATUS_OF_CODE[code] is status for status, code in STATUS_CODES.items())


def test_a_solver_result_reports_every_level():
    rng = np.random.default_rng(0)
    levels = [(rng.normal(size=(2, 4)), rng.normal(size=2)) for _ in range(3)]
    result = LexicographicSolver().solve(levels, -np.ones(4), np.ones(4))
    assert len(result.levels) == 3 and result.solved
    np.testing.assert_allclose(
        result.residuals,
        [np.linalg.norm(A @ result.x - b) for A, b in levels],
        rtol=1e-12,
        atol=1e-12,
    )
    assert result.statuses == tuple(level.status for level in result.levels)
