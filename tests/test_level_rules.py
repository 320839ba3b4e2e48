"""Tests of the solver's level rules (wbc/solver/level_rules.py) and the closed-form descent: the
rank rule, the snapped box and the residuals."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.solver.descent import descend_levels
from wbc.solver.level_rules import (
    Box,
    DescentOutputs,
    Held,
    Outcome,
    Stack,
    make_tolerances,
    rank_of,
    residual_norms,
    snapped_slack,
)
from wbc.solver.tolerances import BOUND_SNAP, RANK_ATOL, RANK_RTOL
from wbc.validation import all_finite, finite_vector


def _run(levels, low, high, start=0, x=None, damping=0.0, active_set=False):
    n = low.shape[0]
    A = np.ascontiguousarray(np.vstack([a for a, _ in levels]))
    b = np.concatenate([v for _, v in levels])
    row_starts = np.cumsum([0] + [a.shape[0] for a, _ in levels]).astype(np.int64)
    p = len(levels)
    xs = np.full((p, n), np.nan)
    ranks, frees, kinds, iterations = (np.full(p, -1, dtype=np.int64) for _ in range(4))
    norms = np.full(p, np.nan)
    x0 = np.zeros(n) if x is None else x
    reached, x_out, basis, identity, held = descend_levels(
        Stack(A, b, row_starts, np.zeros((0, n)), np.zeros(0), np.zeros(p + 1, np.int64)), start,
        x0, np.eye(n), True, Box(low, high),
        Held(np.zeros((0, n)), np.zeros(0)), 0, make_tolerances(damping, active_set),
        DescentOutputs(
            xs, ranks, frees, kinds, norms, iterations, np.zeros((p, n), np.int8), np.zeros(p),
            np.zeros((p, 8, 8)), np.zeros(p, np.int64), np.zeros((n, n + 1)),
            np.zeros(1, np.int64),
        ),
    )  # fmt: skip
    assert held == 0
    if reached == p:
        expected = [np.linalg.norm(a @ x_out - v) for a, v in levels]
        np.testing.assert_allclose(norms, expected, rtol=1e-12, atol=1e-15)
    else:
        assert np.all(np.isnan(norms))  # written only when the stack is done
    return reached, x_out, basis, identity, xs, ranks, frees, kinds


def _hierarchy(levels, n):
    """Exact strict-priority solution by recursive pseudo-inverses (no bounds)."""
    x = np.zeros(n)
    projector = np.eye(n)
    for A, b in levels:
        M = A @ projector
        x = x + np.linalg.pinv(M, rcond=1e-10) @ (b - A @ x)
        projector = projector - np.linalg.pinv(M, rcond=1e-10) @ M
    return x


def test_interior_levels_give_the_exact_hierarchy(rng):
    for _ in range(30):
        n = 9
        levels = [(rng.normal(size=(m, n)), rng.normal(size=m)) for m in (3, 2, 2)]
        levels.append((np.eye(n), rng.normal(size=n)))
        wide = np.full(n, 1e6)
        reached, x, basis, identity, xs, ranks, frees, kinds = _run(levels, -wide, wide)
        assert reached == 4 and not identity
        assert kinds.tolist() == [Outcome.SOLVED_INTERIOR] * 4
        assert ranks.tolist() == [3, 2, 2, 2]
        assert frees.tolist() == [9, 6, 4, 2]
        np.testing.assert_allclose(x, _hierarchy(levels, n), atol=1e-6)
        np.testing.assert_array_equal(xs[-1], x)
        assert basis.shape == (n, 0)


def test_stops_before_the_first_level_whose_step_leaves_the_box(rng):
    n = 6
    levels = [
        (rng.normal(size=(2, n)), 0.01 * rng.normal(size=2)),
        (rng.normal(size=(2, n)), np.array([50.0, -50.0])),  # far outside a +-1 box
        (np.eye(n), np.zeros(n)),
    ]
    box = np.ones(n)
    reached, x, basis, identity, xs, ranks, frees, kinds = _run(levels, -box, box)
    assert reached == 1
    assert kinds[0] == Outcome.SOLVED_INTERIOR and ranks[0] == 2 and frees[0] == n
    assert basis.shape == (n, n - 2) and not identity
    np.testing.assert_array_equal(x, xs[0])
    np.testing.assert_allclose(levels[0][0] @ x, levels[0][1], atol=1e-12)
    assert np.all(np.isnan(xs[1:]))  # nothing written for the levels not solved


def test_identity_level_equals_its_row_permutation(rng):
    n = 7
    first = (rng.normal(size=(3, n)), rng.normal(size=3))
    posture = rng.normal(size=n)
    permutation = rng.permutation(n)
    wide = np.full(n, 1e3)
    direct = _run([first, (np.eye(n), posture)], -wide, wide)
    general = _run([first, (np.eye(n)[permutation], posture[permutation])], -wide, wide)
    np.testing.assert_allclose(direct[1], general[1], atol=1e-10)
    assert direct[5].tolist() == general[5].tolist() == [3, 4]


def test_no_free_direction_and_empty_levels_are_reported(rng):
    n = 4
    levels = [
        (np.zeros((0, n)), np.zeros(0)),
        (rng.normal(size=(n, n)), rng.normal(size=n)),
        (rng.normal(size=(2, n)), rng.normal(size=2)),
    ]
    wide = np.full(n, 1e6)
    reached, *_, ranks, frees, kinds = _run(levels, -wide, wide)
    assert reached == 3
    assert kinds.tolist() == [Outcome.EMPTY, Outcome.SOLVED_INTERIOR, Outcome.NO_FREE_DIRECTION]
    assert frees.tolist() == [4, 4, 0] and ranks.tolist() == [0, 4, 0]


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_a_non_finite_step_is_never_accepted(value):
    n = 3
    levels = [(np.eye(n)[:1], np.array([value]))]
    box = np.ones(n)
    reached, x, *_ = _run(levels, -box, box)
    assert reached == 0
    np.testing.assert_array_equal(x, np.zeros(n))


def test_residual_norms_match_numpy(rng):
    A = rng.normal(size=(9, 5))
    b = rng.normal(size=9)
    x = rng.normal(size=5)
    row_starts = np.array([0, 2, 2, 9], dtype=np.int64)
    expected = [np.linalg.norm(A[i:j] @ x - b[i:j]) for i, j in [(0, 2), (2, 2), (2, 9)]]
    stack = Stack(A, b, row_starts, np.zeros((0, 5)), np.zeros(0), np.zeros(4, dtype=np.int64))
    np.testing.assert_allclose(residual_norms(stack, x), expected, rtol=1e-14)


@pytest.mark.parametrize("where", ["matrix", "vector", "none"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_all_finite(where, value):
    matrix = np.ones((3, 4))
    vector = np.ones(3)
    if where == "matrix":
        matrix[2, 1] = value
    elif where == "vector":
        vector[1] = value
    assert all_finite(matrix, vector) == (where == "none")


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf, 1.0])
def test_finite_vector(value):
    vector = np.zeros(5)
    vector[3] = value
    assert finite_vector(vector) == np.isfinite(value)
    assert finite_vector(vector[::2]) is True  # strided views too (index 3 skipped)


@pytest.mark.parametrize(
    ("values", "scale", "rank"),
    [
        ([3.0, 1.0, 1e-11], 3.0, 2),
        ([3.0, 1.0, 1e-9], 3.0, 3),
        ([], 0.0, 0),
        ([1e-13], 1e-13, 0),
        ([1e-3], 1e8, 0),  # judged against a larger scale: numerically zero
    ],
    ids=["drops-tiny", "keeps-small", "empty", "below-atol", "other-scale"],
)
def test_rank_rule(values, scale, rank):
    assert rank_of(np.array(values, dtype=float), scale, RANK_RTOL, RANK_ATOL) == rank


@pytest.mark.parametrize(
    ("low", "high", "x", "expected"),
    [
        (-1.0, 1.0, 0.0, (-1.0, 1.0)),
        (-1.0, 1.0, 1.0 - 1e-9, (-2.0 + 1e-9, 0.0)),
        (-1.0, 1.0, -1.0 + 1e-9, (0.0, 2.0 - 1e-9)),
        (-np.inf, np.inf, 5.0, (-np.inf, np.inf)),
    ],
    ids=["inside", "near-upper", "near-lower", "unbounded"],
)
def test_snapped_slack(low, high, x, expected):
    assert snapped_slack(low, high, x, BOUND_SNAP) == pytest.approx(expected, rel=1e-12)
