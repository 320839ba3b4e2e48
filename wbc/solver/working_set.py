"""The working set of the compiled active-set method, as an updated QR factorisation.

The working rows ``G_W`` (``count`` rows of ``G`` (m, r), in the order they were added) are kept
as ``G_W^T = Q[:, :count] R`` with ``Q`` (r, r) orthogonal and ``R`` (count, count) upper
triangular. ``Q`` is stored transposed (``basis[k]`` is its k-th column, contiguous), so the
range of the working rows is ``basis[:count]`` and their null space ``basis[count:]``. A row is
added or removed by Givens rotations in O(r^2) flops, without a new factorisation
(Golub and Van Loan, *Matrix Computations*, section 6.5).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


@njit(cache=True, inline="always")
def _rotation(a: float, b: float) -> tuple[float, float, float]:
    """``(c, s, h)`` with ``[c s; -s c] [a; b] = [h; 0]``."""
    h = np.hypot(a, b)
    if h == 0.0:
        return 1.0, 0.0, 0.0
    return a / h, b / h, h


@njit(cache=True, inline="always")
def _rotate_rows(M: Matrix, i: int, k: int, c: float, s: float, start: int, end: int) -> None:
    """Rows ``i`` and ``k`` of ``M`` (columns ``start:end``) by ``[c s; -s c]``."""
    for col in range(start, end):
        a = M[i, col]
        b = M[k, col]
        M[i, col] = c * a + s * b
        M[k, col] = c * b - s * a


@njit(cache=True)
def reset(basis: Matrix) -> None:
    """``Q = I``: the empty working set."""
    r = basis.shape[0]
    for i in range(r):
        for j in range(r):
            basis[i, j] = 1.0 if i == j else 0.0


@njit(cache=True)
def add_row(basis: Matrix, R: Matrix, count: int, row: Vector, rtol: float) -> bool:
    """Append ``row`` (r,) to the ``count`` working rows; False (nothing changed in the range)
    when its component outside their span is below ``rtol |row|`` (dependent)."""
    r = basis.shape[0]
    if count >= r:
        return False
    w = np.empty(r)  # Q^T row
    norm = 0.0
    for k in range(r):
        total = 0.0
        for i in range(r):
            total += basis[k, i] * row[i]
        w[k] = total
        norm += row[k] * row[k]
    norm = np.sqrt(norm)
    for k in range(r - 1, count, -1):  # zero w[count+1:] from the bottom; Q_1 untouched
        c, s, h = _rotation(w[k - 1], w[k])
        w[k - 1] = h
        w[k] = 0.0
        _rotate_rows(basis, k - 1, k, c, s, 0, r)
    if not abs(w[count]) > rtol * norm:
        return False
    for i in range(count + 1):
        R[i, count] = w[i]
    return True


@njit(cache=True)
def remove_row(basis: Matrix, R: Matrix, count: int, j: int) -> None:
    """Remove the ``j``-th of the ``count`` working rows (the later ones move up by one)."""
    r = basis.shape[0]
    for col in range(j, count - 1):
        for i in range(col + 2):
            R[i, col] = R[i, col + 1]
    for col in range(j, count - 1):  # R is upper Hessenberg from column j: rotate it back
        c, s, h = _rotation(R[col, col], R[col + 1, col])
        R[col, col] = h
        R[col + 1, col] = 0.0
        _rotate_rows(R, col, col + 1, c, s, col + 1, count - 1)
        _rotate_rows(basis, col, col + 1, c, s, 0, r)


@njit(cache=True)
def equality_optimum(
    y0: Vector, basis: Matrix, R: Matrix, count: int, gap: Vector, y: Vector, values: Vector
) -> None:
    """``argmin ||y - y0||`` on the working rows ``G_W y = t``, given ``gap = G_W y0 - t``
    (count,): ``y = y0 - Q_1 s`` with ``R^T s = gap``, written into ``y`` (r,); ``values``
    (>= count,) gets the multipliers ``R^-1 s`` of ``y - y0 + G_W^T multipliers = 0``.
    ``gap`` is overwritten with ``s``."""
    r = y0.shape[0]
    for j in range(count):  # forward substitution, in place
        total = gap[j]
        for i in range(j):
            total -= R[i, j] * gap[i]
        gap[j] = total / R[j, j]
    for i in range(r):
        y[i] = y0[i]
    for j in range(count):
        step = gap[j]
        for i in range(r):
            y[i] -= step * basis[j, i]
    for j in range(count - 1, -1, -1):  # back substitution
        total = gap[j]
        for i in range(j + 1, count):
            total -= R[j, i] * values[i]
        values[j] = total / R[j, j]
