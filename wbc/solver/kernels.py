"""Compiled (numba) arithmetic of the lexicographic solver, shared by its Python and compiled
paths: the rank rule, the snapped box, the closed-form descent through interior levels, the
start point and the residuals.

A level's optimum is *interior* when its regularised least-squares minimiser keeps every bounded
row strictly inside the level's (snapped) box: no bound is active, every multiplier is zero, and
the minimiser, which has a closed form in the singular directions of ``M = A Z``, *is* the QP's
optimum. :func:`descend` runs that closed form level after level and stops at the first level
whose step would leave the box; that level needs a QP. Compiled once per machine
(``cache=True``: numba keeps the machine code on disk).
"""

from __future__ import annotations

from typing import NamedTuple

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


class Tolerances(NamedTuple):
    """The solver's scalars, as one argument of the compiled descent."""

    damping_squared: float
    regularisation: float
    rank_rtol: float
    rank_atol: float
    snap: float


class Stack(NamedTuple):
    """The stacked levels: ``A`` (m, n), ``b`` (m,), ``row_starts`` (p + 1,) int64, and their
    inequality rows ``C`` (k, n), ``d`` (k,), ``inequality_starts`` (p + 1,) int64."""

    A: Matrix
    b: Vector
    row_starts: Counts
    C: Matrix
    d: Vector
    inequality_starts: Counts


class Held(NamedTuple):
    """The higher levels' inequality rows the next levels must keep, ``C x <= d`` (rows
    ``[:count]`` of arrays with room for every inequality row of the stack)."""

    C: Matrix
    d: Vector


class Box(NamedTuple):
    """The box ``low <= x <= high`` (n,) and which rows have a finite bound (n,)."""

    low: Vector
    high: Vector
    bounded: Mask


class DescentOutputs(NamedTuple):
    """Written by :func:`descend`, one row/entry per level: the solution after the level
    (p, n), the rank it fixed, the free dimension it had, what happened (:data:`SOLVED`,
    :data:`NO_FREE_DIRECTION`, :data:`EMPTY`); ``norms`` and ``violations`` (p,): when every
    level is done, each level's residual and inequality violation at the final ``x``."""

    xs: Matrix
    ranks: Counts
    frees: Counts
    kinds: Counts
    norms: Vector
    violations: Vector


@njit(cache=True)
def rank_of(singular_values: Vector, scale: float, rtol: float, atol: float) -> int:
    """The rank rule: how many singular values exceed ``rtol * scale + atol`` (``scale``: the
    largest singular value, or the norm of the matrix the rank is judged against)."""
    tolerance = rtol * scale + atol
    rank = 0
    for value in singular_values:
        if value > tolerance:
            rank += 1
    return rank


@njit(cache=True)
def snapped_slack(low: float, high: float, x: float, snap: float) -> tuple[float, float]:
    """The step a row may take, ``(low - x, high - x)``, with slacks closer to 0 than ``snap``
    set to 0: a higher level that stopped within the QP's tolerance of a bound leaves ~1e-9
    slivers that make the QP crawl; ``z = 0`` stays feasible."""
    slack_low = low - x
    if slack_low > -snap:
        slack_low = 0.0
    slack_high = high - x
    if slack_high < snap:
        slack_high = 0.0
    return slack_low, slack_high


@njit(cache=True)
def snapped_slacks(
    x: Vector, low: Vector, high: Vector, rows: NDArray[np.intp], snap: float
) -> tuple[Vector, Vector]:
    """:func:`snapped_slack` of the rows ``rows``, as two vectors (len(rows),)."""
    slack_low = np.empty(rows.shape[0])
    slack_high = np.empty(rows.shape[0])
    for k in range(rows.shape[0]):
        i = rows[k]
        slack_low[k], slack_high[k] = snapped_slack(low[i], high[i], x[i], snap)
    return slack_low, slack_high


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
def held_slack(row: Vector, bound: float, x: Vector, snap: float) -> float:
    """How far ``row . x`` may still grow under ``bound`` (0 within ``snap`` of it, never < 0):
    the higher levels' solution keeps their rows to within the QP's tolerance."""
    slack = bound - float(row @ x)
    return slack if slack >= snap else 0.0


@njit(cache=True)
def _inside(
    step: Vector, x: Vector, box: Box, held: Held, held_count: int, own_C: Matrix,
    own_d: Vector, snap: float,
) -> bool:  # fmt: skip
    """Whether ``x + step`` keeps every bound and held row (snapped) and meets ``own_C``."""
    for i in range(x.shape[0]):
        if not box.bounded[i]:
            continue
        slack_low, slack_high = snapped_slack(box.low[i], box.high[i], x[i], snap)
        if not (step[i] >= slack_low and step[i] <= slack_high):  # NaN fails: the QP decides
            return False
    for r in range(held_count):
        if not held.C[r] @ step <= held_slack(held.C[r], held.d[r], x, snap):
            return False
    for r in range(own_C.shape[0]):  # noqa: SIM110 (an explicit loop compiles)
        if not own_C[r] @ (x + step) <= own_d[r]:
            return False
    return True


@njit(cache=True)
def hold_rows(held: Held, held_count: int, own_C: Matrix, own_d: Vector, x: Vector) -> int:
    """Append a solved level's rows to ``held`` as ``C x <= d + w*`` with its optimal slack
    ``w* = max(C x - d, 0)`` at ``x``; returns the new count."""
    for r in range(own_C.shape[0]):
        held.C[held_count] = own_C[r]
        held.d[held_count] = max(own_d[r], own_C[r] @ x)
        held_count += 1
    return held_count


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
    stack: Stack,
    level: int,
    x: Vector,
    basis: Matrix,
    basis_is_identity: bool,
    box: Box,
    held: Held,
    held_count: int,
    tolerances: Tolerances,
    out: DescentOutputs,
) -> tuple[int, Vector, Matrix, bool, int]:
    """Closed-form levels from ``level`` on, until one needs a QP.

    ``x`` (n,) and ``basis`` (n, free) are the higher levels' solution and the orthonormal
    basis of their null space (``basis_is_identity`` while no level was solved: then ``basis`` is
    ``I``); ``held[:held_count]`` their inequality rows. A level's closed form is its optimum
    when it keeps every bound and held row and meets the level's own inequality rows (no slack
    needed). Writes ``out`` for the levels passed. Returns ``(level, x, basis,
    basis_is_identity, held_count)``: the first level not solved here (``p`` when all were) and
    the state before it.
    """
    levels = stack.row_starts.shape[0] - 1
    while level < levels:
        first = stack.row_starts[level]
        last = stack.row_starts[level + 1]
        own_C = stack.C[stack.inequality_starts[level] : stack.inequality_starts[level + 1]]
        own_d = stack.d[stack.inequality_starts[level] : stack.inequality_starts[level + 1]]
        free = basis.shape[1]
        out.frees[level] = free
        if free == 0 or last == first:
            if free > 0 and not _inside(
                np.zeros_like(x), x, box, held, held_count, own_C, own_d, tolerances.snap
            ):
                return level, x, basis, basis_is_identity, held_count
            if free == 0:
                out.kinds[level] = NO_FREE_DIRECTION
            else:  # met where it stands (its own rows need no slack) or no rows at all
                out.kinds[level] = SOLVED if own_C.shape[0] else EMPTY
            out.ranks[level] = 0
            out.xs[level] = x
            held_count = hold_rows(held, held_count, own_C, own_d, x)
            level += 1
            continue
        A = stack.A[first:last]
        b = stack.b[first:last]
        if not basis_is_identity and _is_identity(A):
            # A = I: M = Z has orthonormal columns, every singular value is 1 and the rank is the
            # whole freedom; the general step below with s = 1: z = Z^T (c - rho x) / (1 + rho).
            regularisation = max(tolerances.damping_squared, tolerances.regularisation * free)
            target = b - x - regularisation * x
            step = basis @ ((basis.T @ target) / (1.0 + regularisation))
            if not _inside(step, x, box, held, held_count, own_C, own_d, tolerances.snap):
                return level, x, basis, basis_is_identity, held_count
            x = np.minimum(np.maximum(x + step, box.low), box.high)
            basis = np.empty((x.shape[0], 0))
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
            # singular directions and w_i = -(W^T x)_i past them (W = Z V): the QP's H z = -g.
            weights = -(rotated.T @ x)
            head = singular_values * (u.T @ target)[:count] + regularisation * weights[:count]
            weights[:count] = head / (squares + regularisation)
            step = rotated @ weights
            if not _inside(step, x, box, held, held_count, own_C, own_d, tolerances.snap):
                return level, x, basis, basis_is_identity, held_count
            x = np.minimum(np.maximum(x + step, box.low), box.high)
            basis = np.ascontiguousarray(rotated[:, rank:])
            basis_is_identity = False
        out.kinds[level] = SOLVED
        out.ranks[level] = rank
        out.xs[level] = x
        held_count = hold_rows(held, held_count, own_C, own_d, x)
        level += 1
    out.norms[:] = residual_norms(stack, x)
    out.violations[:] = violation_norms(stack, x)
    return level, x, basis, basis_is_identity, held_count


@njit(cache=True)
def residual_norms(stack: Stack, x: Vector) -> Vector:
    """``||A_k x - b_k||`` of every level (p,)."""
    residual = stack.A @ x - stack.b
    levels = stack.row_starts.shape[0] - 1
    norms = np.empty(levels)
    for level in range(levels):
        total = 0.0
        for row in range(stack.row_starts[level], stack.row_starts[level + 1]):
            total += residual[row] * residual[row]
        norms[level] = np.sqrt(total)
    return norms


@njit(cache=True)
def violation_norms(stack: Stack, x: Vector) -> Vector:
    """``||max(C_k x - d_k, 0)||`` of every level (p,)."""
    levels = stack.inequality_starts.shape[0] - 1
    norms = np.zeros(levels)
    for level in range(levels):
        total = 0.0
        for row in range(stack.inequality_starts[level], stack.inequality_starts[level + 1]):
            excess = stack.C[row] @ x - stack.d[row]
            if excess > 0.0:
                total += excess * excess
        norms[level] = np.sqrt(total)
    return norms
