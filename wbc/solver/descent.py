"""The compiled descent of the lexicographic solver: level after level, each interior level in
closed form and each bounded one by the exact active-set method (:mod:`wbc.solver.active_set`),
until a level needs the QP backend; run inside the tick's one compiled call
(:func:`wbc.solver.tick.solve_tick`).

The arithmetic it shares with the Python path (the rank rule, the snapped box, the residuals)
and its argument types live in :mod:`wbc.solver.level_rules`.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .active_set import kkt_holds, project
from .level_rows import level_rows
from .level_rules import (
    Box,
    DescentOutputs,
    Held,
    Matrix,
    Outcome,
    Stack,
    Tolerances,
    Vector,
    band_rank,
    hand_down,
    held_slack,
    hold_rows,
    is_bounded,
    level_regularisation,
    per_level,
    rank_of,
    residual_norms,
    snapped_slack,
    violation_norms,
)
from .products import apply, apply_transposed, times, times_transposed
from .small_svd import level_svd


@njit(cache=True)
def _inside(
    step: Vector, x: Vector, box: Box, held: Held, held_count: int, own_C: Matrix,
    own_d: Vector, snap: float,
) -> bool:  # fmt: skip
    """Whether ``x + step`` keeps every bound and held row (snapped) and meets ``own_C``."""
    for i in range(x.shape[0]):
        if not is_bounded(box.lower[i], box.upper[i]):
            continue
        slack_low, slack_high = snapped_slack(box.lower[i], box.upper[i], x[i], snap)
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
def _is_identity(A: Matrix) -> bool:
    rows, columns = A.shape
    if rows != columns:
        return False
    for i in range(rows):
        for j in range(columns):
            if A[i, j] != (1.0 if i == j else 0.0):
                return False
    return True


@njit(cache=True, inline="always")
def bounded_step(
    rotated: Matrix,
    curvature: Vector,
    weights: Vector,
    x: Vector,
    box: Box,
    held: Held,
    held_count: int,
    own_C: Matrix,
    own_d: Vector,
    tolerances: Tolerances,
    states: NDArray[np.int8],
) -> tuple[Vector, int, Outcome]:
    """A bounded level's exact step ``W w`` (n,) by :func:`~wbc.solver.active_set.project`
    (``W`` (n, r) the rotated free directions, ``diag(curvature)`` the Hessian in them,
    ``weights`` the unconstrained optimum), under the box, the held rows and the level's own
    inequality rows (each with a slack ``s``, weighed as ``||s||^2``). In ``y = (D^(1/2) w,
    s - s0)`` with ``s0 = max(C x - d, 0)`` the level is a least-distance problem with ``y = 0``
    feasible. ``states`` (n + k,): the rows' active sides (box rows, then held rows, then own
    rows by their index among the stack's inequality rows), read as the warm start and written.
    Returns ``(step, iterations, status)``: :attr:`~Outcome.SOLVED_ACTIVE_SET` only when the
    method found an optimum and it passes the KKT check."""
    n, free = rotated.shape
    root = np.sqrt(curvature)
    rows = level_rows(
        rotated, x, box.lower, box.upper, held.C, held.d, held_count, own_C, own_d,
        tolerances.snap,
    )  # fmt: skip
    G, low, high, index = rows.G, rows.low, rows.high, rows.places  # rows' place in states
    m = G.shape[0]
    for k in range(m):
        for j in range(free):
            G[k, j] = G[k, j] / root[j]
    y0 = np.zeros(G.shape[1])
    y0[:free] = root * weights
    y0[free:] = -rows.excess
    guess = np.empty(m, dtype=np.int8)
    for k in range(m):
        guess[k] = states[index[k]]
    y, multipliers, iterations, status = project(
        y0, G, low, high, guess, tolerances.active_set_iterations, tolerances.feasibility,
        tolerances.dual_rtol, tolerances.independence_rtol,
    )  # fmt: skip
    states[:] = 0
    if status == Outcome.SOLVED_ACTIVE_SET and not kkt_holds(
        y, y0, G, low, high, multipliers, tolerances.feasibility, tolerances.stationarity_rtol,
        tolerances.dual_rtol, tolerances.conditioning_factor,
    ):  # fmt: skip
        status = Outcome.KKT_FAILED
    if status != Outcome.SOLVED_ACTIVE_SET:
        return np.zeros(n), iterations, status
    for k in range(m):
        states[index[k]] = guess[k]
    return apply(rotated, y[:free] / root), iterations, status


@njit(cache=True, inline="always")
def descend_levels(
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
    ``I``); ``held[:held_count]`` their inequality rows. Writes ``out`` for the levels passed.
    Returns ``(level, x, basis, basis_is_identity, held_count)``: the first level not solved
    here (``p`` when all were) and the state before it.
    """
    levels = stack.row_starts.shape[0] - 1
    while level < levels:
        first = stack.row_starts[level]
        last = stack.row_starts[level + 1]
        own_C = stack.C[stack.inequality_starts[level] : stack.inequality_starts[level + 1]]
        own_d = stack.d[stack.inequality_starts[level] : stack.inequality_starts[level + 1]]
        carried = out.carried_count[0]  # rows the level above handed down (singularity band)
        free = basis.shape[1]
        out.frees[level] = free
        if free == 0 or (last == first and carried == 0 and own_C.shape[0] == 0):
            out.carried_count[0] = 0
            out.kinds[level] = Outcome.NO_FREE_DIRECTION if free == 0 else Outcome.EMPTY
            out.ranks[level] = 0
            out.xs[level] = x
            held_count = hold_rows(held, held_count, own_C, own_d, x)
            level += 1
            continue
        if carried:
            n = x.shape[0]
            A = np.concatenate((stack.A[first:last], out.carried[:carried, :n]))
            b = np.concatenate((stack.b[first:last], out.carried[:carried, n]))
        else:
            A = stack.A[first:last]
            b = stack.b[first:last]
        pending = np.empty((0, x.shape[0] + 1))  # the rows this level hands down, if any
        own_size = 0.0
        for r in range(own_C.shape[0]):
            projected_row = own_C[r] @ basis
            own_size += projected_row @ projected_row
        if A.shape[0] == 0:
            # inequality rows only: the regularised pull of x towards 0 in the free directions
            regularisation = level_regularisation(
                tolerances.damping_squared, tolerances.regularisation, own_size
            )
            rotated = basis
            weights = -apply_transposed(basis, x)
            curvature = np.full(free, regularisation)
            rank = 0
        elif not basis_is_identity and _is_identity(A) and own_C.shape[0] == 0:
            # A = I: M = Z has orthonormal columns, every singular value is 1 and the rank is the
            # whole freedom; the general step below with s = 1: z = Z^T (c - rho x) / (1 + rho).
            regularisation = max(tolerances.damping_squared, tolerances.regularisation * free)
            rotated = basis
            weights = apply_transposed(basis, b - x - regularisation * x) / (1.0 + regularisation)
            curvature = np.full(free, 1.0 + regularisation)
            rank = free
        else:
            # M = A Z, and the free directions along M's V: Z V (A and V themselves while Z = I)
            projected = np.ascontiguousarray(A) if basis_is_identity else times(A, basis)
            target = b - apply(A, x)
            u, singular_values, vh = level_svd(
                projected, out.rotations[level], out.rotation_sizes[level : level + 1]
            )
            count = singular_values.shape[0]
            largest = singular_values[0] if count else 0.0
            rank = rank_of(singular_values, largest, tolerances.rank_rtol, tolerances.rank_atol)
            rotated = (
                np.ascontiguousarray(vh.T) if basis_is_identity else times_transposed(basis, vh)
            )
            own_rows = projected[: last - first]  # the level's own size, not what it was handed
            own_scale = np.sqrt(np.sum(own_rows * own_rows))
            last_level = level + 1 == levels
            band = per_level(tolerances.singularity_bands, level, 0.0)
            strong = band_rank(singular_values, rank, band, own_scale, last_level)
            if strong < rank:  # the near-singular directions go to the next level, weighted
                pending = np.empty((rank - strong, x.shape[0] + 1))
                hand_down(
                    u, singular_values, rotated, target, x, strong, rank,
                    band, own_scale, tolerances.damping_squared, pending,
                )  # fmt: skip
                count = strong
                rank = strong
            squares = singular_values * singular_values
            size = squares.sum() if carried == 0 else own_scale * own_scale  # its own rows' size
            regularisation = level_regularisation(
                tolerances.damping_squared, tolerances.regularisation, size + own_size
            )
            # z = V w with w_i = (s_i (U^T c)_i - rho (W^T x)_i) / (s_i^2 + rho) along M's
            # singular directions and w_i = -(W^T x)_i past them (W = Z V): the QP's H z = -g,
            # H = diag(curvature) in these coordinates.
            weights = -apply_transposed(rotated, x)
            head = (
                singular_values[:count] * apply_transposed(u, target)[:count]
                + regularisation * weights[:count]
            )
            curvature = np.full(free, regularisation)
            curvature[:count] += squares[:count]
            weights[:count] = head / curvature[:count]
        step = apply(rotated, weights)
        kind = Outcome.SOLVED_INTERIOR
        out.iterations[level] = 0
        if not _inside(step, x, box, held, held_count, own_C, own_d, tolerances.snap):
            if tolerances.active_set_iterations <= 0:
                out.kinds[level] = Outcome.NEEDS_QP
                return level, x, basis, basis_is_identity, held_count
            step, iterations, status = bounded_step(
                rotated, curvature, weights, x, box, held, held_count, own_C, own_d, tolerances,
                out.states[level],
            )  # fmt: skip
            out.iterations[level] = iterations
            if status != Outcome.SOLVED_ACTIVE_SET:
                out.kinds[level] = status
                return level, x, basis, basis_is_identity, held_count
            kind = Outcome.SOLVED_ACTIVE_SET
        out.carried[: pending.shape[0]] = pending
        out.carried_count[0] = pending.shape[0]
        x = np.minimum(np.maximum(x + step, box.lower), box.upper)
        basis = np.ascontiguousarray(rotated[:, rank:])
        basis_is_identity = basis_is_identity and last == first  # only rows of C: Z unchanged
        out.kinds[level] = kind
        out.ranks[level] = rank
        out.xs[level] = x
        held_count = hold_rows(held, held_count, own_C, own_d, x)
        level += 1
    out.norms[:] = residual_norms(stack, x)
    out.violations[:] = violation_norms(stack, x)
    return level, x, basis, basis_is_identity, held_count
