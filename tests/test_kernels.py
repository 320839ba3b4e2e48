"""Tests of the compiled kernels (wbc/_kernels.py): the closed-form descent and helpers."""

from __future__ import annotations

import numpy as np
import pytest

from wbc._kernels import (
    EMPTY,
    NO_FREE_DIRECTION,
    SOLVED,
    all_finite,
    descend,
    finite_vector,
    residual_norms,
    velocity_box,
)
from wbc.lexicographic import BOUND_SNAP, RANK_ATOL, RANK_RTOL, REGULARISATION


def _run(levels, low, high, start=0, x=None, damping=0.0):
    n = low.shape[0]
    A = np.ascontiguousarray(np.vstack([a for a, _ in levels]))
    b = np.concatenate([v for _, v in levels])
    row_starts = np.cumsum([0] + [a.shape[0] for a, _ in levels]).astype(np.int64)
    p = len(levels)
    xs = np.full((p, n), np.nan)
    ranks, frees, kinds = (np.full(p, -1, dtype=np.int64) for _ in range(3))
    norms = np.full(p, np.nan)
    x0 = np.zeros(n) if x is None else x
    reached, x_out, basis, identity = descend(
        A, b, row_starts, start, x0, np.eye(n), True, low, high, np.isfinite(low),
        damping**2, REGULARISATION, RANK_RTOL, RANK_ATOL, BOUND_SNAP, xs, ranks, frees, kinds,
        norms,
    )  # fmt: skip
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
        assert kinds.tolist() == [SOLVED] * 4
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
    assert kinds[0] == SOLVED and ranks[0] == 2 and frees[0] == n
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
    assert kinds.tolist() == [EMPTY, SOLVED, NO_FREE_DIRECTION]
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
    np.testing.assert_allclose(residual_norms(A, b, row_starts, x), expected, rtol=1e-14)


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


def test_velocity_box_equals_the_numpy_clip(rng):
    n = 9
    position = rng.normal(size=n)
    q_min, q_max = -1.0 + 0.3 * rng.normal(size=n), 1.0 + 0.3 * rng.normal(size=n)
    q_min[0], q_max[1] = -np.inf, np.inf
    limit = rng.uniform(0.5, 3.0, size=n)
    limit[2] = np.inf
    dt = 0.01
    q_index = np.arange(n, dtype=np.int64)[::-1].copy()
    lower, upper = velocity_box(position[::-1].copy(), q_index, q_min, q_max, limit, dt)
    np.testing.assert_array_equal(lower, np.clip((q_min - position) / dt, -limit, limit))
    np.testing.assert_array_equal(upper, np.clip((q_max - position) / dt, -limit, limit))
