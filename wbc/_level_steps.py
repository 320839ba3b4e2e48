"""Building blocks of one level of :class:`~wbc.lexicographic.LexicographicSolver`: argument
checks, the unbounded least-squares step, the level's snapped box and the guarded backend call.
(The interior levels' closed form is compiled, in :mod:`wbc._kernels`.)"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from ._validation import as_finite_matrix, as_finite_vector
from .exceptions import InvalidArgumentError
from .qp_backends import QPBackend, QPOutcome

#: A level's distance to a bound (units of x) below which the next levels may not move towards
#: that bound at all: tightens the box by at most this much, and spares the QP a sliver.
BOUND_SNAP = 1e-7


def _check_levels(
    levels: Sequence[tuple[ArrayLike, ArrayLike]], n: int | None
) -> tuple[list[tuple[NDArray[np.float64], NDArray[np.float64]]], int]:
    checked = []
    for index, level in enumerate(levels):
        if len(level) != 2:
            raise InvalidArgumentError(
                f"level {index} must be a pair (A, b), got {len(level)} items"
            )
        A = as_finite_matrix(level[0], n, f"A of level {index}")
        n = A.shape[1]
        b = as_finite_vector(level[1], A.shape[0], f"b of level {index}")
        checked.append((A, b))
    if n is None:
        raise InvalidArgumentError("the problem size is unknown: give at least one level or bounds")
    return checked, n


def _check_bounds(
    lower: ArrayLike | None, upper: ArrayLike | None, n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    low = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=float)
    high = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=float)
    for name, bound in (("lower", low), ("upper", high)):
        if bound.shape != (n,):
            raise InvalidArgumentError(f"{name} must have shape ({n},), got {bound.shape}")
        if np.any(np.isnan(bound)):
            raise InvalidArgumentError(f"{name} must not contain NaN")
    if np.any(low > high):
        bad = np.flatnonzero(low > high)
        raise InvalidArgumentError(f"lower > upper at indices {bad.tolist()}: the box is empty")
    return low, high


def _solve_unbounded(
    projected: NDArray[np.float64],
    target: NDArray[np.float64],
    damping: float,
    offset: NDArray[np.float64],
    tolerance: float,
) -> QPOutcome:
    """Without bounds a level is linear least squares: ``min ||M z - c||^2 + d^2 ||x + Z z||^2``.

    Solved by SVD, treating singular values below ``tolerance`` as zero (minimum-norm solution).
    (A QP solver would only be slower here, and ProxQP may flag a singular Hessian as dual
    infeasible although the objective is bounded below.)
    """
    start = time.perf_counter()
    if damping > 0.0:
        free = projected.shape[1]
        hessian = projected.T @ projected + damping**2 * np.eye(free)
        z = np.linalg.solve(hessian, projected.T @ target - damping**2 * offset)
    else:
        u, singular_values, vh = np.linalg.svd(projected, full_matrices=False)
        keep = singular_values > tolerance
        z = vh[keep].T @ ((u[:, keep].T @ target) / singular_values[keep])
    solved = bool(np.all(np.isfinite(z)))
    status = "least squares" if solved else "non-finite"
    return QPOutcome(
        np.asarray(z, dtype=np.float64), None, solved, status, 0, time.perf_counter() - start
    )


def _guarded_solve(
    backend: QPBackend,
    slot: int,
    H: NDArray[np.float64],
    g: NDArray[np.float64],
    C: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    z_guess: NDArray[np.float64] | None,
    duals_guess: NDArray[np.float64] | None,
) -> QPOutcome:
    """``backend.solve``, with its contract enforced: never raises, ``solved`` only if usable.

    The built-in backends keep the contract; a custom one may not. An exception, or a "solved"
    ``z`` that is not finite or has the wrong shape, becomes a failed level instead of crashing
    the tick or poisoning the solution (and the next tick's warm start) with NaN.
    """
    start = time.perf_counter()
    try:
        outcome = backend.solve(slot, H, g, C, lower, upper, z_guess, duals_guess)
    except Exception as error:
        elapsed = time.perf_counter() - start
        return QPOutcome(np.zeros(H.shape[0]), None, False, f"exception: {error}", 0, elapsed)
    z = np.asarray(outcome.z)
    if outcome.solved and (z.shape != (H.shape[0],) or not np.all(np.isfinite(z))):
        problem = "non-finite" if z.shape == (H.shape[0],) else f"wrong shape {z.shape}"
        return QPOutcome(
            np.zeros(H.shape[0]), None, False, f"{problem} z ({outcome.status})",
            outcome.iterations, outcome.solve_time,
        )  # fmt: skip
    return outcome


def _norm(vector: NDArray[np.float64]) -> float:
    """``np.linalg.norm`` of a vector (the same ``sqrt(v @ v)``), without its overhead."""
    return math.sqrt(float(vector @ vector))


def _full_svd(
    matrix: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``np.linalg.svd(matrix, full_matrices=True)`` (the same LAPACK ``gesdd``), called directly."""
    u, singular_values, vh, info = lapack.dgesdd(matrix, compute_uv=1, full_matrices=1)
    if info != 0:  # did not converge: numpy's wrapper raises LinAlgError as before
        return np.linalg.svd(matrix, full_matrices=True)
    return u, singular_values, vh


def _snapped_slacks(
    x: NDArray[np.float64],
    low: NDArray[np.float64],
    high: NDArray[np.float64],
    bounded_rows: NDArray[np.intp] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The level's box for its step, ``low - x <= step <= high - x`` on the bounded rows.

    A higher level's x sits within the QP tolerance of its active bounds, leaving slacks of
    ~1e-9 that make ProxQP crawl (up to 1e5 iterations, seconds per tick); slacks closer to zero
    than ``BOUND_SNAP`` become 0 (z = 0 stays feasible). ``bounded_rows=None``: every row.
    """
    if bounded_rows is None:
        slack_low = low - x
        slack_high = high - x
    else:
        slack_low = low[bounded_rows] - x[bounded_rows]
        slack_high = high[bounded_rows] - x[bounded_rows]
    slack_low[slack_low > -BOUND_SNAP] = 0.0
    slack_high[slack_high < BOUND_SNAP] = 0.0
    return slack_low, slack_high
