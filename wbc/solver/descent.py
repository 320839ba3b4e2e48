"""The compiled descent of the lexicographic solver: level after level in one call, each
interior level in closed form and each bounded one by the exact active-set method
(:mod:`wbc.solver.active_set`), until a level needs the QP backend.

The arithmetic it shares with the Python path (the rank rule, the snapped box, the residuals)
and its argument types live in :mod:`wbc.solver.kernels`.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .active_set import KKT_FAILED, OPTIMAL, kkt_holds, project
from .kernels import (
    ACTIVE_SET,
    EMPTY,
    GAVE_UP,
    NO_FREE_DIRECTION,
    SOLVED,
    Box,
    DescentOutputs,
    Matrix,
    Stack,
    Tolerances,
    Vector,
    rank_of,
    residual_norms,
    snapped_slack,
)


@njit(cache=True)
def _inside(step: Vector, x: Vector, box: Box, snap: float) -> bool:
    for i in range(x.shape[0]):
        if not box.bounded[i]:
            continue
        slack_low, slack_high = snapped_slack(box.low[i], box.high[i], x[i], snap)
        if not (step[i] >= slack_low and step[i] <= slack_high):  # NaN fails: the QP decides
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
def bounded_step(
    rotated: Matrix,
    curvature: Vector,
    weights: Vector,
    x: Vector,
    box: Box,
    tolerances: Tolerances,
    states: NDArray[np.int8],
) -> tuple[Vector, int, int]:
    """A bounded level's exact step ``W w`` (n,) by :func:`~wbc.solver.active_set.project`
    (``W`` (n, r) the rotated free directions, ``diag(curvature)`` the Hessian in them,
    ``weights`` the unconstrained optimum). ``states`` (n,): the bounded rows' active bounds,
    read as the warm start and written. Returns ``(step, iterations, status)``: ``OPTIMAL``
    only when the method found an optimum and it passes the KKT check."""
    n, free = rotated.shape
    rows = np.flatnonzero(box.bounded)
    root = np.sqrt(curvature)
    G = np.empty((rows.shape[0], free))
    low = np.empty(rows.shape[0])
    high = np.empty(rows.shape[0])
    guess = np.empty(rows.shape[0], dtype=np.int8)
    for k in range(rows.shape[0]):
        i = rows[k]
        G[k] = rotated[i] / root
        low[k], high[k] = snapped_slack(box.low[i], box.high[i], x[i], tolerances.snap)
        guess[k] = states[i]
    y0 = root * weights
    y, multipliers, iterations, status = project(
        y0, G, low, high, guess, tolerances.active_set_iterations, tolerances.feasibility,
        tolerances.dual_rtol, tolerances.independence_rtol,
    )  # fmt: skip
    states[:] = 0
    if status == OPTIMAL and not kkt_holds(
        y, y0, G, low, high, multipliers, tolerances.feasibility, tolerances.stationarity_rtol
    ):
        status = KKT_FAILED
    if status != OPTIMAL:
        return np.zeros(n), iterations, status
    for k in range(rows.shape[0]):
        states[rows[k]] = guess[k]
    return rotated @ (y / root), iterations, status


@njit(cache=True)
def descend(
    stack: Stack,
    level: int,
    x: Vector,
    basis: Matrix,
    basis_is_identity: bool,
    box: Box,
    tolerances: Tolerances,
    out: DescentOutputs,
) -> tuple[int, Vector, Matrix, bool]:
    """Closed-form levels from ``level`` on, until one needs a QP.

    ``x`` (n,) and ``basis`` (n, free) are the higher levels' solution and the orthonormal
    basis of their null space (``basis_is_identity`` while no level was solved: then ``basis`` is
    ``I``). Writes ``out`` for the levels passed. Returns ``(level, x, basis,
    basis_is_identity)``: the first level not solved here (``p`` when all were) and the state
    before it.
    """
    levels = stack.row_starts.shape[0] - 1
    while level < levels:
        first = stack.row_starts[level]
        last = stack.row_starts[level + 1]
        free = basis.shape[1]
        out.frees[level] = free
        if free == 0 or last == first:
            out.kinds[level] = NO_FREE_DIRECTION if free == 0 else EMPTY
            out.ranks[level] = 0
            out.xs[level] = x
            level += 1
            continue
        A = stack.A[first:last]
        b = stack.b[first:last]
        if not basis_is_identity and _is_identity(A):
            # A = I: M = Z has orthonormal columns, every singular value is 1 and the rank is the
            # whole freedom; the general step below with s = 1: z = Z^T (c - rho x) / (1 + rho).
            regularisation = max(tolerances.damping_squared, tolerances.regularisation * free)
            rotated = basis
            weights = (basis.T @ (b - x - regularisation * x)) / (1.0 + regularisation)
            curvature = np.full(free, 1.0 + regularisation)
            rank = free
        else:
            projected = np.ascontiguousarray(A @ basis)
            target = b - A @ x
            u, singular_values, vh = np.linalg.svd(projected, full_matrices=True)
            count = singular_values.shape[0]
            largest = singular_values[0] if count else 0.0
            rank = rank_of(singular_values, largest, tolerances.rank_rtol, tolerances.rank_atol)
            rotated = np.ascontiguousarray(basis @ vh.T)  # free directions along M's V
            squares = singular_values * singular_values
            regularisation = max(
                tolerances.damping_squared, tolerances.regularisation * squares.sum()
            )
            # z = V w with w_i = (s_i (U^T c)_i - rho (W^T x)_i) / (s_i^2 + rho) along M's
            # singular directions and w_i = -(W^T x)_i past them (W = Z V): the QP's H z = -g,
            # H = diag(curvature) in these coordinates.
            weights = -(rotated.T @ x)
            head = singular_values * (u.T @ target)[:count] + regularisation * weights[:count]
            curvature = np.full(free, regularisation)
            curvature[:count] += squares
            weights[:count] = head / curvature[:count]
        step = rotated @ weights
        kind = SOLVED
        out.iterations[level] = 0
        if not _inside(step, x, box, tolerances.snap):
            if tolerances.active_set_iterations <= 0:
                out.kinds[level] = -1
                return level, x, basis, basis_is_identity
            step, iterations, status = bounded_step(
                rotated, curvature, weights, x, box, tolerances, out.states[level]
            )
            out.iterations[level] = iterations
            if status != OPTIMAL:
                out.kinds[level] = GAVE_UP + status
                return level, x, basis, basis_is_identity
            kind = ACTIVE_SET
        x = np.minimum(np.maximum(x + step, box.low), box.high)
        basis = np.ascontiguousarray(rotated[:, rank:])
        basis_is_identity = False
        out.kinds[level] = kind
        out.ranks[level] = rank
        out.xs[level] = x
        level += 1
    out.norms[:] = residual_norms(stack, x)
    return level, x, basis, basis_is_identity
