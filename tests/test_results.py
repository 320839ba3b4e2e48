"""wbc.solver.results: a result built eagerly and one whose reports are deferred read alike."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.solver import LevelStatus, LexicographicSolver
from wbc.solver.results import LevelReport, LexicographicResult


def _fields(status: LevelStatus, time: float) -> tuple[LevelStatus, str, int, float, int, int]:
    return (status, "", 2, time, 5, 1)


@pytest.mark.parametrize(
    "statuses",
    [
        (LevelStatus.SOLVED_INTERIOR, LevelStatus.SOLVED_ACTIVE_SET),
        (LevelStatus.SOLVED_QP, LevelStatus.FAILED),
        (LevelStatus.FAILED, LevelStatus.NOT_ATTEMPTED),
    ],
    ids=["solved", "second-failed", "first-failed"],
)
def test_deferred_reports_equal_the_eager_ones(statuses):
    x = np.arange(3.0)
    fields = [_fields(status, 0.001 * (k + 1)) for k, status in enumerate(statuses)]
    residuals, violations = [0.5, 1.5], [0.0, 0.25]
    eager = LexicographicResult(
        x, [LevelReport(r, v, *f) for r, v, f in zip(residuals, violations, fields, strict=True)]
    )
    deferred = LexicographicResult.deferred(x, fields, residuals, violations)
    assert deferred._levels is None  # nothing built yet
    for result in (eager, deferred):
        assert result.statuses == statuses
        assert result.solve_times == (0.001, 0.002)
        np.testing.assert_array_equal(result.residuals, residuals)
        np.testing.assert_array_equal(result.violations, violations)
        assert result.solved == all(status.solved for status in statuses)
    assert deferred.status == eager.status and deferred.failed_level == eager.failed_level
    assert deferred.levels == eager.levels
    assert deferred.levels is deferred.levels  # built once
    with pytest.raises(AttributeError):
        deferred.x = x  # type: ignore[misc]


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
