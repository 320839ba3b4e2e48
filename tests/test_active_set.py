"""The compiled active-set path of bounded levels (wbc/solver/active_set.py, descent.descend_levels):
checked against DAQP (an independent exact active-set solver) on the level's QP, against the
ProxQP path on whole hierarchies, and its fallback to ProxQP when it gives up."""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers

from tests.test_lexicographic import random_problem
from wbc import LevelStatus, LexicographicSolver, solve_lexicographic
from wbc.solver.active_set import kkt_holds, project
from wbc.solver.backends import ProxQPBackend
from wbc.solver.level_rules import Outcome, make_tolerances
from wbc.solver.tolerances import (
    ACTIVE_SET_CONDITIONING_FACTOR,
    ACTIVE_SET_DUAL_RTOL,
    ACTIVE_SET_FEASIBILITY,
    ACTIVE_SET_INDEPENDENCE_RTOL,
    ACTIVE_SET_MAX_ITER,
    ACTIVE_SET_STATIONARITY_RTOL,
)

OPTIMAL = Outcome.SOLVED_ACTIVE_SET
SETTINGS = (
    ACTIVE_SET_MAX_ITER, ACTIVE_SET_FEASIBILITY, ACTIVE_SET_DUAL_RTOL,
    ACTIVE_SET_INDEPENDENCE_RTOL,
)  # fmt: skip


def _least_distance(rng, degenerate):
    """``min ||y - y0||`` on ``low <= G y <= high`` with ``y = 0`` feasible; ``degenerate``: rows
    with a zero slack, repeated and scaled rows, more rows than variables."""
    r = int(rng.integers(1, 9))
    m = int(rng.integers(1, 15))
    G = rng.normal(size=(m, r)) * rng.choice([1.0, 1e-2, 1e3], size=(m, 1))
    low, high = -rng.uniform(0.0, 1.0, m), rng.uniform(0.0, 1.0, m)
    if degenerate:
        G[m // 2 :] = G[: m - m // 2] * rng.uniform(0.5, 2.0, size=(m - m // 2, 1))
        zero = rng.random(m) < 0.5
        high[zero & (rng.random(m) < 0.5)] = 0.0
        low[zero] = np.where(high[zero] == 0.0, low[zero], 0.0)
    return rng.normal(size=r) * 5.0, G, low, high


def _reference(y0, G, low, high, solver):
    r = y0.shape[0]
    options = {"dual_tol": 1e-12, "primal_tol": 1e-12} if solver == "daqp" else {}
    return qpsolvers.solve_qp(
        np.eye(r), -y0, np.vstack([G, -G]), np.concatenate([high, -low]), solver=solver,
        **options,
    )  # fmt: skip


def test_project_matches_daqp_and_passes_the_kkt_check(rng):
    solved = 0
    for trial in range(400):
        y0, G, low, high = _least_distance(rng, degenerate=trial % 2 == 1)
        states = np.zeros(G.shape[0], dtype=np.int8)
        y, multipliers, iterations, status = project(y0, G, low, high, states, *SETTINGS)
        assert 1 <= iterations <= ACTIVE_SET_MAX_ITER
        if status != OPTIMAL:  # allowed (the solver then asks ProxQP) but must stay rare
            continue
        solved += 1
        assert kkt_holds(
            y, y0, G, low, high, multipliers, ACTIVE_SET_FEASIBILITY, ACTIVE_SET_STATIONARITY_RTOL,
            ACTIVE_SET_DUAL_RTOL, ACTIVE_SET_CONDITIONING_FACTOR,
        )  # fmt: skip
        reference = _reference(y0, G, low, high, "daqp")
        tolerance = 1e-7
        if reference is None:  # DAQP gives up on some degenerate ones: the interior point then
            reference, tolerance = _reference(y0, G, low, high, "clarabel"), 1e-5
        np.testing.assert_allclose(y, reference, atol=tolerance * (1.0 + np.abs(reference).max()))
        assert np.array_equal(states != 0, multipliers != 0)
    assert solved >= 390


def test_warm_start_from_the_answer_takes_one_iteration_and_a_wrong_guess_is_harmless(rng):
    for _ in range(100):
        y0, G, low, high = _least_distance(rng, degenerate=False)
        states = np.zeros(G.shape[0], dtype=np.int8)
        cold = project(y0, G, low, high, states, *SETTINGS)
        warm = project(y0, G, low, high, states.copy(), *SETTINGS)
        wrong = project(y0, G, low, high, -states, *SETTINGS)
        if cold[3] != OPTIMAL:
            continue
        assert warm[3] == OPTIMAL and warm[2] == 1
        np.testing.assert_allclose(warm[0], cold[0], atol=1e-9)
        assert wrong[3] == OPTIMAL
        np.testing.assert_allclose(wrong[0], cold[0], atol=1e-8 * (1.0 + np.abs(cold[0]).max()))


@pytest.mark.parametrize("scale", [1e-3, 1e-6, 1e-9], ids=lambda s: f"scale={s:g}")
def test_a_tiny_problem_is_solved_as_its_scaled_up_copy(rng, scale):
    """The least-distance problem scales with ``(y0, low, high)``: a level whose step is tiny
    (bounds nearly met, as under the Panda's jerk limits) is solved like the same level at
    scale 1, never stopped on wrong-signed multipliers that are only small in absolute terms."""
    for _ in range(100):
        y0, G, low, high = _least_distance(rng, degenerate=False)
        unit = project(y0, G, low, high, np.zeros(G.shape[0], dtype=np.int8), *SETTINGS)
        if unit[3] != OPTIMAL:
            continue
        small = project(
            y0 * scale, G, low * scale, high * scale, np.zeros(G.shape[0], dtype=np.int8),
            *SETTINGS,
        )  # fmt: skip
        assert small[3] == OPTIMAL
        assert kkt_holds(
            small[0], y0 * scale, G, low * scale, high * scale, small[1],
            ACTIVE_SET_FEASIBILITY, ACTIVE_SET_STATIONARITY_RTOL, ACTIVE_SET_DUAL_RTOL, ACTIVE_SET_CONDITIONING_FACTOR,
        )  # fmt: skip
        np.testing.assert_allclose(
            small[0] / scale, unit[0], atol=1e-7 * (1.0 + np.abs(unit[0]).max())
        )


def _rank_deficient_level(rng):
    """A rank-deficient level's least-distance problem (:func:`wbc.solver.descent.bounded_step`):
    box rows ``W D^(-1/2)`` with ``D = s^2 + rho`` along the level's singular directions and
    ``rho`` (1e-9 of the level's size) past them, so the rows are conditioned up to ~1e5 and
    their working sets up to ~1e10; its optimum ``y*`` sits on a few rows' bounds, half of them
    with a zero multiplier (a degenerate vertex). Returns ``(y0, G, low, high, optimal rows)``."""
    n = int(rng.integers(4, 10))
    count = int(rng.integers(1, n))
    W = np.linalg.qr(rng.normal(size=(n, n)))[0]
    s = rng.uniform(0.05, 2.0, count)
    curvature = np.full(n, 1e-9 * np.sum(s**2))
    curvature[:count] += s**2
    G = W / np.sqrt(curvature)
    on = rng.choice(n, int(rng.integers(2, n + 1)), replace=False)
    optimum = rng.normal(size=n) * 0.3 * np.sqrt(curvature)
    values = G @ optimum
    low = np.minimum(values - rng.uniform(0.01, 1.0, n), 0.0)  # y = 0 stays feasible
    high = values + rng.uniform(0.01, 1.0, n)
    high[on] = values[on]
    high = np.maximum(high, 0.0)
    multipliers = rng.uniform(0.1, 10.0, on.shape[0]) * (rng.random(on.shape[0]) < 0.5)
    return optimum + G[on].T @ multipliers, G, low, high, on


def test_an_ill_conditioned_working_set_passes_the_kkt_check_to_its_round_off(rng):
    """A rank-deficient level's exact answer ends rows up to ~eps kappa |G_i| |y0| past their
    bounds (kappa ~1e10): the KKT check allows that round-off (and judges multipliers by their
    gradient terms), so these levels are not handed to ProxQP; without the allowance about
    half of them were refused. The answers equal quadprog's."""
    accepted = refused_flat = 0
    for trial in range(300):
        y0, G, low, high, on = _rank_deficient_level(rng)
        states = np.zeros(G.shape[0], dtype=np.int8)
        if trial % 2:
            states[on] = 1  # warm-started on the degenerate optimal face
        y, multipliers, _, status = project(y0, G, low, high, states, *SETTINGS)
        assert status == OPTIMAL
        checks = (ACTIVE_SET_FEASIBILITY, ACTIVE_SET_STATIONARITY_RTOL, ACTIVE_SET_DUAL_RTOL)
        accepted += kkt_holds(y, y0, G, low, high, multipliers, *checks,
                              ACTIVE_SET_CONDITIONING_FACTOR)  # fmt: skip
        refused_flat += not kkt_holds(y, y0, G, low, high, multipliers, *checks, 0.0)
        reference = _reference(y0, G, low, high, "quadprog")
        best = np.sum((reference - y0) ** 2)
        assert np.sum((y - y0) ** 2) <= best * (1.0 + 1e-9) + 1e-12
    assert accepted == 300
    assert refused_flat > 100  # the problems do exercise the allowance


def _bounded_problems(rng, count):
    """The test suite's random problems and 14-variable ones with rows 6/2/3/14."""
    problems = [random_problem(rng, bounded=True) for _ in range(count)]
    for _ in range(count):
        levels = []
        for m in (6, 2, 3, 14):
            rank = int(rng.integers(1, m + 1))
            A = rng.normal(size=(m, rank)) @ rng.normal(size=(rank, 14))
            levels.append((A if m < 14 else np.eye(14), rng.normal(size=m) * 3.0))
        problems.append((levels, -rng.uniform(0.1, 1.0, 14), rng.uniform(0.1, 1.0, 14)))
    return problems


def test_the_active_set_path_agrees_with_the_proxqp_path(rng):
    """Same hierarchy, same residuals, whether bounded levels go to the compiled active set
    or to ProxQP (+ polish); and the active set does take the bounded levels."""
    active_levels = 0
    for levels, lower, upper in _bounded_problems(rng, 60):
        fast = solve_lexicographic(levels, lower, upper)
        proxqp = solve_lexicographic(levels, lower, upper, active_set=False)
        assert fast.solved and proxqp.solved, (fast.status, proxqp.status)
        assert np.all(fast.x >= lower) and np.all(fast.x <= upper)
        np.testing.assert_allclose(fast.residuals, proxqp.residuals, rtol=1e-6, atol=1e-6)
        for level in fast.levels:
            if level.status is LevelStatus.SOLVED_ACTIVE_SET:
                active_levels += 1
                assert level.iterations >= 1
    assert active_levels >= 100


def test_a_reused_solver_warm_starts_and_gives_the_cold_answer(rng):
    solver = LexicographicSolver()
    for levels, lower, upper in _bounded_problems(rng, 20):
        for scale in (1.0, 1.001):  # the same problem, then a slightly different one
            moved = [(A, b * scale) for A, b in levels]
            warm = solver.solve(moved, lower, upper)
            cold = solve_lexicographic(moved, lower, upper)
            np.testing.assert_allclose(warm.residuals, cold.residuals, rtol=1e-7, atol=1e-8)


def test_when_the_active_set_gives_up_the_level_goes_to_proxqp(rng):
    """With an iteration cap of 1 most bounded levels are handed on: ProxQP solves them, the
    detail says why, and the answer is the same."""
    capped = LexicographicSolver()
    capped._tolerances = make_tolerances(0.0)._replace(active_set_iterations=1)
    handed_on = 0
    for levels, lower, upper in _bounded_problems(rng, 20):
        result = capped.solve(levels, lower, upper)
        reference = solve_lexicographic(levels, lower, upper)
        assert result.solved, result.status
        np.testing.assert_allclose(result.residuals, reference.residuals, rtol=1e-6, atol=1e-6)
        for level in result.levels:
            if "active set: iteration cap after 1 iterations" in level.detail:
                assert level.status is LevelStatus.SOLVED_QP
                handed_on += 1
    assert handed_on >= 5


def test_a_capped_proxqp_solve_is_never_solved(rng):
    """ProxQP at its iteration cap (1 iteration, retry included) reports a failure, with both
    attempts' iterations and the first attempt's status."""
    factor = rng.normal(size=(6, 6))
    H, g = factor @ factor.T + 0.1 * np.eye(6), rng.normal(size=6) * 30.0
    C, lower, upper = rng.normal(size=(6, 6)), -np.ones(6), np.ones(6)
    outcome = ProxQPBackend(max_iter=1).solve(0, H, g, C, lower, upper, None, None)
    assert not outcome.solved
    assert outcome.iterations >= 2  # both attempts counted
    assert "MAX_ITER" in outcome.status
