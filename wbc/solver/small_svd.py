"""A compiled SVD for the small matrices of a level: Householder QR, then one-sided Jacobi.

A level's projected matrix ``M = A Z`` (m, n) has a few rows and at most the robot's velocity
count of columns. For such sizes LAPACK's ``gesdd`` (what ``np.linalg.svd`` calls) spends most
of its time on set-up; this module reduces ``M`` to a square triangle by a Householder QR
(of ``M^T`` when ``m <= n``, of ``M`` otherwise) and diagonalises the triangle by one-sided
Jacobi rotations (Hestenes; Demmel and Veselic 1992), which also gives the singular values to
high relative accuracy. The right factor is always a product of orthogonal transformations,
so the null-space columns are orthonormal whatever the rank.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: One-sided Jacobi: a pair of columns is rotated while the cosine of their angle exceeds this
#: and neither column is below this relative to the whole matrix (numerically zero); at most
#: ``JACOBI_MAX_SWEEPS`` sweeps over all pairs.
JACOBI_TOL = 1e-15
JACOBI_MAX_SWEEPS = 60


@njit(cache=True)
def _householder_qr(X: Matrix) -> tuple[Matrix, Matrix]:
    """``X = Q [T; 0]`` for ``X`` (p, k), ``p >= k``: returns ``Q`` (p, p) orthogonal and
    ``T`` (k, k) upper triangular. ``X`` is overwritten."""
    p, k = X.shape
    reflectors = np.zeros((k, p))
    for j in range(k):
        norm = 0.0
        for i in range(j, p):
            norm += X[i, j] * X[i, j]
        norm = np.sqrt(norm)
        if norm == 0.0:
            continue
        alpha = -norm if X[j, j] >= 0.0 else norm
        v = reflectors[j]
        for i in range(j, p):
            v[i] = X[i, j]
        v[j] -= alpha
        size = 0.0
        for i in range(j, p):
            size += v[i] * v[i]
        size = np.sqrt(size)
        for i in range(j, p):
            v[i] /= size
        for col in range(j, k):  # X <- (I - 2 v v^T) X
            dot = 0.0
            for i in range(j, p):
                dot += v[i] * X[i, col]
            for i in range(j, p):
                X[i, col] -= 2.0 * dot * v[i]
    Q = np.eye(p)
    for j in range(k - 1, -1, -1):  # Q = H_0 H_1 ... H_{k-1}
        v = reflectors[j]
        for col in range(j, p):
            dot = 0.0
            for i in range(j, p):
                dot += v[i] * Q[i, col]
            for i in range(j, p):
                Q[i, col] -= 2.0 * dot * v[i]
    T = np.zeros((k, k))
    for i in range(k):
        for col in range(i, k):
            T[i, col] = X[i, col]
    return Q, T


@njit(cache=True)
def _jacobi(B: Matrix) -> tuple[Matrix, Vector, Matrix]:
    """``B = U diag(s) J^T`` for ``B`` (k, k) by one-sided Jacobi rotations of its columns:
    returns ``U`` (k, k) (the normalised rotated columns; a zero column stays zero), ``s`` (k,)
    in decreasing order and ``J`` (k, k) orthogonal. ``B`` is overwritten."""
    k = B.shape[0]
    J = np.eye(k)
    total = 0.0
    for i in range(k):
        for j in range(k):
            total += B[i, j] * B[i, j]
    negligible = (JACOBI_TOL * JACOBI_TOL) * total  # a column this small is a zero one
    for _ in range(JACOBI_MAX_SWEEPS):
        rotated = False
        for p in range(k - 1):
            for q in range(p + 1, k):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for i in range(k):
                    alpha += B[i, p] * B[i, p]
                    beta += B[i, q] * B[i, q]
                    gamma += B[i, p] * B[i, q]
                if min(alpha, beta) <= negligible or not (
                    abs(gamma) > JACOBI_TOL * np.sqrt(alpha * beta)
                ):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                c = 1.0 / np.sqrt(1.0 + t * t)
                s = c * t
                for i in range(k):
                    bp = B[i, p]
                    bq = B[i, q]
                    B[i, p] = c * bp - s * bq
                    B[i, q] = s * bp + c * bq
                    jp = J[i, p]
                    jq = J[i, q]
                    J[i, p] = c * jp - s * jq
                    J[i, q] = s * jp + c * jq
        if not rotated:
            break
    norms = np.empty(k)
    for j in range(k):
        total = 0.0
        for i in range(k):
            total += B[i, j] * B[i, j]
        norms[j] = np.sqrt(total)
    order = np.argsort(-norms)
    U = np.zeros((k, k))
    s_sorted = np.empty(k)
    J_sorted = np.empty((k, k))
    for out in range(k):
        j = order[out]
        s_sorted[out] = norms[j]
        for i in range(k):
            J_sorted[i, out] = J[i, j]
            if norms[j] > 0.0:
                U[i, out] = B[i, j] / norms[j]
    return U, s_sorted, J_sorted


@njit(cache=True)
def small_svd(M: Matrix) -> tuple[Matrix, Vector, Matrix]:
    """``M = U diag(s) V_k^T`` for ``M`` (m, n), ``k = min(m, n)``: returns ``U`` (m, k) (a
    column whose singular value is exactly zero is zero), ``s`` (k,) decreasing and ``Vt`` (n, n)
    orthogonal whose first ``k`` rows are the right singular vectors and the rest a basis of the
    null space (as ``np.linalg.svd(M, full_matrices=True)`` gives ``Vt``)."""
    m, n = M.shape
    if m == 0 or n == 0:
        return np.zeros((m, 0)), np.zeros(0), np.eye(n)
    if m <= n:
        # M^T = Q [T; 0]  =>  M = T^T Q_1^T;  T^T = U s J^T  =>  V = [Q_1 J, Q_2]
        Q, T = _householder_qr(np.ascontiguousarray(M.T))
        U, s, J = _jacobi(np.ascontiguousarray(T.T))
        Vt = np.empty((n, n))
        for row in range(m):
            for col in range(n):
                total = 0.0
                for i in range(m):
                    total += Q[col, i] * J[i, row]
                Vt[row, col] = total
        for row in range(m, n):
            for col in range(n):
                Vt[row, col] = Q[col, row]
        return U, s, Vt
    # M = Q [T; 0];  T = U_T s J^T  =>  U = Q_1 U_T, V = J
    Q, T = _householder_qr(M.copy())
    U_T, s, J = _jacobi(T)
    return np.ascontiguousarray(Q[:, :n]) @ U_T, s, np.ascontiguousarray(J.T)


#: Up to this ``min(m, n)`` :func:`level_svd` uses :func:`small_svd`; above it LAPACK (the
#: Jacobi sweeps grow as ``k^3`` and LAPACK's set-up no longer dominates).
SMALL_SVD_MAX = 8


@njit(cache=True)
def level_svd(M: Matrix) -> tuple[Matrix, Vector, Matrix]:
    """``(U (m, k), s (k,), Vt (n, n))`` of ``M`` (m, n) as :func:`small_svd` returns them, by
    :func:`small_svd` for small ``k = min(m, n)`` and by LAPACK otherwise."""
    if min(M.shape[0], M.shape[1]) <= SMALL_SVD_MAX:
        return small_svd(M)
    u, s, vt = np.linalg.svd(M, full_matrices=True)
    return np.ascontiguousarray(u[:, : s.shape[0]]), s, vt
