"""One level of the lexicographic solver outside the compiled descent: the unbounded
least-squares step and the guarded call of the QP backend."""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from .backends import QPBackend, QPOutcome
from .kernels import rank_of
from .linalg import full_svd
from .tolerances import RANK_ATOL, RANK_RTOL


def solve_unbounded(
    projected: NDArray[np.float64],
    target: NDArray[np.float64],
    damping: float,
    offset: NDArray[np.float64],
    scale: float,
) -> QPOutcome:
    """Without bounds a level is linear least squares: ``min ||M z - c||^2 + d^2 ||x + Z z||^2``
    (``M`` (m, r), ``c`` (m,), ``offset = Z^T x`` (r,)).

    Solved by SVD with the solver's rank rule judged against ``scale`` (the level's own norm, not
    the projected matrix's: a level already met by the higher ones projects to about zero), as
    the minimum-norm solution. (A QP solver would only be slower here, and ProxQP may flag a
    singular Hessian as dual infeasible although the objective is bounded below.)
    """
    start = time.perf_counter()
    if damping > 0.0:
        free = projected.shape[1]
        hessian = projected.T @ projected + damping**2 * np.eye(free)
        z = np.linalg.solve(hessian, projected.T @ target - damping**2 * offset)
    else:
        u, singular_values, vh = full_svd(projected)
        keep = rank_of(singular_values, scale, RANK_RTOL, RANK_ATOL)
        z = vh[:keep].T @ ((u[:, :keep].T @ target) / singular_values[:keep])
    solved = bool(np.all(np.isfinite(z)))
    return QPOutcome(
        np.asarray(z, dtype=np.float64), None, solved, "" if solved else "non-finite", 0,
        time.perf_counter() - start,
    )  # fmt: skip


def guarded_solve(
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

    An exception, or a "solved" ``z`` that is not finite or has the wrong shape, becomes a failed
    outcome instead of crashing the tick or poisoning the solution (and the next tick's warm
    start) with NaN.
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
