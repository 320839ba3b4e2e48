"""The SVDs of the library: LAPACK ``gesdd`` called directly (numpy's ``svd`` runs the same
routine with more per-call overhead, which matters a few times per control tick)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack


def full_svd(
    matrix: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``np.linalg.svd(matrix, full_matrices=True)``: ``U (m, m)``, ``s (min(m, n),)``,
    ``V^T (n, n)``. Raises numpy's ``LinAlgError`` if LAPACK does not converge."""
    if matrix.size == 0:
        rows, columns = matrix.shape
        return np.eye(rows), np.zeros(0), np.eye(columns)
    u, singular_values, vh, info = lapack.dgesdd(matrix, compute_uv=1, full_matrices=1)
    if info != 0:
        return np.linalg.svd(matrix, full_matrices=True)
    return u, singular_values, vh


def singular_values(matrix: NDArray[np.float64]) -> NDArray[np.float64]:
    """The singular values of ``matrix`` (min(m, n),), largest first."""
    _, values, _, info = lapack.dgesdd(matrix, compute_uv=0)
    if info != 0:
        return np.asarray(np.linalg.svd(matrix, compute_uv=False), dtype=np.float64)
    return np.asarray(values, dtype=np.float64)


def condition_number(matrix: NDArray[np.float64]) -> float:
    """2-norm condition number ``s_max / s_min`` (inf when rank-deficient); 1 for an identity."""
    rows, columns = matrix.shape
    if rows == columns and matrix[0, 0] == 1.0 and (matrix == np.eye(rows)).all():
        return 1.0
    values = singular_values(matrix)
    return float(values[0] / values[-1]) if values[-1] > 0 else float("inf")
