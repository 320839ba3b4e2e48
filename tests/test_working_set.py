"""The active set's updated QR of its working rows (wbc/solver/working_set.py), checked after
every addition and removal against a fresh factorisation and a least-squares reference."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.solver.working_set import add_row, equality_optimum, remove_row, reset


def _check(basis: np.ndarray, R: np.ndarray, rows: np.ndarray) -> None:
    count = rows.shape[0]
    r = basis.shape[0]
    np.testing.assert_allclose(basis @ basis.T, np.eye(r), atol=1e-13)
    if count:
        upper = np.triu(R[:count, :count])
        np.testing.assert_allclose(basis[:count].T @ upper, rows.T, atol=1e-12)


@pytest.mark.parametrize("seed", range(20))
def test_updates_keep_the_factorisation(seed: int) -> None:
    rng = np.random.default_rng(seed)
    r = int(rng.integers(2, 15))
    basis, R = np.empty((r, r)), np.empty((r, r))
    reset(basis)
    rows: list[np.ndarray] = []
    for _ in range(4 * r):
        if rows and (len(rows) == r or rng.random() < 0.35):
            j = int(rng.integers(len(rows)))
            remove_row(basis, R, len(rows), j)
            rows.pop(j)
        else:
            row = rng.normal(size=r) * rng.choice([1.0, 1e-3, 1e3])
            expected = np.linalg.norm(row - basis[: len(rows)].T @ (basis[: len(rows)] @ row))
            assert add_row(basis, R, len(rows), row, 1e-9)
            # the new pivot is the row's component outside the span of the rows before it
            assert abs(R[len(rows), len(rows)]) == pytest.approx(expected, rel=1e-10)
            rows.append(row)
        _check(basis, R, np.array(rows).reshape(len(rows), r))
        if rows:
            G = np.array(rows)
            targets = rng.normal(size=len(rows))
            y0 = rng.normal(size=r)
            y, values = np.empty(r), np.empty(r)
            equality_optimum(y0, basis, R, len(rows), G @ y0 - targets, y, values)
            # the closest point to y0 on G y = t, and its multipliers: y - y0 + G^T mu = 0
            reference = y0 - np.linalg.pinv(G) @ (G @ y0 - targets)
            mu = values[: len(rows)]
            scale = 1.0 + np.abs(y0) + np.abs(G.T) @ np.abs(mu)  # the round-off scale
            np.testing.assert_array_less(np.abs(y - reference), 1e-9 * scale)
            np.testing.assert_array_less(np.abs(y - y0 + G.T @ mu), 1e-12 * scale)


def test_dependent_row_is_refused() -> None:
    r = 5
    basis, R = np.empty((r, r)), np.empty((r, r))
    reset(basis)
    a, b = np.arange(1.0, 6.0), np.ones(5)
    assert add_row(basis, R, 0, a, 1e-9)
    assert add_row(basis, R, 1, b, 1e-9)
    assert not add_row(basis, R, 2, 2.0 * a - 3.0 * b, 1e-9)
    _check(basis, R, np.vstack([a, b]))  # the refusal left the range as it was
    full = np.eye(r)
    reset(basis)
    for k in range(r):
        assert add_row(basis, R, k, full[k], 1e-9)
    assert not add_row(basis, R, r, np.ones(r), 1e-9)  # no room left
