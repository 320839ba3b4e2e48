"""The compiled SVD of small level matrices (wbc/solver/small_svd.py) against LAPACK's."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.solver.small_svd import SMALL_SVD_MAX, level_svd, small_svd, small_svd_started

SHAPES = [(1, 1), (1, 7), (2, 8), (3, 6), (6, 14), (6, 6), (7, 3), (14, 5), (6, 4), (9, 9)]


def _matrix(rng: np.random.Generator, shape: tuple[int, int], rank: int | None) -> np.ndarray:
    m, n = shape
    if rank is None:
        return rng.normal(size=shape) * rng.choice([1.0, 1e-3, 1e4])
    return rng.normal(size=(m, rank)) @ rng.normal(size=(rank, n))


def _check(M: np.ndarray, U: np.ndarray, s: np.ndarray, Vt: np.ndarray) -> None:
    m, n = M.shape
    k = min(m, n)
    assert U.shape == (m, k) and s.shape == (k,) and Vt.shape == (n, n)
    reference = np.linalg.svd(M, compute_uv=False)
    scale = max(reference[0], 1e-300) if k else 1.0
    np.testing.assert_allclose(s, reference, rtol=0, atol=1e-13 * scale)
    assert np.all(np.diff(s) <= 1e-15 * scale), "singular values must decrease"
    np.testing.assert_allclose(Vt @ Vt.T, np.eye(n), atol=1e-13)
    np.testing.assert_allclose(U @ np.diag(s) @ Vt[:k], M, atol=1e-13 * scale)
    # the rows past the rank span the null space
    rank = int(np.sum(s > 1e-10 * scale))
    np.testing.assert_allclose(M @ Vt[rank:].T, 0.0, atol=1e-12 * scale)


# (a matrix with one row or column is rank deficient only when zero: test_zero_matrix)
CASES = [(shape, deficient) for shape in SHAPES for deficient in (False, True)
         if not (deficient and min(shape) == 1)]  # fmt: skip


@pytest.mark.parametrize(
    ("shape", "deficient"),
    CASES,
    ids=[f"{s[0]}x{s[1]}-{'deficient' if d else 'full'}" for s, d in CASES],
)
@pytest.mark.parametrize("seed", range(5))
def test_small_svd_matches_lapack(shape: tuple[int, int], deficient: bool, seed: int) -> None:
    rng = np.random.default_rng(seed)
    rank = int(rng.integers(1, min(shape))) if deficient else None
    M = _matrix(rng, shape, rank)
    _check(M, *small_svd(M))


@pytest.mark.parametrize("shape", [(3, 5), (5, 3), (1, 4)], ids=lambda s: f"{s[0]}x{s[1]}")
def test_zero_matrix(shape: tuple[int, int]) -> None:
    M = np.zeros(shape)
    U, s, Vt = small_svd(M)
    assert np.all(s == 0.0) and np.all(U == 0.0)
    np.testing.assert_allclose(Vt @ Vt.T, np.eye(shape[1]), atol=1e-15)


def test_repeated_rows_and_empty() -> None:
    row = np.arange(1.0, 8.0)
    M = np.vstack([row, 2.0 * row, -row])
    _check(M, *small_svd(M))
    U, s, Vt = small_svd(np.zeros((0, 4)))
    assert U.shape == (0, 0) and s.shape == (0,)
    np.testing.assert_array_equal(Vt, np.eye(4))


@pytest.mark.parametrize("k", [SMALL_SVD_MAX, SMALL_SVD_MAX + 1, 14])
def test_level_svd_either_side_of_the_switch(k: int) -> None:
    M = _matrix(np.random.default_rng(k), (k, 14), k - 1)
    _check(M, *level_svd(M, np.zeros((0, 0)), np.zeros(1, np.int64)))


def _orthogonal(rng: np.random.Generator, k: int) -> np.ndarray:
    return np.linalg.qr(rng.normal(size=(k, k)))[0]


@pytest.mark.parametrize(
    ("shape", "deficient"),
    CASES,
    ids=[f"{s[0]}x{s[1]}-{'deficient' if d else 'full'}" for s, d in CASES],
)
def test_any_start_gives_the_svd(shape: tuple[int, int], deficient: bool) -> None:
    """From a random orthogonal start, a slightly non-orthogonal one, the exact answer's or a
    rank-deficient one: the same SVD (the start only changes the number of sweeps)."""
    rng = np.random.default_rng(sum(shape))
    rank = int(rng.integers(1, min(shape))) if deficient else None
    M = _matrix(rng, shape, rank)
    k = min(shape)
    converged = small_svd_started(M, np.zeros((0, 0)))[3]
    singular = np.zeros((k, k))
    singular[:, 0] = 1.0  # not of full rank: a cold start
    starts = [_orthogonal(rng, k), _orthogonal(rng, k) + 1e-6 * rng.normal(size=(k, k)),
              converged, singular]  # fmt: skip
    for start in starts:
        U, s, Vt, rotations = small_svd_started(M, start)
        _check(M, U, s, Vt)
        np.testing.assert_allclose(rotations @ rotations.T, np.eye(k), atol=1e-13)


def test_level_svd_starts_from_its_memory_and_keeps_the_rotations() -> None:
    rng = np.random.default_rng(3)
    memory, sizes = np.zeros((SMALL_SVD_MAX, SMALL_SVD_MAX)), np.zeros(1, np.int64)
    M = rng.normal(size=(6, 14))
    _check(M, *level_svd(M, memory, sizes))
    assert sizes[0] == 6
    kept = memory[:6, :6].copy()
    np.testing.assert_allclose(kept @ kept.T, np.eye(6), atol=1e-13)
    moved = M + 1e-3 * rng.normal(size=M.shape)  # the next tick's matrix
    _check(moved, *level_svd(moved, memory, sizes))
    np.testing.assert_array_equal(
        small_svd_started(moved, kept)[3], memory[:6, :6]
    )  # started from the kept rotations
    other = rng.normal(size=(3, 5))  # another size: a cold start, its rotations kept
    _check(other, *level_svd(other, memory, sizes))
    assert sizes[0] == 3
    large = rng.normal(size=(9, 14))
    _check(large, *level_svd(large, memory, sizes))
    assert sizes[0] == 0  # LAPACK: nothing kept


def test_level_svd_with_too_small_a_memory_is_small_svd_and_keeps_nothing() -> None:
    rng = np.random.default_rng(11)
    M = rng.normal(size=(5, 7))
    memory, sizes = np.full((3, 3), 7.0), np.array([3])
    for got, expected in zip(level_svd(M, memory, sizes), small_svd(M), strict=True):
        np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(memory, np.full((3, 3), 7.0))
    assert sizes[0] == 3


def test_equal_and_zero_singular_values_in_decreasing_order() -> None:
    """Equal singular values side by side and a zero one last (the sweeps' columns sorted by
    their norms)."""
    M = np.array([[0.0, 3.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0], [0.0, 0.0, 3.0, 0.0]])
    for rows in (M, M[:2], np.vstack([M, np.zeros(4)]), M.T):
        U, s, Vt = small_svd(rows)
        assert np.all(np.diff(s) <= 0.0), s
        np.testing.assert_allclose(s, np.linalg.svd(rows, compute_uv=False), atol=1e-14)
        _check(rows, U, s, Vt)
