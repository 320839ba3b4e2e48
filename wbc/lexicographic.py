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

A level whose optimum is interior (no bound active) needs no QP: its closed form in the singular
directions of ``A_k Z`` is the optimum, computed in compiled code (:mod:`wbc._kernels`) for a
run of such levels at once; ProxQP solves only the levels that touch a bound.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._kernels import NO_FREE_DIRECTION, SOLVED, descend, residual_norms, start_point
from ._level_steps import (
    BOUND_SNAP,
    _check_bounds,
    _check_levels,
    _full_svd,
    _guarded_solve,
    _snapped_slacks,
    _solve_unbounded,
)
from ._validation import as_nonnegative
from ._workspace import Layout, Workspace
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
        self._workspace = Workspace()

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
        row_counts: tuple[int, ...] | None = None,
    ) -> LexicographicResult:
        """:meth:`solve` on arguments already checked, for callers that build them well formed.

        Trusted: every ``A`` is a finite float64 ``(m_k, n)`` matrix, ``b`` a finite float64
        ``(m_k,)`` vector, ``low``/``high`` float64 ``(n,)`` without NaN and ``low <= high`` (what
        ``_check_levels``/``_check_bounds`` return). ``stacked``, when given, is every level's
        ``A`` and ``b`` stacked in order, C-contiguous (saves stacking them again); ``row_counts``
        every level's number of rows.

        With bounds and a backend that accepts closed-form optima (``interior_status``), runs of
        levels whose optimum is interior are solved by the compiled :func:`~wbc._kernels.descend`
        (they share its wall time equally in their reports); a level whose closed-form step would
        leave the box goes to the backend's QP here, and the descent resumes after it.
        """
        n = low.shape[0]
        x, finite, n_bounded = start_point(low, high)
        # Orthonormal basis of the remaining freedom; None while it is still the identity
        # (the first level), so that products with it are skipped.
        basis: NDArray[np.float64] | None = None
        interior_status = getattr(self.backend, "interior_status", None)
        if stacked is None:
            stacked = (
                np.ascontiguousarray(np.concatenate([A for A, _ in levels]))
                if levels
                else np.empty((0, n)),
                np.ascontiguousarray(np.concatenate([b for _, b in levels]))
                if levels
                else np.empty(0),
            )
        layout = self._workspace.layout(
            tuple(A.shape[0] for A, _ in levels) if row_counts is None else row_counts
        )
        reports: list[tuple[bool, str, int, float, int, int]] = []
        residuals: list[float] | None = None  # set when the compiled descent finishes the stack
        slot = 0
        while slot < len(levels):
            if interior_status is not None and n_bounded:
                slot, x, basis = self._descend(
                    slot, x, basis, low, high, finite, n_bounded, stacked, layout,
                    interior_status, reports,
                )  # fmt: skip
                if slot == len(levels):
                    residuals = layout.norms.tolist()
                    break
            A, b = levels[slot]
            free = n if basis is None else basis.shape[1]
            if free == 0 or A.shape[0] == 0:
                reports.append(
                    (True, "no free direction" if free == 0 else "empty", 0, 0.0, free, 0)
                )
                slot += 1
                continue
            outcome, x, basis, rank = self._solve_level(slot, A, b, x, basis, low, high, finite)
            reports.append(
                (outcome.solved, outcome.status, outcome.iterations, outcome.solve_time, free, rank)
            )
            slot += 1
            if not outcome.solved:
                for _ in range(slot, len(levels)):
                    free_later = n if basis is None else basis.shape[1]
                    reports.append(
                        (False, "not attempted (a higher level failed)", 0, 0.0, free_later, 0)
                    )
                break
        if residuals is None:
            residuals = residual_norms(stacked[0], stacked[1], layout.row_starts, x).tolist()
        level_reports = tuple(
            LevelReport(residual_norm, *report)
            for residual_norm, report in zip(residuals, reports, strict=True)
        )
        return LexicographicResult(x, level_reports)

    def _solve_level(
        self,
        slot: int,
        A: NDArray[np.float64],
        b: NDArray[np.float64],
        x: NDArray[np.float64],
        basis: NDArray[np.float64] | None,
        low: NDArray[np.float64],
        high: NDArray[np.float64],
        finite: NDArray[np.bool_],
    ) -> tuple[QPOutcome, NDArray[np.float64], NDArray[np.float64] | None, int]:
        """One level by the backend's QP (or by least squares when nothing is bounded).

        Returns ``(outcome, x, basis, rank)``: the level's outcome and, when it was solved,
        the new solution, the null-space basis left for the next levels and the rank fixed
        (unchanged ``x``/``basis`` and rank 0 when it failed).
        """
        n = x.shape[0]
        full_basis = self._workspace.identity(n) if basis is None else basis
        projected = A if basis is None else A @ basis
        target = b - A @ x
        # One SVD gives the rank and the next basis. Singular values below the rank tolerance
        # count as zero when the level's rows leave the freedom.
        _, singular_values, vh = _full_svd(projected)
        values = singular_values.tolist()
        tolerance = RANK_RTOL * (values[0] if values else 0.0) + RANK_ATOL
        rank = sum(value > tolerance for value in values)
        bounded_rows = np.flatnonzero(finite)
        if bounded_rows.size:
            # A tiny Tikhonov term (damping, or REGULARISATION scaled to the level) makes the QP
            # strictly convex; it only picks the smallest step among a level's optima.
            regularisation = max(
                self.damping**2, REGULARISATION * float(singular_values @ singular_values)
            )
            slack_low, slack_high = _snapped_slacks(x, low, high, bounded_rows)
            hessian = projected.T @ projected
            gradient = -projected.T @ target
            hessian += regularisation * np.eye(hessian.shape[0])
            gradient += regularisation * (full_basis.T @ x)
            last_x = self._last_x.get(slot)
            guess = (
                None if last_x is None or last_x.shape != x.shape else full_basis.T @ (last_x - x)
            )
            outcome = _guarded_solve(
                self.backend, slot, hessian, gradient, full_basis[bounded_rows], slack_low,
                slack_high, guess, self._last_duals.get(slot),
            )  # fmt: skip
        else:
            # Rank is judged against the level's own scale, not the projected matrix's: a level
            # already satisfied by the higher ones projects to (numerically) zero.
            level_tolerance = RANK_RTOL * float(np.linalg.norm(A, 2)) + RANK_ATOL
            outcome = _solve_unbounded(
                projected, target, self.damping, full_basis.T @ x, level_tolerance
            )
        if not outcome.solved:
            return outcome, x, basis, 0
        step = outcome.z if basis is None else basis @ outcome.z
        x = np.minimum(np.maximum(x + step, low), high)  # np.clip, without its overhead
        self._last_x[slot] = x
        if outcome.duals is not None:
            self._last_duals[slot] = outcome.duals
        rotated = vh.T if basis is None else basis @ vh.T  # free directions along M's V
        return outcome, x, np.ascontiguousarray(rotated[:, rank:]), rank

    def _descend(
        self,
        slot: int,
        x: NDArray[np.float64],
        basis: NDArray[np.float64] | None,
        low: NDArray[np.float64],
        high: NDArray[np.float64],
        finite: NDArray[np.bool_],
        n_bounded: int,
        stacked: tuple[NDArray[np.float64], NDArray[np.float64]],
        layout: Layout,
        interior_status: str,
        reports: list[tuple[bool, str, int, float, int, int]],
    ) -> tuple[int, NDArray[np.float64], NDArray[np.float64] | None]:
        """Closed-form levels from ``slot`` on (compiled); returns the first level left to solve.

        Appends one report per level passed (they share the call's wall time equally) and keeps
        each solved level's ``x`` (and zero multipliers) for the next tick's warm start.
        """
        n = x.shape[0]
        xs = np.empty((len(layout.ranks), n))
        start = time.perf_counter()
        reached, x, basis_array, identity = descend(
            stacked[0], stacked[1], layout.row_starts, slot, x,
            self._workspace.kernel_identity(n) if basis is None else basis, basis is None,
            low, high, finite, self.damping**2, REGULARISATION, RANK_RTOL, RANK_ATOL, BOUND_SNAP,
            xs, layout.ranks, layout.frees, layout.kinds, layout.norms,
        )  # fmt: skip
        share = (time.perf_counter() - start) / max(reached - slot, 1)
        kinds = layout.kinds.tolist()
        ranks = layout.ranks.tolist()
        frees = layout.frees.tolist()
        zeros = self._workspace.zeros(n_bounded)  # the multipliers of interior optima
        for level in range(slot, reached):
            if kinds[level] == SOLVED:
                reports.append((True, interior_status, 0, share, frees[level], ranks[level]))
                self._last_x[level] = xs[level]
                self._last_duals[level] = zeros
            else:
                status = "no free direction" if kinds[level] == NO_FREE_DIRECTION else "empty"
                reports.append((True, status, 0, 0.0, frees[level], 0))
        return reached, x, None if identity else basis_array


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
