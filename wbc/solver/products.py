"""Matrix products of the compiled descent, as plain loops (numba).

The level matrices are a few rows by at most the robot's velocity count of columns: at these
sizes a BLAS call (what numba's ``@`` becomes) costs more to set up than the product, and it
copies an operand that is not contiguous. Each function allocates its result.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


@njit(cache=True)
def times(X: Matrix, Y: Matrix) -> Matrix:
    """``X Y``: ``X`` (m, k), ``Y`` (k, n); the result (m, n)."""
    m, k = X.shape
    n = Y.shape[1]
    out = np.zeros((m, n))
    for i in range(m):
        for r in range(k):
            factor = X[i, r]
            for j in range(n):
                out[i, j] += factor * Y[r, j]
    return out


@njit(cache=True)
def times_transposed(X: Matrix, Y: Matrix) -> Matrix:
    """``X Y^T``: ``X`` (m, k), ``Y`` (n, k); the result (m, n)."""
    m, k = X.shape
    n = Y.shape[0]
    out = np.empty((m, n))
    for i in range(m):
        for j in range(n):
            total = 0.0
            for r in range(k):
                total += X[i, r] * Y[j, r]
            out[i, j] = total
    return out


@njit(cache=True)
def apply(X: Matrix, v: Vector) -> Vector:
    """``X v``: ``X`` (m, n), ``v`` (n,); the result (m,)."""
    m, n = X.shape
    out = np.empty(m)
    for i in range(m):
        total = 0.0
        for j in range(n):
            total += X[i, j] * v[j]
        out[i] = total
    return out


@njit(cache=True)
def apply_transposed(X: Matrix, v: Vector) -> Vector:
    """``X^T v``: ``X`` (m, n), ``v`` (m,); the result (n,)."""
    m, n = X.shape
    out = np.zeros(n)
    for i in range(m):
        factor = v[i]
        for j in range(n):
            out[j] += X[i, j] * factor
    return out
