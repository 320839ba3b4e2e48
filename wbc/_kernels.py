"""Compiled (numba) kernels of the control tick: the closed-form levels of the lexicographic
solver, the velocity box, residuals and finiteness checks.

Closed-form levels: one call per run of interior levels.

In a control loop most levels' optima lie strictly inside the joint-velocity box: no bound is
active and the level's QP optimum is its unconstrained regularised minimiser, which has a closed
form in the singular directions of ``M = A Z`` (see :meth:`LexicographicSolver._solve_checked`).
:func:`descend` runs that descent level after level in compiled code (numba) and stops at the
first level whose closed-form step would leave the box: that level needs a QP, which Python
hands to the backend, and the descent resumes after it.

The arithmetic is the solver's: the same LAPACK ``gesdd`` SVD, rank rule, regularisation, box
(with :data:`~wbc.lexicographic.BOUND_SNAP`) and clipping. Compiled once per machine
(``cache=True`` writes the machine code next to this file, or to numba's user cache directory).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Mask = NDArray[np.bool_]
Counts = NDArray[np.int64]

#: ``kinds`` codes written by :func:`descend` for each level it passed.
SOLVED = 0
NO_FREE_DIRECTION = 1
EMPTY = 2


@njit(cache=True)
def start_point(low: Vector, high: Vector) -> tuple[Vector, Mask, int]:
    """The descent's start: ``clip(0, low, high)`` (n,), which rows are bounded (n,), how many."""
    n = low.shape[0]
    x = np.zeros(n)
    bounded = np.empty(n, dtype=np.bool_)
    count = 0
    for i in range(n):
        x[i] = min(max(0.0, low[i]), high[i])
        bounded[i] = np.isfinite(low[i]) or np.isfinite(high[i])
        count += bounded[i]
    return x, bounded, count


@njit(cache=True)
def _inside(step: Vector, x: Vector, low: Vector, high: Vector, bounded: Mask, snap: float) -> bool:
    """Whether ``x + step`` keeps every bounded row within the level's snapped box."""
    for i in range(x.shape[0]):
        if not bounded[i]:
            continue
        slack_low = low[i] - x[i]
        if slack_low > -snap:
            slack_low = 0.0
        slack_high = high[i] - x[i]
        if slack_high < snap:
            slack_high = 0.0
        # written so that NaN fails (then the QP decides)
        if not (step[i] >= slack_low and step[i] <= slack_high):
            return False
    return True


@njit(cache=True)
def _is_identity(A: Matrix) -> bool:
    rows, columns = A.shape
    if rows != columns:
        return False
    for i in range(rows):
        for j in range(columns):
            if A[i, j] != (1.0 if i == j else 0.0):
                return False
    return True


@njit(cache=True)
def descend(
    A_stacked: Matrix, b_stacked: Vector, row_starts: Counts, level: int, x: Vector,
    basis: Matrix, basis_is_identity: bool, low: Vector, high: Vector, bounded: Mask,
    damping_squared: float, regularisation_scale: float, rank_rtol: float, rank_atol: float,
    snap: float, xs: Matrix, ranks: Counts, frees: Counts, kinds: Counts, norms: Vector,
) -> tuple[int, Vector, Matrix, bool]:  # fmt: skip
    """Closed-form levels from ``level`` on, until one needs a QP.

    Parameters (n joints, p levels, m stacked rows)
    ----------
    A_stacked, b_stacked:
        Every level's ``A`` (m, n) and ``b`` (m,), stacked in priority order (C-contiguous).
    row_starts:
        (p + 1,) int64: level k's rows are ``row_starts[k]:row_starts[k + 1]``.
    level:
        First level to solve.
    x, basis, basis_is_identity:
        The higher levels' solution (n,) and the orthonormal basis (n, free) of their null
        space; ``basis_is_identity`` while no level has been solved (then ``basis`` is ``I``).
    low, high, bounded:
        The velocity box (n,) and which rows have a finite bound (at least one does).
    damping_squared, regularisation_scale, rank_rtol, rank_atol, snap:
        The solver's ``damping**2``, ``REGULARISATION``, ``RANK_RTOL``, ``RANK_ATOL`` and
        ``BOUND_SNAP``.
    xs, ranks, frees, kinds:
        Outputs, one row/entry per level: the solution after the level (p, n), the rank it
        fixed, the free dimension it had and what happened (:data:`SOLVED`,
        :data:`NO_FREE_DIRECTION`, :data:`EMPTY`).
    norms:
        Output (p,): when every level is done, each level's residual ``||A_k x - b_k||`` at
        the final ``x`` (as :func:`residual_norms`); untouched otherwise.

    Returns
    -------
    (level, x, basis, basis_is_identity):
        ``level`` is the first level not solved here (``p`` when all were), and the state before
        it.
    """
    levels = row_starts.shape[0] - 1
    while level < levels:
        first = row_starts[level]
        last = row_starts[level + 1]
        free = basis.shape[1]
        frees[level] = free
        if free == 0 or last == first:
            kinds[level] = NO_FREE_DIRECTION if free == 0 else EMPTY
            ranks[level] = 0
            xs[level] = x
            level += 1
            continue
        A = A_stacked[first:last]
        b = b_stacked[first:last]
        if not basis_is_identity and _is_identity(A):
            # A = I: M = Z has orthonormal columns, every singular value is 1 and the rank is the
            # whole freedom; the general step below with s = 1: z = Z^T (c - rho x) / (1 + rho).
            regularisation = max(damping_squared, regularisation_scale * free)
            target = b - x - regularisation * x
            step = basis @ ((basis.T @ target) / (1.0 + regularisation))
            if not _inside(step, x, low, high, bounded, snap):
                return level, x, basis, basis_is_identity
            x = np.minimum(np.maximum(x + step, low), high)
            basis = np.empty((x.shape[0], 0))
            rank = free
        else:
            projected = np.ascontiguousarray(A @ basis)
            target = b - A @ x
            u, singular_values, vh = np.linalg.svd(projected, full_matrices=True)
            count = singular_values.shape[0]
            tolerance = rank_rtol * (singular_values[0] if count else 0.0) + rank_atol
            rank = 0
            for value in singular_values:
                if value > tolerance:
                    rank += 1
            rotated = np.ascontiguousarray(basis @ vh.T)  # free directions along M's V
            squares = singular_values * singular_values
            regularisation = max(damping_squared, regularisation_scale * squares.sum())
            # z = V w with w_i = (s_i (U^T c)_i - rho (W^T x)_i) / (s_i^2 + rho) along M's
            # singular directions and w_i = -(W^T x)_i past them (W = Z V): the QP's H z = -g.
            weights = -(rotated.T @ x)
            head = singular_values * (u.T @ target)[:count] + regularisation * weights[:count]
            weights[:count] = head / (squares + regularisation)
            step = rotated @ weights
            if not _inside(step, x, low, high, bounded, snap):
                return level, x, basis, basis_is_identity
            x = np.minimum(np.maximum(x + step, low), high)
            basis = np.ascontiguousarray(rotated[:, rank:])
            basis_is_identity = False
        kinds[level] = SOLVED
        ranks[level] = rank
        xs[level] = x
        level += 1
    norms[:] = residual_norms(A_stacked, b_stacked, row_starts, x)
    return level, x, basis, basis_is_identity


@njit(cache=True)
def residual_norms(A_stacked: Matrix, b_stacked: Vector, row_starts: Counts, x: Vector) -> Vector:
    """``||A_k x - b_k||`` of every level (p,), from the stacked arrays of :func:`descend`."""
    residual = A_stacked @ x - b_stacked
    levels = row_starts.shape[0] - 1
    norms = np.empty(levels)
    for level in range(levels):
        total = 0.0
        for row in range(row_starts[level], row_starts[level + 1]):
            total += residual[row] * residual[row]
        norms[level] = np.sqrt(total)
    return norms


@njit(cache=True)
def all_finite(matrix: Matrix, vector: Vector) -> bool:
    """Whether every entry of ``matrix`` (any 2-D shape) and ``vector`` is finite."""
    for value in matrix.flat:
        if not np.isfinite(value):
            return False
    for value in vector:  # noqa: SIM110 (an explicit loop compiles; all(generator) does not)
        if not np.isfinite(value):
            return False
    return True


@njit(cache=True)
def finite_vector(vector: Vector) -> bool:
    """Whether every entry of the 1-D ``vector`` is finite (``np.isfinite(v).all()``, faster)."""
    for value in vector:  # noqa: SIM110 (an explicit loop compiles; all(generator) does not)
        if not np.isfinite(value):
            return False
    return True


@njit(cache=True)
def velocity_box(
    q: Vector, q_index: Counts, q_min: Vector, q_max: Vector, limit: Vector, dt: float
) -> tuple[Vector, Vector]:
    """``clip((q_min - p) / dt, -limit, limit)`` and the same for ``q_max``, (nv,) each.

    ``p[i] = q[q_index[i]]`` is velocity coordinate i's joint position; for an unbounded
    coordinate (``q_min = -inf``, ``q_max = inf``) any finite entry of ``q`` gives the same box.
    """
    n = q_index.shape[0]
    lower = np.empty(n)
    upper = np.empty(n)
    for i in range(n):
        position = q[q_index[i]]
        lower[i] = min(max((q_min[i] - position) / dt, -limit[i]), limit[i])
        upper[i] = min(max((q_max[i] - position) / dt, -limit[i]), limit[i])
    return lower, upper
