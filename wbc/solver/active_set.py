"""Compiled exact solution of a bounded level: a primal active-set method, KKT-checked.

In the level's rotated free coordinates ``w`` (the columns ``W = Z V`` of the null space along
the level's singular directions, :func:`wbc.solver.kernels.descend`) the level's Hessian is
diagonal, ``D = diag(s_i^2 + rho)``, and the unconstrained optimum ``w0`` is the closed form.
With ``y = D^(1/2) w`` the level's QP is a least-distance problem::

    minimise 1/2 ||y - y0||^2   subject to   low <= G y <= high,   G = W[bounded] D^(-1/2)

(``y0 = D^(1/2) w0``; ``low``/``high`` the snapped slacks, so ``y = 0`` is feasible). It is solved
by the primal active-set method from a feasible point (``y = 0``, or the equality-constrained
optimum on last tick's active set when that point is feasible), with the working set kept
linearly independent (a blocking row is never in the span of the working rows) and every
equality-constrained step by an orthogonal (QR) projection. The answer is accepted only if it
passes the KKT conditions (primal feasibility, the multipliers' signs, stationarity) to the
tolerances of :mod:`wbc.solver.tolerances`; otherwise the caller hands the level to ProxQP.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
States = NDArray[np.int8]

#: ``project`` statuses.
OPTIMAL = 0
ITERATION_CAP = 1
DEPENDENT_ROWS = 2
KKT_FAILED = 3


@njit(cache=True)
def _equality_optimum(
    y0: Vector, G: Matrix, rows: NDArray[np.int64], targets: Vector, count: int, rtol: float
) -> tuple[Vector, Matrix, Matrix, bool]:
    """``argmin ||y - y0||`` on ``G[rows[:count]] y = targets[:count]`` by the QR of the rows'
    transpose: ``y = y0 - Q R^-T (G_W y0 - t)``. Returns ``(y, Q, R, independent)``."""
    r = y0.shape[0]
    if count == 0:
        return y0.copy(), np.empty((r, 0)), np.empty((0, 0)), True
    transpose = np.empty((r, count))
    for j in range(count):
        transpose[:, j] = G[rows[j]]
    Q, R = np.linalg.qr(transpose)
    for j in range(count):  # |R_jj| / ||row j||: the sine of row j's angle to the rows before
        if not abs(R[j, j]) > rtol * np.sqrt(transpose[:, j] @ transpose[:, j]):
            return y0.copy(), Q, R, False
    gap = np.empty(count)
    for j in range(count):
        gap[j] = G[rows[j]] @ y0 - targets[j]
    solved = np.empty(count)  # R^T solved = gap (forward substitution)
    for j in range(count):
        total = gap[j]
        for i in range(j):
            total -= R[i, j] * solved[i]
        solved[j] = total / R[j, j]
    return y0 - Q @ solved, Q, R, True


@njit(cache=True)
def _multipliers(y: Vector, y0: Vector, Q: Matrix, R: Matrix, count: int) -> Vector:
    """``lambda`` of ``y - y0 + G_W^T lambda = 0`` (``G_W^T = Q R``): ``-R^-1 Q^T (y - y0)``."""
    if count == 0:
        return np.empty(0)
    right = -(Q.T @ (y - y0))
    values = np.empty(count)
    for j in range(count - 1, -1, -1):  # back substitution
        total = right[j]
        for i in range(j + 1, count):
            total -= R[j, i] * values[i]
        values[j] = total / R[j, j]
    return values


@njit(cache=True)
def _feasible(y: Vector, G: Matrix, low: Vector, high: Vector, feasibility: float) -> bool:
    """``low <= G y <= high`` to ``feasibility (1 + |G_i| |y|)`` (the round-off scale)."""
    values = G @ y
    magnitudes = np.abs(G) @ np.abs(y)
    for i in range(values.shape[0]):
        tolerance = feasibility * (1.0 + magnitudes[i])
        if not (values[i] >= low[i] - tolerance and values[i] <= high[i] + tolerance):
            return False
    return True


@njit(cache=True)
def project(
    y0: Vector,
    G: Matrix,
    low: Vector,
    high: Vector,
    states: States,
    max_iter: int,
    feasibility: float,
    dual_rtol: float,
    independence_rtol: float,
) -> tuple[Vector, Vector, int, int]:
    """``argmin 1/2 ||y - y0||^2`` on ``low <= G y <= high`` (``G`` (m, r); ``y = 0`` feasible).

    ``states`` (m,) int8 is last tick's active set on entry (``+1`` at ``high``, ``-1`` at
    ``low``, ``0`` free) and this solve's on exit. Returns ``(y, multipliers (m,) in ProxQP's
    sign convention (>= 0 at high, <= 0 at low), iterations, status)``.
    """
    m, r = G.shape
    rows = np.empty(r, dtype=np.int64)
    sides = np.empty(r, dtype=np.int64)
    targets = np.empty(r)
    working = np.zeros(m, dtype=np.bool_)
    count = 0
    for i in range(m):
        if states[i] != 0 and count < r:
            rows[count] = i
            sides[count] = states[i]
            targets[count] = high[i] if states[i] > 0 else low[i]
            count += 1
    y = np.zeros(r)
    at_optimum = False
    if count:
        guess, Q, R, independent = _equality_optimum(y0, G, rows, targets, count, independence_rtol)
        if independent and _feasible(guess, G, low, high, feasibility):
            y = guess
            at_optimum = True
            for j in range(count):
                working[rows[j]] = True
        else:
            count = 0
    iterations = 0
    multipliers = np.zeros(m)
    while iterations < max_iter:
        iterations += 1
        target, Q, R, independent = _equality_optimum(
            y0, G, rows, targets, count, independence_rtol
        )
        if not independent:
            return y, multipliers, iterations, DEPENDENT_ROWS
        if not at_optimum and count == r:  # r independent rows fix the point: no step left
            y = target
            at_optimum = True
        if not at_optimum:
            direction = target - y
            size = np.sqrt(direction @ direction)
            alpha, block, block_side = 1.0, -1, 0
            for i in range(m):
                if working[i]:
                    continue
                # A row in the working rows' span (to the independence test's angle) keeps its
                # value along the step (G_W d = 0): it never blocks, and the working set stays
                # independent; the KKT check catches any violation left by round-off.
                norm = np.sqrt(G[i] @ G[i])
                if count:
                    outside = G[i] - Q @ (Q.T @ G[i])
                    if not np.sqrt(outside @ outside) > independence_rtol * norm:
                        continue
                along = G[i] @ direction
                threshold = independence_rtol * size * norm
                if along > threshold:
                    limit, side = (high[i] - G[i] @ y) / along, 1
                elif along < -threshold:
                    limit, side = (low[i] - G[i] @ y) / along, -1
                else:
                    continue
                if limit < alpha:
                    alpha, block, block_side = max(limit, 0.0), i, side
            y = y + alpha * direction
            if block >= 0:
                rows[count], sides[count] = block, block_side
                targets[count] = high[block] if block_side > 0 else low[block]
                working[block] = True
                count += 1
                continue
            at_optimum = True
        values = _multipliers(y, y0, Q, R, count)
        scale = 1.0
        for j in range(count):
            scale = max(scale, abs(values[j]))
        worst, worst_value = -1, -dual_rtol * scale
        for j in range(count):
            if low[rows[j]] == high[rows[j]]:
                continue  # an equality row: its multiplier has no sign
            signed = sides[j] * values[j]
            if signed < worst_value:
                worst, worst_value = j, signed
        if worst < 0:
            states[:] = 0
            for j in range(count):
                states[rows[j]] = sides[j]
                multipliers[rows[j]] = values[j]
            return y, multipliers, iterations, OPTIMAL
        working[rows[worst]] = False
        for j in range(worst, count - 1):
            rows[j], sides[j], targets[j] = rows[j + 1], sides[j + 1], targets[j + 1]
        count -= 1
        at_optimum = False
    return y, multipliers, iterations, ITERATION_CAP


@njit(cache=True)
def kkt_holds(
    y: Vector,
    y0: Vector,
    G: Matrix,
    low: Vector,
    high: Vector,
    multipliers: Vector,
    feasibility: float,
    stationarity_rtol: float,
) -> bool:
    """The KKT conditions of the least-distance problem at ``(y, multipliers)``, checked afresh,
    each to its round-off scale: ``low <= G y <= high`` to ``feasibility (1 + |G_i| |y|)``, a
    multiplier only on a row at its bound (same tolerance) with the right sign, and
    ``|y - y0 + G^T multipliers| <= stationarity_rtol (1 + |y0| + |G|^T |multipliers|)``."""
    if not _feasible(y, G, low, high, feasibility):
        return False
    values = G @ y
    magnitudes = np.abs(G) @ np.abs(y)
    for i in range(values.shape[0]):
        tolerance = feasibility * (1.0 + magnitudes[i])
        if multipliers[i] > 0.0 and not abs(values[i] - high[i]) <= tolerance:
            return False
        if multipliers[i] < 0.0 and not abs(values[i] - low[i]) <= tolerance:
            return False
    residual = np.abs(y - y0 + G.T @ multipliers)
    scale = 1.0 + np.abs(y0) + np.abs(G.T) @ np.abs(multipliers)
    return bool(np.all(residual <= stationarity_rtol * scale))  # NaN fails
