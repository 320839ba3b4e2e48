"""Strict-priority (lexicographic) least squares as a sequence of small QPs.

Problem
-------
Given levels ``(A_1, b_1), ..., (A_p, b_p)`` (level 1 is the most important) and bounds
``lower <= x <= upper``, level ``k`` solves::

    x_k* = argmin_x ||A_k x - b_k||^2 + damping^2 ||x||^2
           subject to A_i x = A_i x_i*   for every higher level i < k
                      lower <= x <= upper

Formulation
-----------
Writing the equality constraints literally makes the later QPs degenerate: when a higher level's
optimum sits on a bound, or when levels repeat rows, the feasible set is a thin (or single-point)
set known only to the solver's tolerance, and ProxQP can answer PRIMAL_INFEASIBLE. We use the
equivalent *null-space* form instead. After level ``k-1`` we keep its solution ``x_prev`` (exactly
inside the bounds) and an orthonormal basis ``Z`` of the null space of the stacked higher-level
matrices (from an SVD, so repeated or dependent rows cost nothing). Level ``k`` then searches
``x = x_prev + Z z``::

    minimise    ||A_k Z z - (b_k - A_k x_prev)||^2 + damping^2 ||x_prev + Z z||^2
    subject to  lower - x_prev <= Z z <= upper - x_prev

which has no equality constraint at all, and ``z = 0`` is always feasible: it can never be
infeasible. The set ``{x_prev + Z z}`` is exactly ``{x : A_i x = A_i x_i*, i < k}``, so the
optimum is the same; the bounds keep every level's solution inside the box.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import as_finite_matrix, as_finite_vector, as_nonnegative
from .exceptions import InvalidArgumentError
from .qp_backends import QPBackend, QPOutcome, make_backend

#: Singular values below ``RANK_RTOL * largest + RANK_ATOL`` count as zero when a level's rows
#: are removed from the remaining freedom.
RANK_RTOL = 1e-10
RANK_ATOL = 1e-12
#: Relative Tikhonov term of every bounded level's QP when ``damping`` is smaller.
REGULARISATION = 1e-9


@dataclass(frozen=True)
class LevelReport:
    """Diagnostics of one level of a lexicographic solve.

    ``residual`` is ``||A x - b||`` at the *final* solution (task units); ``free_dimension`` the
    number of free directions the level could use; ``rank`` how many it then fixed.
    """

    residual: float
    solved: bool
    status: str
    iterations: int
    solve_time: float
    free_dimension: int
    rank: int


@dataclass(frozen=True)
class LexicographicResult:
    """Result of :func:`solve_lexicographic`.

    Attributes
    ----------
    x:
        The solution, shape ``(n,)``: the last successfully solved level's optimum.
    levels:
        One :class:`LevelReport` per level, in priority order.
    """

    x: NDArray[np.float64]
    levels: tuple[LevelReport, ...]

    @property
    def residuals(self) -> NDArray[np.float64]:
        """``||A_k x - b_k||`` for every level, shape ``(p,)``."""
        return np.array([level.residual for level in self.levels])

    @property
    def solved(self) -> bool:
        """True when every level was solved."""
        return all(level.solved for level in self.levels)

    @property
    def status(self) -> str:
        """``"solved"``, or ``"failed at level k: <solver status>"`` (k counted from 0)."""
        for index, level in enumerate(self.levels):
            if not level.solved:
                return f"failed at level {index}: {level.status}"
        return "solved"

    @property
    def statuses(self) -> tuple[str, ...]:
        """The solver status of every level."""
        return tuple(level.status for level in self.levels)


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
    return QPOutcome(z, None, solved, status, 0, time.perf_counter() - start)


class LexicographicSolver:
    """Reusable lexicographic solver: keeps one QP per level and warm-starts it between calls.

    Parameters
    ----------
    backend:
        ``"proxqp"`` (default, dense ProxQP objects reused between calls) or a ``qpsolvers``
        solver name, or a :class:`~wbc.qp_backends.QPBackend` instance.
    damping:
        ``damping^2 ||x||^2`` is added to every level's objective (>= 0).
    """

    def __init__(self, backend: str | QPBackend = "proxqp", damping: float = 0.0) -> None:
        self.backend = make_backend(backend) if isinstance(backend, str) else backend
        self.damping = as_nonnegative(damping, "damping")
        self._last_x: dict[int, NDArray[np.float64]] = {}
        self._last_duals: dict[int, NDArray[np.float64]] = {}

    def solve(
        self,
        levels: Sequence[tuple[ArrayLike, ArrayLike]],
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
    ) -> LexicographicResult:
        """Solve the levels in priority order; see the module docstring.

        ``levels`` holds pairs ``(A_k, b_k)`` with ``A_k`` of shape ``(m_k, n)`` and ``b_k`` of
        shape ``(m_k,)``; ``lower``/``upper`` have shape ``(n,)`` (``None`` or infinite entries
        mean unbounded). A level whose QP fails stops the descent: ``x`` is then the higher levels'
        solution and the failed and later levels report ``solved=False``.
        """
        n_hint = None if lower is None else np.asarray(lower).shape[0]
        checked, n = _check_levels(levels, n_hint)
        low, high = _check_bounds(lower, upper, n)
        bounded_rows = np.flatnonzero(np.isfinite(low) | np.isfinite(high))
        x = np.clip(np.zeros(n), low, high)
        basis = np.eye(n)
        reports: list[tuple[bool, str, int, float, int, int]] = []
        failed = False
        for slot, (A, b) in enumerate(checked):
            free = basis.shape[1]
            if failed:
                reports.append((False, "not attempted (a higher level failed)", 0, 0.0, free, 0))
                continue
            if free == 0 or A.shape[0] == 0:
                reports.append(
                    (True, "no free direction" if free == 0 else "empty", 0, 0.0, free, 0)
                )
                continue
            projected = A @ basis
            target = b - A @ x
            # Rank is judged against the level's own scale, not the projected matrix's: a level
            # already satisfied by the higher ones projects to (numerically) zero.
            tolerance = RANK_RTOL * float(np.linalg.norm(A, 2)) + RANK_ATOL
            if bounded_rows.size:
                hessian = projected.T @ projected
                gradient = -projected.T @ target
                # A tiny Tikhonov term (damping, or REGULARISATION scaled to the level) makes the
                # QP strictly convex; it only picks the smallest step among a level's optima.
                regularisation = max(self.damping**2, REGULARISATION * float(np.trace(hessian)))
                hessian += regularisation * np.eye(free)
                gradient += regularisation * (basis.T @ x)
                rows = basis[bounded_rows]
                last_x = self._last_x.get(slot)
                guess = (
                    None if last_x is None or last_x.shape != x.shape else basis.T @ (last_x - x)
                )
                outcome = self.backend.solve(
                    slot, hessian, gradient, rows, low[bounded_rows] - x[bounded_rows],
                    high[bounded_rows] - x[bounded_rows], guess, self._last_duals.get(slot),
                )  # fmt: skip
            else:
                outcome = _solve_unbounded(projected, target, self.damping, basis.T @ x, tolerance)
            if not outcome.solved:
                failed = True
                reports.append(
                    (False, outcome.status, outcome.iterations, outcome.solve_time, free, 0)
                )
                continue
            x = np.clip(x + basis @ outcome.z, low, high)
            self._last_x[slot] = x
            if outcome.duals is not None:
                self._last_duals[slot] = outcome.duals
            _, singular_values, vh = np.linalg.svd(projected, full_matrices=True)
            tolerance = (
                RANK_RTOL * (singular_values[0] if singular_values.size else 0.0) + RANK_ATOL
            )
            rank = int(np.sum(singular_values > tolerance))
            basis = basis @ vh[rank:].T
            reports.append(
                (True, outcome.status, outcome.iterations, outcome.solve_time, free, rank)
            )
        level_reports = tuple(
            LevelReport(float(np.linalg.norm(A @ x - b)), *report)
            for (A, b), report in zip(checked, reports, strict=True)
        )
        return LexicographicResult(x, level_reports)


def solve_lexicographic(
    levels: Sequence[tuple[ArrayLike, ArrayLike]],
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    damping: float = 0.0,
    backend: str = "proxqp",
) -> LexicographicResult:
    """Solve a strict-priority least-squares problem once (no state kept between calls).

    Level ``k`` minimises ``||A_k x - b_k||^2 (+ damping^2 ||x||^2)`` subject to
    ``A_i x = A_i x_i*`` for every higher level ``i`` and ``lower <= x <= upper``.
    For a control loop, keep a :class:`LexicographicSolver` instead to warm-start every tick.

    Returns a :class:`LexicographicResult` with ``.x`` (n,), ``.residuals`` (p,) and ``.status``.
    """
    return LexicographicSolver(backend=backend, damping=damping).solve(levels, lower, upper)
