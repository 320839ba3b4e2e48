"""Strict-priority (lexicographic) least squares as a sequence of small QPs.

Given levels ``(A_1, b_1), ..., (A_p, b_p)`` (level 1 is the most important), each possibly
with inequality rows ``C_k x <= d_k``, and bounds ``lower <= x <= upper``, level ``k`` solves::

    x_k* = argmin_x ||A_k x - b_k||^2 + ||w_k||^2 + damping^2 ||x||^2
           subject to C_k x <= d_k + w_k
                      A_i x = A_i x_i*,  C_i x <= d_i + w_i*   for every higher level i < k
                      lower <= x <= upper

in its null-space form: after level ``k-1`` the solver keeps ``x_prev`` (inside the bounds) and
an orthonormal basis ``Z`` of the null space of the stacked higher-level matrices (SVD), and
level ``k`` searches ``x = x_prev + Z z`` under ``lower - x_prev <= Z z <= upper - x_prev`` only:
``z = 0`` is always feasible, so no level can be infeasible (the higher levels' inequality rows
are kept at their optimal slack ``w_i*``: ``z = 0`` meets them too). Levels whose optimum is interior are
solved in closed form by compiled code; a level that touches a bound is solved, in the same
compiled call, by an exact active-set method warm-started with last tick's active set
(:mod:`wbc.solver.active_set`); only when its answer fails the KKT check does the level go to
the QP backend.
``docs/hierarchy.md`` explains the formulation and why it is used.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidArgumentError
from ..validation import as_nonnegative
from ._steps import guarded_solve, level_qp, solve_unbounded
from ._workspace import Workspace
from .backends import QPBackend, QPOutcome, make_backend
from .descent import descend
from .kernels import (
    Box,
    DescentOutputs,
    Held,
    Outcome,
    Stack,
    band_rank,
    hand_down,
    hold_rows,
    make_tolerances,
    rank_of,
    residual_norms,
    violation_norms,
)
from .linalg import full_svd
from .linalg import singular_values as singular_values_of
from .problem import LevelLayout, StackedLevels, box_start
from .reports import (
    KIND_STATUS,
    SOLVED_OUTCOMES,
    Pending,
    PendingFields,
    backend_report,
    handed_on,
)
from .results import LevelStatus, LexicographicResult
from .tolerances import RANK_ATOL, RANK_RTOL


class LexicographicSolver:
    """Reusable lexicographic solver: keeps one QP per level and warm-starts it between calls.

    Parameters
    ----------
    backend:
        ``"proxqp"`` (default, dense ProxQP objects reused between calls) or a ``qpsolvers``
        solver name, or a :class:`~wbc.solver.backends.QPBackend` instance.
    damping:
        ``damping^2 ||x||^2`` is added to every level's objective (>= 0).
    active_set:
        Solve bounded levels by the compiled active-set method first (exact, KKT-checked; the
        backend only when its answer fails the check). False: every bounded level goes to the
        backend. Only with a backend that accepts closed forms (ProxQP with its polish).
    singularity_band:
        In ``[0, 1)``; 0 (default): every level exact. Above 0: a level's singular values below
        ``singularity_band`` times its largest leave its rank and join the next level as
        weighted rows, so a near-singular level's null space and command stay continuous and
        settle (docs/hierarchy.md, "Near singular levels"; not exact for such levels).
    """

    def __init__(
        self,
        backend: str | QPBackend = "proxqp",
        damping: float = 0.0,
        active_set: bool = True,
        singularity_band: float = 0.0,
    ) -> None:
        self.backend = make_backend(backend) if isinstance(backend, str) else backend
        self.damping = as_nonnegative(damping, "damping")
        band = as_nonnegative(singularity_band, "singularity_band")
        if band >= 1.0:
            raise InvalidArgumentError(f"singularity_band must be in [0, 1), got {band}")
        self.singularity_band = band
        self._tolerances = make_tolerances(self.damping, active_set)  # bands, damping: per call
        self._bands: dict[int, NDArray[np.float64]] = {}
        self._closed_form = bool(getattr(self.backend, "accepts_closed_form", False))
        self._last_x: dict[int, NDArray[np.float64]] = {}
        self._last_duals: dict[int, NDArray[np.float64]] = {}
        self._workspace = Workspace()
        self._layouts: dict[tuple[tuple[int, ...], tuple[int, ...]], LevelLayout] = {}

    def solve(
        self,
        levels: Sequence[tuple[ArrayLike, ArrayLike]],
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
    ) -> LexicographicResult:
        """Solve the levels ``(A_k (m_k, n), b_k (m_k,))`` in priority order under
        ``lower <= x <= upper`` ((n,) each; ``None`` or infinite entries: unbounded)."""
        n_hint = None if lower is None else np.asarray(lower).shape[0]
        problem = StackedLevels.from_pairs(levels, n_hint, self._layouts)
        return self.solve_stacked(problem, Box.of(lower, upper, problem.n))

    def solve_stacked(
        self,
        problem: StackedLevels,
        box: Box,
        singularity_bands: NDArray[np.float64] | None = None,
    ) -> LexicographicResult:
        """Solve validated levels in ``box`` (:class:`~wbc.solver.kernels.Box`, checked here:
        shape ``(n,)``, no NaN, ``lower <= upper``; else :class:`~wbc.exceptions.InvalidArgumentError`).

        ``singularity_bands`` (p,), each in ``[0, 1)``: this call's band of every level in
        place of the solver's ``singularity_band`` (the controller narrows it on levels that
        still make progress, :class:`~wbc.gates.BandGate`).

        A level whose QP fails stops the descent: ``x`` is then the higher levels' solution and
        the failed level reports :attr:`~LevelStatus.FAILED`, the later ones
        :attr:`~LevelStatus.NOT_ATTEMPTED`.
        """
        n = problem.n
        box, x, bounded, n_bounded = box_start(box, n)
        layout = problem.layout
        bands = self._level_bands(len(layout.row_counts), singularity_bands)
        tolerances = (*self._tolerances[:-1], bands)
        # The compiled descent's arguments as plain tuples of the fields of kernels.Stack and
        # Box (see descend); the named tuples are built only where a kernel needs them.
        stack = (
            problem.A, problem.b, layout.row_starts, problem.C, problem.d,
            layout.inequality_starts,
        )  # fmt: skip
        kernel_box = (box.lower, box.upper)
        held = self._workspace.held(layout.inequality_rows, n)
        held_count = 0
        outputs = self._workspace.outputs(layout.row_counts, n, layout.inequality_rows)
        basis: NDArray[np.float64] | None = None  # None while it is the identity (level 0)
        reports: list[PendingFields] = []
        finished = False  # the compiled descent solved the last level (and wrote the norms)
        compiled = self._closed_form and (n_bounded > 0 or layout.inequality_rows > 0)
        levels = len(layout.row_counts)
        slot = 0
        while slot < levels:
            note = ""  # why the compiled active-set method handed this level on, if it did
            if compiled:
                slot, x, basis, held_count = self._descend(
                    slot, x, basis, stack, kernel_box, held, held_count, outputs, reports,
                    n_bounded, tolerances,
                )  # fmt: skip
                if slot == levels:
                    finished = True
                    break
                note = handed_on(int(outputs.kinds[slot]), int(outputs.iterations[slot]))
            A, b = problem.level(slot)
            own_rows = A.shape[0]
            carried = int(outputs.carried_count[0])  # rows the level above handed down
            if carried:
                A = np.vstack([A, outputs.carried[:carried, :n]])
                b = np.concatenate([b, outputs.carried[:carried, n]])
            outputs.carried_count[0] = 0
            own_C, own_d = problem.inequalities(slot)
            free = n if basis is None else basis.shape[1]
            if free == 0 or (A.shape[0] == 0 and own_C.shape[0] == 0):
                status = LevelStatus.NO_FREE_DIRECTION if free == 0 else LevelStatus.EMPTY
                reports.append(Pending(status, "", 0, 0.0, free, 0))
                held_count = hold_rows(held, held_count, own_C, own_d, x)
                slot += 1
                continue
            level_held = Held(held.C[:held_count], held.d[:held_count])
            outcome, x, basis, rank = self._solve_level(
                slot, A, b, own_C, own_d, level_held, x, basis, box, bounded, own_rows,
                outputs if slot + 1 < levels else None, float(bands[slot]),
            )  # fmt: skip
            constrained = n_bounded > 0 or held_count > 0 or own_C.shape[0] > 0
            reports.append(backend_report(outcome, constrained, free, rank, note))
            slot += 1
            if not outcome.solved:
                for _ in range(slot, levels):
                    free_later = n if basis is None else basis.shape[1]
                    reports.append(Pending(LevelStatus.NOT_ATTEMPTED, "", 0, 0.0, free_later, 0))
                break
            held_count = hold_rows(held, held_count, own_C, own_d, x)
        if finished:
            residuals, violations = outputs.norms.tolist(), outputs.violations.tolist()
        else:
            residuals = residual_norms(Stack(*stack), x).tolist()
            violations = violation_norms(Stack(*stack), x).tolist()
        # A Pending holds a LevelReport's fields after the residual and the violation, in order.
        return LexicographicResult.deferred(x, reports, residuals, violations)

    def _solve_level(
        self,
        slot: int,
        A: NDArray[np.float64],
        b: NDArray[np.float64],
        own_C: NDArray[np.float64],
        own_d: NDArray[np.float64],
        held: Held,
        x: NDArray[np.float64],
        basis: NDArray[np.float64] | None,
        box: Box,
        bounded: NDArray[np.bool_],
        own_rows: int,
        outputs: DescentOutputs | None,
        band: float,
    ) -> tuple[QPOutcome, NDArray[np.float64], NDArray[np.float64] | None, int]:
        """One level by the backend's QP in the free coordinates (and the slacks of the level's
        own inequality rows, see :func:`level_qp`), or by least squares when nothing bounds it.
        ``own_rows``: how many of ``A``'s rows are the level's own (the rest were handed down);
        ``outputs``: where the singularity band's rows for the next level go (None: the last
        level, which keeps its whole rank); ``band``: the level's singularity band.

        Returns ``(outcome, x, basis, rank)``: when solved, the new solution, the null-space
        basis left for the next levels and the rank fixed; else ``x``/``basis`` unchanged and 0.
        """
        n = x.shape[0]
        full_basis = self._workspace.identity(n) if basis is None else basis
        projected = A if basis is None else A @ basis
        target = b - A @ x
        u, singular_values, vh = full_svd(projected)  # the level's one SVD
        rank = rank_of(
            singular_values, _level_scale(A, basis, singular_values), RANK_RTOL, RANK_ATOL
        )
        rotated = vh.T if basis is None else basis @ vh.T  # free directions along M's V
        own_scale = float(np.linalg.norm(projected[:own_rows]))
        strong = band_rank(singular_values, rank, band, own_scale, outputs is None)
        pending = np.empty((rank - strong, n + 1))
        kept = singular_values  # the singular values the level keeps
        level_target = target
        if strong < rank:  # the near-singular directions go to the next level, weighted
            hand_down(
                u, singular_values, np.ascontiguousarray(rotated), target, x, strong, rank,
                band, own_scale, self.damping**2, pending,
            )  # fmt: skip
            projected = singular_values[:strong, None] * vh[:strong]  # the level keeps the rest
            level_target = u[:, :strong].T @ target
            kept = singular_values[:strong]
            rank = strong
        if bounded.any() or own_C.shape[0] or held.C.shape[0]:
            qp = level_qp(
                projected, level_target, own_C, own_d, held, x, full_basis, box.lower, box.upper,
                self.damping,
                singular_values if own_rows == A.shape[0] else np.array([own_scale]),
            )  # fmt: skip
            last_x = self._last_x.get(slot)
            guess = None
            if last_x is not None and last_x.shape == x.shape:
                guess = np.concatenate([full_basis.T @ (last_x - x), np.zeros(own_C.shape[0])])
            outcome = guarded_solve(
                self.backend, slot, qp.hessian, qp.gradient, qp.rows, qp.lower, qp.upper,
                guess, self._last_duals.get(slot),
            )  # fmt: skip
        else:
            outcome = solve_unbounded((u, kept, vh), rank, target, self.damping, full_basis.T @ x)
        if not outcome.solved:
            return outcome, x, basis, 0
        z = outcome.z[: full_basis.shape[1]]
        x = np.minimum(np.maximum(x + (z if basis is None else basis @ z), box.lower), box.upper)
        self._last_x[slot] = x
        if outcome.duals is not None:
            self._last_duals[slot] = outcome.duals
        if outputs is not None:
            outputs.carried[: pending.shape[0]] = pending
            outputs.carried_count[0] = pending.shape[0]
        return outcome, x, np.ascontiguousarray(rotated[:, rank:]), rank

    def _descend(
        self,
        slot: int,
        x: NDArray[np.float64],
        basis: NDArray[np.float64] | None,
        stack: tuple[NDArray[np.float64] | NDArray[np.int64], ...],
        box: tuple[NDArray[np.float64], NDArray[np.float64]],
        held: Held,
        held_count: int,
        outputs: DescentOutputs,
        reports: list[PendingFields],
        n_bounded: int,
        tolerances: tuple[object, ...],
    ) -> tuple[int, NDArray[np.float64], NDArray[np.float64] | None, int]:
        """Closed-form levels from ``slot`` on (compiled); returns the first level left to solve.

        Appends one report per level passed (they share the call's wall time equally; residuals
        are filled in at the end) and keeps each solved level's ``x`` and zero multipliers for
        the next tick's warm start.
        """
        n = x.shape[0]
        start = time.perf_counter()
        identity = basis is None
        start_basis = self._workspace.kernel_identity(n) if basis is None else basis
        reached, x, basis_array, still_identity, held_count = descend(
            stack, slot, x, start_basis, identity, box, tuple(held), held_count,
            tolerances, tuple(outputs),
        )  # fmt: skip
        share = (time.perf_counter() - start) / max(reached - slot, 1)
        kinds = outputs.kinds.tolist()
        ranks = outputs.ranks.tolist()
        frees = outputs.frees.tolist()
        iterations = outputs.iterations.tolist()
        zeros = self._workspace.zeros(n_bounded)
        xs = outputs.xs
        for level in range(slot, reached):
            kind = kinds[level]
            if kind in SOLVED_OUTCOMES:
                reports.append(
                    (KIND_STATUS[kind], "", iterations[level], share, frees[level], ranks[level])
                )  # a Pending's fields (a plain tuple is cheaper to build)
                self._last_x[level] = xs[level]  # the backend's warm start, should it need it
                if kind == Outcome.SOLVED_INTERIOR:
                    self._last_duals[level] = zeros
                else:
                    self._last_duals.pop(level, None)
            else:
                reports.append((KIND_STATUS[kind], "", 0, 0.0, frees[level], 0))
        return reached, x, None if still_identity else basis_array, held_count

    def _level_bands(
        self, levels: int, override: NDArray[np.float64] | None
    ) -> NDArray[np.float64]:
        """Every level's singularity band (p,): ``override`` when given (checked), else the
        solver's ``singularity_band`` for each."""
        if override is None:
            bands = self._bands.get(levels)
            if bands is None:
                bands = self._bands[levels] = np.full(levels, self.singularity_band)
            return bands
        bands = np.asarray(override, dtype=np.float64)
        if bands.shape != (levels,) or not all(0.0 <= band < 1.0 for band in bands.tolist()):
            raise InvalidArgumentError(
                f"singularity_bands must be {levels} values in [0, 1) (one per level), got "
                f"{bands!r}"
            )
        return bands


def _level_scale(
    A: NDArray[np.float64], basis: NDArray[np.float64] | None, singular_values: NDArray[np.float64]
) -> float:
    """The scale a level's rank is judged against outside the descent: its own norm
    ``||A_k||_2`` (not its projection's: a level the higher ones already meet projects to
    round-off), which is the projection's largest singular value while ``Z = I``."""
    if basis is None:
        return float(singular_values[0]) if singular_values.shape[0] else 0.0
    return float(singular_values_of(A)[0]) if A.size else 0.0


def solve_lexicographic(
    levels: Sequence[tuple[ArrayLike, ArrayLike]],
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    damping: float = 0.0,
    backend: str = "proxqp",
    active_set: bool = True,
    singularity_band: float = 0.0,
) -> LexicographicResult:
    """Solve a strict-priority least-squares problem once (no state kept between calls).

    Level ``k`` minimises ``||A_k x - b_k||^2 (+ damping^2 ||x||^2)`` subject to
    ``A_i x = A_i x_i*`` for every higher level ``i`` and ``lower <= x <= upper``.
    For a control loop, keep a :class:`LexicographicSolver` instead to warm-start every tick.
    ``active_set`` and ``singularity_band``: as for :class:`LexicographicSolver`.

    Returns a :class:`~wbc.solver.results.LexicographicResult` with ``.x`` (n,), ``.residuals``
    (p,) and ``.statuses``.
    """
    return LexicographicSolver(backend, damping, active_set, singularity_band).solve(
        levels, lower, upper
    )
