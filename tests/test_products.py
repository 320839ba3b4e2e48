"""The compiled descent's small products (wbc/solver/products.py) against NumPy's."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.solver.products import apply, apply_transposed, times, times_transposed

SHAPES = [(1, 1, 1), (2, 14, 8), (6, 6, 6), (14, 3, 5), (3, 0, 4), (0, 4, 2)]


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: "x".join(map(str, s)))
def test_products_match_numpy(rng, shape):
    m, k, n = shape
    X = rng.normal(size=(m, k))
    Y = rng.normal(size=(k, n))
    np.testing.assert_allclose(times(X, Y), X @ Y, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(times_transposed(X, Y.T.copy()), X @ Y, rtol=1e-14, atol=1e-14)
    v = rng.normal(size=k)
    np.testing.assert_allclose(apply(X, v), X @ v, rtol=1e-14, atol=1e-14)
    u = rng.normal(size=m)
    np.testing.assert_allclose(apply_transposed(X, u), X.T @ u, rtol=1e-14, atol=1e-14)


def test_non_contiguous_operands(rng):
    X = rng.normal(size=(6, 14))[:, ::2]  # strided columns
    Y = rng.normal(size=(14, 10))[::2, 3:]
    np.testing.assert_allclose(times(X, Y), X @ Y, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(apply_transposed(X, np.ones(6)), X.T @ np.ones(6), atol=1e-14)
