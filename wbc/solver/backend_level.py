"""One level of the lexicographic solver outside the compiled descent: the unbounded
least-squares step and the guarded call of the QP backend."""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .backends import QPBackend, QPOutcome
from .level_rows import level_rows
from .level_rules import Held, level_regularisation
from .tolerances import BOUND_SNAP, REGULARISATION


def solve_unbounded(
    svd: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    rank: int,
    target: NDArray[np.float64],
    damping: float,
    offset: NDArray[np.float64],
) -> QPOutcome:
    """Without bounds a level is linear least squares: ``min ||M z - c||^2 + d^2 ||x + Z z||^2``
    (``M`` (m, r), ``c`` (m,), ``offset = Z^T x`` (r,)), solved in the level's one SVD
    ``svd = (U (m, m), s, V^T (r, r))`` of ``M`` (the one the solver keeps for the next levels'
    null space).

    Without damping, the minimum-norm solution on the ``rank`` singular directions the solver
    fixes (the same rank as the null space it leaves); with damping, every direction:
    ``w_i = (s_i (U^T c)_i - d^2 (V^T offset)_i) / (s_i^2 + d^2)``. (A QP solver would only be
    slower here, and ProxQP may flag a singular Hessian as dual infeasible although the objective
    is bounded below.)
    """
    start = time.perf_counter()
    u, singular_values, vh = svd
    count = singular_values.shape[0]
    if damping > 0.0:
        damping_squared = damping**2
        weights = -(vh @ offset)  # past the singular values: pulled towards x = 0
        head = singular_values * (u[:, :count].T @ target) + damping_squared * weights[:count]
        weights[:count] = head / (singular_values**2 + damping_squared)
        z = vh.T @ weights
    else:
        z = vh[:rank].T @ ((u[:, :rank].T @ target) / singular_values[:rank])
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


class LevelQP(NamedTuple):
    """A level's QP in ``y = (z, w)``: ``min 1/2 y^T H y + g^T y`` s.t. ``lower <= rows y <= upper``."""

    hessian: NDArray[np.float64]
    gradient: NDArray[np.float64]
    rows: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]


def level_qp(
    projected: NDArray[np.float64],
    target: NDArray[np.float64],
    own_C: NDArray[np.float64],
    own_d: NDArray[np.float64],
    held: Held,
    x: NDArray[np.float64],
    basis: NDArray[np.float64],
    low: NDArray[np.float64],
    high: NDArray[np.float64],
    damping: float,
    singular_values: NDArray[np.float64],
) -> LevelQP:
    """The QP of a bounded level, in the free coordinates ``z`` (r,) of ``x + Z z`` and one
    shifted slack ``s = w - max(C_k x - d_k, 0)`` (q,) per own inequality row (none: the plain
    box-bounded level)::

        minimise    ||M z - c||^2 + ||w||^2 + rho ||x + Z z||^2
        subject to  low <= x + Z z <= high                (the box, snapped)
                    C_h (x + Z z)     <= d_h              (rows held from higher levels)
                    C_k (x + Z z) - w <= d_k              (the level's own rows)

    its rows built by :func:`~wbc.solver.level_rows.level_rows`, the same as the compiled
    active-set method's. ``M = A_k Z`` (m, r), ``c = b_k - A_k x`` (m,); ``rho`` a tiny Tikhonov
    term (or ``damping**2``) that makes the QP strictly convex. ``(z, s) = 0`` is feasible, so
    the QP always has a solution.
    """
    free = basis.shape[1]
    own = own_C.shape[0]
    projected_own = own_C @ basis
    size = float(singular_values @ singular_values) + float(np.sum(projected_own**2))
    regularisation = level_regularisation(damping**2, REGULARISATION, size)
    hessian = np.zeros((free + own, free + own))
    hessian[:free, :free] = projected.T @ projected
    hessian[:free, :free] += regularisation * np.eye(free)
    hessian[free:, free:] = np.eye(own)  # ||w||^2 = 1/2 w^T (2 I) w, scaled like ||M z - c||^2
    rows = level_rows(
        basis, x, low, high, held.C, held.d, held.C.shape[0], own_C, own_d, BOUND_SNAP
    )
    gradient = np.zeros(free + own)
    gradient[:free] = -projected.T @ target + regularisation * (basis.T @ x)
    gradient[free:] = rows.excess  # w = s + s0
    return LevelQP(hessian, gradient, rows.G, rows.low, rows.high)
