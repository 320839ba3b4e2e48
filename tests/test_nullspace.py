"""The report's damped null-space method (IV.A): damped_pseudo_inverse and solve_nullspace.

The report's formula projects every level's *own* solution ``J_k^+ x_k`` into the null space of
the higher levels. With exact pseudo-inverses this never disturbs a higher level; it does not make
a lower level exact, though, unless the levels' row spaces are orthogonal (the QP hierarchy and
the classic recursive formula use ``(J_k N)^+ (x_k - J_k x)`` instead). With damping the
projectors are inexact and lower levels leak into higher ones.
"""

from __future__ import annotations

import numpy as np
import pytest

from wbc import (
    InvalidArgumentError,
    LevelReport,
    LevelStatus,
    LexicographicResult,
    damped_pseudo_inverse,
    solve_lexicographic,
    solve_nullspace,
)

SHAPES = [(2, 7), (3, 7), (6, 14), (7, 7), (9, 4)]


def random_levels(rng, n, rows, scale=1.0):
    return [(rng.normal(size=(m, n)), scale * rng.normal(size=m)) for m in rows]


def residuals(levels, x):
    return np.array([np.linalg.norm(J @ x - b) for J, b in levels])


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("damping", [1e-3, 0.1, 1.0])
def test_damped_pseudo_inverse_formula(rng, shape, damping):
    for _ in range(20):
        J = rng.normal(size=shape)
        inverse = damped_pseudo_inverse(J, damping)
        assert inverse.shape == (shape[1], shape[0])
        # (J^T J + g^2 I)^-1 J^T = V diag(s / (s^2 + g^2)) U^T: computed from the SVD, which
        # stays accurate where the (n, n) Gram matrix of a wide J is badly conditioned
        u, singular, vh = np.linalg.svd(J, full_matrices=False)
        expected = vh.T @ np.diag(singular / (singular**2 + damping**2)) @ u.T
        gram = J.T @ J + damping**2 * np.eye(shape[1])
        atol = 1e-15 * np.linalg.cond(gram) * np.linalg.norm(expected)
        np.testing.assert_allclose(inverse, expected, rtol=1e-9, atol=atol)
        np.testing.assert_allclose(gram @ inverse, J.T, atol=1e-12 * np.linalg.norm(gram))


@pytest.mark.parametrize("shape", SHAPES)
def test_zero_damping_is_the_moore_penrose_inverse(rng, shape):
    for rank_deficient in (False, True):
        J = rng.normal(size=shape)
        if rank_deficient:  # a repeated row (tall: a dependent column too)
            J[-1] = J[0]
            if shape[0] > shape[1]:
                J[:, -1] = J[:, 0]
        X = damped_pseudo_inverse(J, 0.0)
        assert X.shape == (shape[1], shape[0])
        # the four Penrose conditions characterise the pseudo-inverse uniquely
        np.testing.assert_allclose(J @ X @ J, J, atol=1e-10)
        np.testing.assert_allclose(X @ J @ X, X, atol=1e-10)
        np.testing.assert_allclose((J @ X).T, J @ X, atol=1e-10)
        np.testing.assert_allclose((X @ J).T, X @ J, atol=1e-10)
        np.testing.assert_allclose(X, np.linalg.pinv(J), atol=1e-10)
    # and the damped inverse tends to it (full rank: continuous at 0)
    J = rng.normal(size=shape)
    np.testing.assert_allclose(damped_pseudo_inverse(J, 1e-4), np.linalg.pinv(J), atol=1e-6)


def test_zero_damping_meets_levels_with_orthogonal_row_spaces(rng):
    """Where the report's formula is exact: every level met, whatever the targets."""
    n = 14
    for _ in range(50):
        rows = rng.integers(1, 5, size=rng.integers(1, 5))
        rows = rows[np.cumsum(rows) <= n]
        basis, _ = np.linalg.qr(rng.normal(size=(n, n)))
        # level k's rows mix the k-th block of an orthonormal basis: full row rank, mutually
        # orthogonal row spaces
        levels = []
        start = 0
        for m in rows:
            J = rng.normal(size=(m, m)) @ basis[:, start : start + m].T
            levels.append((J, rng.normal(size=m)))
            start += m
        result = solve_nullspace(levels, damping=0.0)
        np.testing.assert_allclose(result.residuals, 0.0, atol=1e-9)
        np.testing.assert_allclose(residuals(levels, result.x), 0.0, atol=1e-9)


def test_zero_damping_meets_the_first_level_but_not_coupled_lower_ones(rng):
    """Compatible, full-row-rank stack: the QP hierarchy meets every level; the report's
    formula only the first (documented property of the method, not of a solver)."""
    worst_lower = 0.0
    for _ in range(50):
        levels = random_levels(rng, 14, (6, 2, 3))
        stacked = np.vstack([J for J, _ in levels])
        assert np.linalg.matrix_rank(stacked) == 11  # compatible: an exact solution exists
        result = solve_nullspace(levels, damping=0.0)
        assert result.residuals[0] < 1e-9
        worst_lower = max(worst_lower, float(np.max(result.residuals[1:])))
        exact = solve_lexicographic(levels)
        np.testing.assert_allclose(exact.residuals, 0.0, atol=1e-9)
    assert worst_lower > 1e-2


def test_zero_damping_lower_levels_never_change_higher_residuals(rng):
    """Truncating the stack to its first k levels leaves their residuals unchanged."""
    n = 14
    for _ in range(100):
        rows = tuple(int(m) for m in rng.integers(1, 7, size=rng.integers(2, 6)))
        levels = random_levels(rng, n, rows, scale=rng.uniform(0.1, 10.0))
        # keep the stack full row rank where it fits in n columns; deeper levels conflict
        full = solve_nullspace(levels, damping=0.0)
        assert np.all(np.isfinite(full.x))
        stacked_rows = np.cumsum(rows)
        for k in range(1, len(levels)):
            if stacked_rows[k - 1] > n:
                break
            truncated = solve_nullspace(levels[:k], damping=0.0)
            scale = 1.0 + np.linalg.norm(truncated.x)
            np.testing.assert_allclose(
                full.residuals[:k], truncated.residuals, rtol=0.0, atol=1e-9 * scale
            )


@pytest.mark.parametrize("damping", [0.05, 0.1, 0.5])
def test_damping_leaks_a_conflicting_lower_level_into_a_higher_one(damping):
    """The damped projector is inexact: a conflicting lower level pulls on the higher one."""
    higher = (np.array([[1.0, 0.0]]), np.array([1.0]))
    conflicting = (np.array([[1.0, 0.0]]), np.array([-1.0]))
    alone = solve_nullspace([higher], damping)
    both = solve_nullspace([higher, conflicting], damping)
    # 1 - s with s = 1 / (1 + g^2) alone; the conflicting level subtracts s (1 - s) more
    s = 1.0 / (1.0 + damping**2)
    assert alone.residuals[0] == pytest.approx(1.0 - s, rel=1e-12)
    assert both.residuals[0] == pytest.approx(1.0 - s + s * (1.0 - s), rel=1e-12)
    assert both.residuals[0] > alone.residuals[0]
    # without damping nothing leaks
    assert solve_nullspace([higher, conflicting], 0.0).residuals[0] == pytest.approx(0.0, abs=1e-15)


def test_damping_leaks_on_random_problems(rng):
    leaks = []
    for _ in range(50):
        levels = random_levels(rng, 7, (4, 5))  # 9 rows on 7 columns: they conflict
        alone = solve_nullspace(levels[:1], damping=0.1).residuals[0]
        both = solve_nullspace(levels, damping=0.1).residuals[0]
        leaks.append(both - alone)
        exact_alone = solve_nullspace(levels[:1], damping=0.0).residuals[0]
        exact_both = solve_nullspace(levels, damping=0.0).residuals[0]
        assert exact_both == pytest.approx(exact_alone, abs=1e-9)
    assert max(np.abs(leaks)) > 1e-4


def test_same_result_type_as_the_qp_solver(rng):
    levels = random_levels(rng, 7, (3, 2, 7))
    result = solve_nullspace(levels, damping=0.1)
    reference = solve_lexicographic(levels)
    assert type(result) is type(reference) is LexicographicResult
    assert result.x.shape == reference.x.shape == (7,)
    assert len(result.levels) == len(reference.levels) == 3
    assert all(isinstance(level, LevelReport) for level in result.levels)
    assert result.solved and result.status == "solved"
    assert result.statuses == (LevelStatus.SOLVED_CLOSED_FORM,) * 3
    assert result.residuals.shape == (3,)
    np.testing.assert_allclose(result.residuals, residuals(levels, result.x), rtol=1e-12)
    assert all(level.iterations == 0 and level.solve_time >= 0.0 for level in result.levels)


def test_non_finite_output_gives_zero_and_a_status():
    huge = np.full((2, 3), 1e200)  # J^T J overflows
    with np.errstate(over="ignore", invalid="ignore"):
        result = solve_nullspace([(huge, np.ones(2))], damping=0.1)
    assert not result.solved
    assert result.statuses == (LevelStatus.NON_FINITE,)
    assert result.status == "failed at level 0: NON_FINITE"
    np.testing.assert_array_equal(result.x, np.zeros(3))


def test_argument_errors(rng):
    J, b = rng.normal(size=(2, 4)), rng.normal(size=2)
    with pytest.raises(InvalidArgumentError, match="damping"):
        solve_nullspace([(J, b)], damping=-0.1)
    with pytest.raises(InvalidArgumentError, match="damping"):
        solve_nullspace([(J, b)], damping=np.nan)
    with pytest.raises(InvalidArgumentError):
        solve_nullspace([], damping=0.1)
    with pytest.raises(InvalidArgumentError):
        solve_nullspace([(J, b), (rng.normal(size=(2, 5)), b)])  # column counts differ
    with pytest.raises(InvalidArgumentError):
        solve_nullspace([(J, np.ones(3))])  # b of the wrong size
    with pytest.raises(InvalidArgumentError):
        solve_nullspace([(np.full((2, 4), np.nan), b)])
