"""Compiled exact solution of a bounded level: a primal active-set method, KKT-checked.

In the level's rotated free coordinates ``w`` (the columns ``W = Z V`` of the null space along
the level's singular directions, :func:`wbc.solver.descent.descend_levels`) the level's Hessian is
diagonal, ``D = diag(s_i^2 + rho)``, and the unconstrained optimum ``w0`` is the closed form.
With ``y = D^(1/2) w`` the level's QP is a least-distance problem::

    minimise 1/2 ||y - y0||^2   subject to   low <= G y <= high,   G = W[bounded] D^(-1/2)

(``y0 = D^(1/2) w0``; ``low``/``high`` the snapped slacks, so ``y = 0`` is feasible). It is solved
by the primal active-set method from a feasible point (``y = 0``, or the equality-constrained
optimum on last tick's active set when that point is feasible), with the working set kept
linearly independent (a blocking row is never in the span of the working rows) and every
equality-constrained step by an orthogonal projection on a QR factorisation of the working rows
that each added or dropped row updates (:mod:`wbc.solver.working_set`). The answer is accepted only if it
passes the KKT conditions (primal feasibility, the multipliers' signs, stationarity) to the
tolerances of :mod:`wbc.solver.tolerances`; otherwise the caller hands the level to ProxQP.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .level_rules import Outcome
from .working_set import add_row, equality_optimum, remove_row, reset

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
States = NDArray[np.int8]


@njit(cache=True)
def _row_value(G: Matrix, i: int, y: Vector) -> tuple[float, float]:
    """``(G_i y, |G_i| |y|)``: row ``i``'s value and its round-off scale."""
    value = 0.0
    magnitude = 0.0
    for k in range(y.shape[0]):
        value += G[i, k] * y[k]
        magnitude += abs(G[i, k] * y[k])
    return value, magnitude


@njit(cache=True)
def _feasible(y: Vector, G: Matrix, low: Vector, high: Vector, feasibility: float) -> bool:
    """``low <= G y <= high`` to ``feasibility (1 + |G_i| |y|)`` (the round-off scale)."""
    for i in range(G.shape[0]):
        value, magnitude = _row_value(G, i, y)
        tolerance = feasibility * (1.0 + magnitude)
        if not (value >= low[i] - tolerance and value <= high[i] + tolerance):
            return False
    return True


@njit(cache=True)
def _products(G: Matrix, y: Vector, out: Vector) -> None:
    """``out = G y`` without a BLAS call (the matrices here are small)."""
    m, r = G.shape
    for i in range(m):
        total = 0.0
        for k in range(r):
            total += G[i, k] * y[k]
        out[i] = total


@njit(cache=True)
def _gap(
    G: Matrix, y0: Vector, rows: NDArray[np.int64], targets: Vector, count: int, gap: Vector
) -> Vector:
    """``gap[:count] = G_W y0 - t``; returns ``gap``."""
    r = y0.shape[0]
    for j in range(count):
        total = -targets[j]
        for k in range(r):
            total += G[rows[j], k] * y0[k]
        gap[j] = total
    return gap


@njit(cache=True)
def _blocking_row(
    G: Matrix,
    low: Vector,
    high: Vector,
    working: NDArray[np.bool_],
    alongs: Vector,
    current: Vector,
    norms: Vector,
    size: float,
    basis: Matrix,
    R: Matrix,
    count: int,
    rtol: float,
    skipped: NDArray[np.bool_],
) -> tuple[float, int, int]:
    """The step length ``alpha <= 1`` along ``d`` (``alongs = G d``, ``current = G y``) and
    the row that blocks it first, with its side (``-1`` if none blocks); the blocking row is
    appended to the working rows' QR (``basis``, ``R``, ``count`` rows before it).

    A row in the working rows' span (to the independence test's angle ``rtol``) keeps its value
    along the step (``G_W d = 0``): it never blocks, so the working set stays independent (the
    KKT check catches any violation left by round-off). Only the first blocking row is tested
    for that (by :func:`~wbc.solver.working_set.add_row` itself, which leaves the range
    unchanged when it refuses a row), and the scan repeats without it when it is in the span."""
    skipped[:] = False
    while True:
        alpha, block, block_side = 1.0, -1, 0
        for i in range(G.shape[0]):
            if working[i] or skipped[i]:
                continue
            along = alongs[i]
            threshold = rtol * size * norms[i]
            if along > threshold:
                limit, side = (high[i] - current[i]) / along, 1
            elif along < -threshold:
                limit, side = (low[i] - current[i]) / along, -1
            else:
                continue
            if limit < alpha:
                alpha, block, block_side = max(limit, 0.0), i, side
        if block < 0 or add_row(basis, R, count, G[block], rtol):
            return alpha, block, block_side
        skipped[block] = True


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
) -> tuple[Vector, Vector, int, Outcome]:
    """``argmin 1/2 ||y - y0||^2`` on ``low <= G y <= high`` (``G`` (m, r); ``y = 0`` feasible).

    ``states`` (m,) int8 is last tick's active set on entry (``+1`` at ``high``, ``-1`` at
    ``low``, ``0`` free) and this solve's on exit. Returns ``(y, multipliers (m,) in ProxQP's
    sign convention (>= 0 at high, <= 0 at low), iterations, status)``; the status is
    :attr:`Outcome.SOLVED_ACTIVE_SET` at an optimum, else :attr:`Outcome.ITERATION_CAP`.
    """
    m, r = G.shape
    rows = np.empty(r, dtype=np.int64)
    sides = np.empty(r, dtype=np.int64)
    targets = np.empty(r)
    working = np.zeros(m, dtype=np.bool_)
    basis = np.empty((r, r))  # the working rows' QR (wbc.solver.working_set)
    R = np.empty((r, r))
    gap = np.empty(r)
    values = np.empty(r)  # the working rows' multipliers
    target = np.empty(r)
    alongs = np.empty(m)  # G (target - y)
    current = np.empty(m)  # G y
    skipped = np.zeros(m, dtype=np.bool_)  # scratch of _blocking_row
    reset(basis)
    count = 0
    for i in range(m):  # last tick's active set, if independent and its optimum is feasible
        if states[i] != 0:
            if not add_row(basis, R, count, G[i], independence_rtol):
                count = -1
                break
            rows[count] = i
            sides[count] = states[i]
            targets[count] = high[i] if states[i] > 0 else low[i]
            count += 1
    y = np.zeros(r)
    at_optimum = False
    if count > 0:
        equality_optimum(y0, basis, R, count, _gap(G, y0, rows, targets, count, gap), y, values)
        if _feasible(y, G, low, high, feasibility):
            at_optimum = True
            for j in range(count):
                working[rows[j]] = True
        else:
            y[:] = 0.0
            count = -1
    if count < 0:
        reset(basis)
        count = 0
    _products(G, y, current)  # kept equal to G y: updated with each step
    norms = np.empty(m)
    for i in range(m):
        norms[i] = np.sqrt(G[i] @ G[i])
    iterations = 0
    multipliers = np.zeros(m)
    while iterations < max_iter:
        iterations += 1
        equality_optimum(
            y0, basis, R, count, _gap(G, y0, rows, targets, count, gap), target, values
        )  # fmt: skip
        if not at_optimum and count == r:  # r independent rows fix the point: no step left
            y[:] = target
            _products(G, y, current)
            at_optimum = True
        if not at_optimum:
            size = 0.0
            for k in range(r):
                target[k] -= y[k]  # now the direction
                size += target[k] * target[k]
            size = np.sqrt(size)
            _products(G, target, alongs)
            alpha, block, block_side = _blocking_row(
                G, low, high, working, alongs, current, norms, size, basis, R, count,
                independence_rtol, skipped,
            )  # fmt: skip
            for k in range(r):
                y[k] += alpha * target[k]
            for i in range(m):
                current[i] += alpha * alongs[i]
            if block >= 0:  # already appended to the QR by _blocking_row
                rows[count], sides[count] = block, block_side
                targets[count] = high[block] if block_side > 0 else low[block]
                working[block] = True
                count += 1
                continue
            at_optimum = True
        # A multiplier is judged by its term in the gradient, |lambda_j| |G_j|: it counts as
        # zero below dual_rtol times the largest term (rows of very different sizes, as in a
        # level whose free directions past its rank are scaled by 1/sqrt(rho), would otherwise
        # leave a "negligible" multiplier of a large row that the stationarity check sees).
        scale = 0.0
        for j in range(count):
            scale = max(scale, abs(values[j]) * norms[rows[j]])
        worst, worst_value = -1, -dual_rtol * scale
        for j in range(count):
            if low[rows[j]] == high[rows[j]]:
                continue  # an equality row: its multiplier has no sign
            signed = sides[j] * values[j] * norms[rows[j]]
            if signed < worst_value:
                worst, worst_value = j, signed
        if worst < 0:
            states[:] = 0
            for j in range(count):
                states[rows[j]] = sides[j]
                multipliers[rows[j]] = values[j]  # (a negligible one may have either sign)
            return y, multipliers, iterations, Outcome.SOLVED_ACTIVE_SET
        working[rows[worst]] = False
        remove_row(basis, R, count, worst)
        for j in range(worst, count - 1):
            rows[j], sides[j], targets[j] = rows[j + 1], sides[j + 1], targets[j + 1]
        count -= 1
        at_optimum = False
    return y, multipliers, iterations, Outcome.ITERATION_CAP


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
    dual_rtol: float,
    conditioning_factor: float,
) -> bool:
    """The KKT conditions of the least-distance problem at ``(y, multipliers)``, checked afresh,
    each to its round-off scale: ``low <= G y <= high`` to ``feasibility (1 + |G_i| |y|)``, a
    multiplier only on a row at its bound (same tolerance) with the right sign (either sign when
    its gradient term ``|lambda_i| |G_i|`` is below ``dual_rtol`` times the largest one, as
    :func:`project` judges it), and
    ``|y - y0 + G^T multipliers| <= stationarity_rtol (1 + |y0| + |G|^T |multipliers|)``.

    When the rows' values miss that tolerance, they are checked once more to the round-off of
    the projection that computed ``y``: ``y`` is ``y0`` projected on the working rows (those
    with a multiplier), so its rows are accurate to about ``eps kappa |G_i| (|y0| + |y|)``
    (``kappa`` the working rows' condition number); ``conditioning_factor`` times that is
    added to each row's tolerance."""
    if _kkt_within(
        y, y0, G, low, high, multipliers, feasibility, stationarity_rtol, dual_rtol, 0.0
    ):
        return True
    working = np.flatnonzero(multipliers != 0.0)
    if working.shape[0] == 0:
        return False
    singular_values = np.linalg.svd(G[working], full_matrices=False)[1]
    if not singular_values[-1] > 0.0:
        return False
    kappa = singular_values[0] / singular_values[-1]
    roundoff = conditioning_factor * np.finfo(np.float64).eps * kappa
    roundoff *= np.sqrt(y0 @ y0) + np.sqrt(y @ y)
    return _kkt_within(
        y, y0, G, low, high, multipliers, feasibility, stationarity_rtol, dual_rtol, roundoff
    )


@njit(cache=True)
def _kkt_within(
    y: Vector,
    y0: Vector,
    G: Matrix,
    low: Vector,
    high: Vector,
    multipliers: Vector,
    feasibility: float,
    stationarity_rtol: float,
    dual_rtol: float,
    roundoff: float,
) -> bool:
    """:func:`kkt_holds` with ``roundoff |G_i|`` added to each row's feasibility tolerance."""
    m, r = G.shape
    residual = y - y0  # + G^T multipliers, below
    scale = 1.0 + np.abs(y0)  # + |G|^T |multipliers|
    largest = 0.0
    for i in range(m):
        if multipliers[i] != 0.0:
            largest = max(largest, abs(multipliers[i]) * np.sqrt(G[i] @ G[i]))
    for i in range(m):
        value, magnitude = _row_value(G, i, y)
        norm = np.sqrt(G[i] @ G[i])
        tolerance = feasibility * (1.0 + magnitude) + roundoff * norm
        if not (value >= low[i] - tolerance and value <= high[i] + tolerance):
            return False  # NaN fails
        multiplier = multipliers[i]
        if multiplier == 0.0:
            continue
        at_high = abs(value - high[i]) <= tolerance
        at_low = abs(value - low[i]) <= tolerance
        negligible = abs(multiplier) * norm <= dual_rtol * largest
        if multiplier > 0.0 and not (at_high or (negligible and at_low)):
            return False
        if multiplier < 0.0 and not (at_low or (negligible and at_high)):
            return False
        for k in range(r):
            residual[k] += G[i, k] * multiplier
            scale[k] += abs(G[i, k] * multiplier)
    for k in range(r):  # noqa: SIM110 (an explicit loop compiles)
        if not abs(residual[k]) <= stationarity_rtol * scale[k]:
            return False
    return True
