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

import math
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._level_steps import (
    BOUND_SNAP,
    _check_bounds,
    _check_levels,
    _full_svd,
    _guarded_solve,
    _inside,
    _norm,
    _snapped_slacks,
    _solve_unbounded,
)
from ._validation import as_nonnegative
from .qp_backends import QPBackend, QPOutcome, make_backend
from .results import LevelReport, LexicographicResult

__all__ = [
    "BOUND_SNAP",
    "RANK_ATOL",
    "RANK_RTOL",
    "REGULARISATION",
    "LevelReport",
    "LexicographicResult",
    "LexicographicSolver",
    "solve_lexicographic",
]

#: Singular values below ``RANK_RTOL * largest + RANK_ATOL`` count as zero when a level's rows
#: are removed from the remaining freedom.
RANK_RTOL = 1e-10
RANK_ATOL = 1e-12
#: Relative Tikhonov term of every bounded level's QP when ``damping`` is smaller.
REGULARISATION = 1e-9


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
        self._identities: dict[int, NDArray[np.float64]] = {}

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
        return self._solve_checked(checked, low, high)

    def _solve_checked(
        self,
        levels: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]],
        low: NDArray[np.float64],
        high: NDArray[np.float64],
        stacked: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    ) -> LexicographicResult:
        """:meth:`solve` on arguments already checked, for callers that build them well formed.

        Trusted: every ``A`` is a finite float64 ``(m_k, n)`` matrix, ``b`` a finite float64
        ``(m_k,)`` vector, ``low``/``high`` float64 ``(n,)`` without NaN and ``low <= high`` (what
        ``_check_levels``/``_check_bounds`` return). ``stacked``, when given, is every level's
        ``A`` and ``b`` stacked in order (for the residuals in one product).
        """
        n = low.shape[0]
        finite = np.isfinite(low) | np.isfinite(high)
        all_bounded = bool(finite.all())
        bounded_rows = np.arange(n) if all_bounded else np.flatnonzero(finite)
        n_bounded = bounded_rows.size
        box_rows = None if all_bounded else bounded_rows  # None: every row (no indexing)
        x = np.minimum(np.maximum(np.zeros(n), low), high)  # np.clip, without its overhead
        # Orthonormal basis of the remaining freedom; None while it is still the identity
        # (the first level), so that products with it are skipped.
        basis: NDArray[np.float64] | None = None
        damping_squared = self.damping**2
        interior_status = getattr(self.backend, "interior_status", None)
        reports: list[tuple[bool, str, int, float, int, int]] = []
        failed = False
        for slot, (A, b) in enumerate(levels):
            free = n if basis is None else basis.shape[1]
            if failed:
                reports.append((False, "not attempted (a higher level failed)", 0, 0.0, free, 0))
                continue
            if free == 0 or A.shape[0] == 0:
                reports.append(
                    (True, "no free direction" if free == 0 else "empty", 0, 0.0, free, 0)
                )
                continue
            level_start = time.perf_counter()
            if (
                interior_status is not None
                and n_bounded
                and basis is not None
                and A.shape[0] == n
                and (self._identity(n) == A).all()
            ):
                # A = I (a posture level): M = Z has orthonormal columns, so every singular value
                # is 1, the rank is the whole freedom, and the closed-form step below is the
                # general one's with s = 1: z = Z^T (c - rho x) / (1 + rho), c = b - x.
                regularisation = max(damping_squared, REGULARISATION * free)
                target = b - x
                target -= regularisation * x
                identity_step = basis @ ((basis.T @ target) / (1.0 + regularisation))
                if _inside(identity_step, x, low, high, box_rows):
                    x = np.minimum(np.maximum(x + identity_step, low), high)
                    self._last_x[slot] = x
                    self._last_duals[slot] = np.zeros(n_bounded)
                    basis = basis[:, free:]
                    reports.append(
                        (True, interior_status, 0, time.perf_counter() - level_start, free, free)
                    )
                    continue
            projected = A if basis is None else A @ basis
            target = b - A @ x
            # One SVD serves the closed-form step and the null-space update. Singular values
            # below the rank tolerance count as zero when the level's rows leave the freedom.
            u, singular_values, vh = _full_svd(projected)
            values = singular_values.tolist()
            tolerance = RANK_RTOL * (values[0] if values else 0.0) + RANK_ATOL
            rank = sum(value > tolerance for value in values)
            # free directions, along M's singular vectors
            rotated = vh.T if basis is None else basis @ vh.T
            outcome = None
            step: NDArray[np.float64] | None = None
            if n_bounded:
                # A tiny Tikhonov term (damping, or REGULARISATION scaled to the level) makes the
                # QP strictly convex; it only picks the smallest step among a level's optima.
                squares = singular_values * singular_values
                regularisation = max(damping_squared, REGULARISATION * float(squares.sum()))
                if interior_status is not None:
                    # The level's regularised optimum in closed form: with M = U S V^T (full)
                    # and W = Z V (rotated), ||M z - c||^2 + rho ||x + Z z||^2 is minimised by
                    # z = V w, w_i = (s_i (U^T c)_i - rho (W^T x)_i) / (s_i^2 + rho), i.e.
                    # w_i = -(W^T x)_i past M's singular values: the exact solution of the QP's
                    # H z = -g. The step is W w; when it keeps x inside the box it is the QP
                    # optimum (all multipliers zero), and no QP is solved.
                    count = len(values)
                    weights = rotated.T @ x
                    head = singular_values * (u.T[:count] @ target)
                    head -= regularisation * weights[:count]
                    head /= squares + regularisation
                    np.negative(weights, out=weights)
                    weights[:count] = head
                    step = np.asarray(rotated @ weights)
                    if _inside(step, x, low, high, box_rows):
                        outcome = QPOutcome(
                            weights, np.zeros(n_bounded), True, interior_status, 0,
                            time.perf_counter() - level_start,
                        )  # fmt: skip
                if outcome is None:
                    full_basis = self._identity(n) if basis is None else basis
                    slack_low, slack_high = _snapped_slacks(x, low, high, bounded_rows)
                    hessian = projected.T @ projected
                    gradient = -projected.T @ target
                    hessian += regularisation * np.eye(free)
                    gradient += regularisation * (full_basis.T @ x)
                    rows = full_basis[bounded_rows]
                    last_x = self._last_x.get(slot)
                    guess = (
                        None
                        if last_x is None or last_x.shape != x.shape
                        else full_basis.T @ (last_x - x)
                    )
                    outcome = _guarded_solve(
                        self.backend, slot, hessian, gradient, rows, slack_low, slack_high,
                        guess, self._last_duals.get(slot),
                    )  # fmt: skip
                    step = None
            else:
                full_basis = self._identity(n) if basis is None else basis
                # Rank is judged against the level's own scale, not the projected matrix's: a
                # level already satisfied by the higher ones projects to (numerically) zero.
                level_tolerance = RANK_RTOL * float(np.linalg.norm(A, 2)) + RANK_ATOL
                outcome = _solve_unbounded(
                    projected, target, self.damping, full_basis.T @ x, level_tolerance
                )
                step = None
            if not outcome.solved:
                failed = True
                reports.append(
                    (False, outcome.status, outcome.iterations, outcome.solve_time, free, 0)
                )
                continue
            if step is None:
                step = outcome.z if basis is None else basis @ outcome.z
            x = np.minimum(np.maximum(x + step, low), high)  # np.clip, without its overhead
            self._last_x[slot] = x
            if outcome.duals is not None:
                self._last_duals[slot] = outcome.duals
            basis = rotated[:, rank:]
            reports.append(
                (True, outcome.status, outcome.iterations, outcome.solve_time, free, rank)
            )
        if stacked is not None:
            residual = stacked[0] @ x
            residual -= stacked[1]
            residuals = []
            row = 0
            for A, _ in levels:
                part = residual[row : row + A.shape[0]]
                residuals.append(math.sqrt(float(part @ part)))
                row += A.shape[0]
        else:
            residuals = [_norm(A @ x - b) for A, b in levels]
        level_reports = tuple(
            LevelReport(residual_norm, *report)
            for residual_norm, report in zip(residuals, reports, strict=True)
        )
        return LexicographicResult(x, level_reports)

    def _identity(self, n: int) -> NDArray[np.float64]:
        """``np.eye(n)``, cached (read-only)."""
        identity = self._identities.get(n)
        if identity is None:
            identity = np.eye(n)
            identity.setflags(write=False)
            self._identities[n] = identity
        return identity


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
