"""A compiled SVD for the small matrices of a level: Householder QR, then one-sided Jacobi.

A level's projected matrix ``M = A Z`` (m, n) has a few rows and at most the robot's velocity
count of columns. For such sizes LAPACK's ``gesdd`` (what ``np.linalg.svd`` calls) spends most
of its time on set-up; this module reduces ``M`` to a square triangle by a Householder QR
(of ``M^T`` when ``m <= n``, of ``M`` otherwise) and diagonalises the triangle by one-sided
Jacobi rotations (Hestenes; Demmel and Veselic 1992), which also gives the singular values to
high relative accuracy. The right factor is always a product of orthogonal transformations,
so the null-space columns are orthonormal whatever the rank.

The sweeps may start from a guess of the triangle's right rotations, e.g. last tick's for the
same level (:func:`level_svd`'s ``memory``): from a near-diagonalising start they converge in
about half the sweeps of a cold start (the result is the same to round-off).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .products import times, times_transposed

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
def _jacobi(B: Matrix, J: Matrix) -> tuple[Matrix, Vector, Matrix]:
    """``B = U diag(s) J^T`` for ``B`` (k, k) by one-sided Jacobi rotations of its columns:
    returns ``U`` (k, k) (the normalised rotated columns; a zero column stays zero), ``s`` (k,)
    in decreasing order and ``J`` (k, k) orthogonal. ``B`` is overwritten. ``J`` (k, k)
    orthogonal is the start, overwritten too: on entry ``B`` must already be multiplied by it
    (the identity for a cold start)."""
    k = B.shape[0]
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
    # Decreasing norms, ties in column order (NaN last): the order np.argsort(-norms) gives for
    # k <= 15 (numba's argsort sorts so few by insertion), without compiling numba's quicksort.
    order = np.arange(k)
    for i in range(1, k):
        moved = order[i]
        key = -norms[moved]
        j = i
        while j > 0:
            other = -norms[order[j - 1]]
            if not (key < other or (np.isnan(other) and not np.isnan(key))):
                break
            order[j] = order[j - 1]
            j -= 1
        order[j] = moved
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
def _started(B: Matrix, start: Matrix) -> tuple[Matrix, Matrix]:
    """``(B J0, J0)`` as :func:`_jacobi`'s arguments (fresh arrays), ``J0`` the columns of
    ``start`` (k, k) orthonormalised (modified Gram-Schmidt: round-off does not build up when
    each call starts from the last one's rotations); the identity when ``start`` is not (k, k)
    or not of full rank."""
    k = B.shape[0]
    if start.shape[0] != k or start.shape[1] != k:
        return np.ascontiguousarray(B), np.eye(k)
    J = start.copy()
    for j in range(k):
        for p in range(j):
            dot = 0.0
            for i in range(k):
                dot += J[i, p] * J[i, j]
            for i in range(k):
                J[i, j] -= dot * J[i, p]
        norm = 0.0
        for i in range(k):
            norm += J[i, j] * J[i, j]
        norm = np.sqrt(norm)
        if not norm > 0.5:  # a start far from orthogonal (or NaN): start cold
            return np.ascontiguousarray(B), np.eye(k)
        for i in range(k):
            J[i, j] /= norm
    return times(B, J), J


@njit(cache=True)
def small_svd(M: Matrix) -> tuple[Matrix, Vector, Matrix]:
    """``M = U diag(s) V_k^T`` for ``M`` (m, n), ``k = min(m, n)``: returns ``U`` (m, k) (a
    column whose singular value is exactly zero is zero), ``s`` (k,) decreasing and ``Vt`` (n, n)
    orthogonal whose first ``k`` rows are the right singular vectors and the rest a basis of the
    null space (as ``np.linalg.svd(M, full_matrices=True)`` gives ``Vt``)."""
    return small_svd_started(M, np.zeros((0, 0)))[:3]


@njit(cache=True)
def small_svd_started(M: Matrix, start: Matrix) -> tuple[Matrix, Vector, Matrix, Matrix]:
    """:func:`small_svd` from the start ``start`` (k, k) of the triangle's rotations (another
    shape: the identity), also returning the rotations reached (k, k): the next start."""
    m, n = M.shape
    if m == 0 or n == 0:
        return np.zeros((m, 0)), np.zeros(0), np.eye(n), np.zeros((0, 0))
    if m <= n:
        # M^T = Q [T; 0]  =>  M = T^T Q_1^T;  T^T = U s J^T  =>  V = [Q_1 J, Q_2]
        Q, T = _householder_qr(np.ascontiguousarray(M.T))
        B, J = _started(np.ascontiguousarray(T.T), start)  # one layout for both branches
        U, s, J = _jacobi(B, J)
        Vt = np.empty((n, n))
        Vt[:m] = times_transposed(np.ascontiguousarray(J.T), Q[:, :m])
        for row in range(m, n):
            for col in range(n):
                Vt[row, col] = Q[col, row]
        return U, s, Vt, J
    # M = Q [T; 0];  T = U_T s J^T  =>  U = Q_1 U_T, V = J
    Q, T = _householder_qr(M.copy())
    B, J = _started(T, start)
    U_T, s, J = _jacobi(B, J)
    return np.ascontiguousarray(Q[:, :n]) @ U_T, s, np.ascontiguousarray(J.T), J


#: Up to this ``min(m, n)`` :func:`level_svd` uses :func:`small_svd`; above it LAPACK (the
#: Jacobi sweeps grow as ``k^3`` and LAPACK's set-up no longer dominates).
SMALL_SVD_MAX = 8


@njit(cache=True, inline="always")
def level_svd(M: Matrix, memory: Matrix, sizes: NDArray[np.int64]) -> tuple[Matrix, Vector, Matrix]:
    """``(U (m, k), s (k,), Vt (n, n))`` of ``M`` (m, n) as :func:`small_svd` returns them, by
    :func:`small_svd` for small ``k = min(m, n)`` and by LAPACK otherwise.

    ``memory`` (K, K) with ``K >= SMALL_SVD_MAX`` and ``sizes[0]``: the rotations the last call
    with this memory reached (its top-left ``sizes[0]`` square), read as the start when ``k``
    is the same, and written (``sizes[0] = 0`` after LAPACK); a smaller ``memory`` (e.g.
    ``(0, 0)``): a cold start, nothing kept."""
    k = min(M.shape[0], M.shape[1])
    if k <= SMALL_SVD_MAX:
        # One call of small_svd_started for both cases, with a start of one array type (a view
        # of memory): a cold start is the empty view (a second call or type would compile the
        # SVD twice).
        kept = memory.shape[0] >= k
        start = memory[:k, :k] if kept and sizes[0] == k else memory[:0, :0]
        U, s, Vt, J = small_svd_started(M, start)
        if kept:
            memory[:k, :k] = J
            sizes[0] = k
        return U, s, Vt
    sizes[0] = 0
    u, s, vt = np.linalg.svd(M, full_matrices=True)
    return np.ascontiguousarray(u[:, : s.shape[0]]), s, vt
