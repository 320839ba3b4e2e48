"""The solver's tail in one compiled call (wbc/solver/tick.py): a level handed back to the
backend and the call resumed after it, the empty box refused before the gate steps, and the
record the result reads."""

from __future__ import annotations

import numpy as np
import pytest

from wbc import InvalidArgumentError
from wbc.gates import BandGate
from wbc.solver import Box, LevelStatus, LexicographicSolver, StackedLevels, solve_lexicographic
from wbc.solver.kernels import make_tolerances


def _problem(rng, n=10):
    """Four levels under the box ``[-1, 1]``: the first drives ``x_0`` to 5 (its bound binds),
    the others keep off ``x_0`` and ask for little (interior)."""
    first = np.zeros((1, n))
    first[0, 0] = 1.0
    second = rng.normal(size=(3, n))
    second[:, 0] = 0.0
    third = rng.normal(size=(2, n))
    third[:, 0] = 0.0
    levels = [(first, np.array([5.0])), (second, rng.normal(size=3) * 0.01)]
    levels += [(third, rng.normal(size=2) * 0.01), (np.eye(n), rng.normal(size=n) * 0.01)]
    return levels, -np.ones(n), np.ones(n)


def test_a_level_handed_to_the_backend_resumes_the_compiled_call_at_the_next(rng):
    capped = LexicographicSolver()
    capped._tolerances = make_tolerances(0.0)._replace(active_set_iterations=1)
    resumed = 0
    for _ in range(30):
        levels, lower, upper = _problem(rng)
        result = capped.solve(levels, lower, upper)
        reference = solve_lexicographic(levels, lower, upper)
        assert result.solved and result.finite, result.status
        np.testing.assert_allclose(result.residuals, reference.residuals, rtol=1e-6, atol=1e-6)
        statuses = result.statuses
        for k, status in enumerate(statuses[:-1]):
            if status is LevelStatus.SOLVED_QP and statuses[k + 1] in (
                LevelStatus.SOLVED_INTERIOR, LevelStatus.SOLVED_ACTIVE_SET,
            ):  # fmt: skip
                resumed += 1  # the level after ProxQP's came from the resumed compiled call
                assert result.levels[k].detail.startswith("PROXQP")
                assert result.solve_times[k] > 0.0
    assert resumed >= 25


def test_one_compiled_call_shares_its_time_among_its_solved_levels(rng):
    n = 6
    levels = [(rng.normal(size=(2, n)), rng.normal(size=2)), (np.zeros((0, n)), np.zeros(0))]
    levels.append((np.eye(n), rng.normal(size=n) * 0.01))
    result = LexicographicSolver().solve(levels, -np.ones(n), np.ones(n))
    assert result.statuses == (
        LevelStatus.SOLVED_INTERIOR, LevelStatus.EMPTY, LevelStatus.SOLVED_INTERIOR,
    )  # fmt: skip
    times = result.solve_times
    assert times[1] == 0.0 and times[0] == times[2] > 0.0
    assert [level.rank for level in result.levels] == [2, 0, 4]
    assert [level.free_dimension for level in result.levels] == [6, 4, 4]


def test_an_empty_box_raises_before_the_gate_steps(rng):
    levels, lower, upper = _problem(rng)
    problem = StackedLevels.from_pairs(levels)
    solver = LexicographicSolver(singularity_band=0.1)
    gate = BandGate(0.1)
    state, bands = gate.prepare(len(levels))
    solver.solve_gated(problem, Box(lower, upper), state, bands, gate.band, 0.002)
    before = gate.state
    lower[3] = upper[3] + 0.1
    with pytest.raises(InvalidArgumentError, match=r"lower > upper at indices \[3\]"):
        solver.solve_gated(problem, Box(lower, upper), state, bands, gate.band, 0.002)
    np.testing.assert_array_equal(gate.state, before)


def test_the_gate_records_the_tick_s_residuals(rng):
    levels, lower, upper = _problem(rng)
    problem = StackedLevels.from_pairs(levels)
    gate = BandGate(0.1)
    state, bands = gate.prepare(len(levels))
    result = LexicographicSolver(singularity_band=0.1).solve_gated(
        problem, Box(lower, upper), state, bands, gate.band, 0.002
    )
    np.testing.assert_array_equal(gate.state[3], result.residuals)
    np.testing.assert_array_equal(gate.state[2], [np.linalg.norm(b) for _, b in levels])
