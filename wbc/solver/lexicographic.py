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
from ._workspace import TickBuffers, Workspace
from .backends import QPBackend, QPOutcome, make_backend
from .kernels import (
    Box,
    DescentOutputs,
    Held,
    band_rank,
    hand_down,
    hold_rows,
    make_tolerances,
    rank_of,
)
from .linalg import full_svd
from .linalg import singular_values as singular_values_of
from .problem import LevelLayout, StackedLevels, box_start
from .reports import Pending, backend_report, handed_on
from .results import STATUS_CODES, LevelStatus, LexicographicResult
from .tick import (
    NO_WARM_START,
    RECORD_COLUMNS,
    WARM_BACKEND_DUALS,
    WARM_NO_DUALS,
    WARM_ZERO_DUALS,
    TickCode,
    solve_tick,
)
from .tolerances import RANK_ATOL, RANK_RTOL

#: The gate argument of :func:`~wbc.solver.tick.solve_tick` when no gate steps: its state is
#: never read (``on`` is False).
_NO_GATE_STATE = np.zeros((5, 0))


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
        self._tolerances = make_tolerances(self.damping, active_set)  # bands: per call
        self._bands: dict[int, NDArray[np.float64]] = {}
        self._closed_form = bool(getattr(self.backend, "accepts_closed_form", False))
        self._backend_duals: dict[int, NDArray[np.float64]] = {}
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
        place of the solver's ``singularity_band``.

        A level whose QP fails stops the descent: ``x`` is then the higher levels' solution and
        the failed level reports :attr:`~LevelStatus.FAILED`, the later ones
        :attr:`~LevelStatus.NOT_ATTEMPTED`.
        """
        bands = self._level_bands(len(problem.layout), singularity_bands)
        return self._solve(problem, box, bands, (_NO_GATE_STATE, 0.0, 0.0, False))

    def solve_gated(
        self,
        problem: StackedLevels,
        box: Box,
        state: NDArray[np.float64],
        bands: NDArray[np.float64],
        band: float,
        dt: float,
    ) -> LexicographicResult:
        """:meth:`solve_stacked` with every level's band set by a band gate in the same
        compiled call (:func:`wbc.gates.gate_step`): ``state`` (5, p) the gate's state and
        ``bands`` (p,) where its bands go, ``band`` its widest band, ``dt`` (s) the step; the
        state records the residuals when every level is done (:class:`~wbc.gates.BandGate`)."""
        return self._solve(problem, box, bands, (state, band, dt, True))

    def _solve(
        self,
        problem: StackedLevels,
        box: Box,
        bands: NDArray[np.float64],
        gate: tuple[NDArray[np.float64], float, float, bool],
    ) -> LexicographicResult:
        """The tick in one compiled call (:func:`~wbc.solver.tick.solve_tick`), resumed after
        each level the backend solves (:meth:`_resume`)."""
        n = problem.n
        low, high = box
        if not (
            type(low) is np.ndarray and low.dtype == np.float64 and low.shape == (n,)
            and type(high) is np.ndarray and high.dtype == np.float64 and high.shape == (n,)
        ):  # fmt: skip
            low, high = box_start(box, n)[0]  # raises for a shape other than (n,)
        layout = problem.layout
        levels = len(layout.row_counts)
        buffers = self._workspace.buffers(levels, n, layout.inequality_rows)
        # The compiled call's arguments as plain tuples of the fields of kernels.Stack, Box,
        # Tolerances (see solve_tick).
        stack = (
            problem.A, problem.b, layout.row_starts, problem.C, problem.d,
            layout.inequality_starts,
        )  # fmt: skip
        tolerances = (*self._tolerances[:-1], bands)
        record = np.empty((levels, RECORD_COLUMNS))
        command = np.empty(n)
        memory = (record, command, *buffers.memory_tail)
        start = time.perf_counter()
        code, slot, held_count, identity, n_bounded = solve_tick(
            stack, (low, high), tolerances, buffers.kernel_held, buffers.kernel_outputs, gate,
            memory,
            0, command, buffers.identity, True, 0, self._closed_form,
        )  # fmt: skip
        elapsed = time.perf_counter() - start
        if code == TickCode.EMPTY_BOX:
            box_start(Box(low, high), n)  # raises the box's error
        share = elapsed / max(slot, 1)
        if code != TickCode.NEEDS_LEVEL:
            return LexicographicResult.recorded(
                command, record, True, ((0, levels, share),), finite=code == TickCode.FINISHED
            )
        return self._resume(
            problem, Box(low, high), buffers, stack, tolerances, gate, memory, slot, held_count,
            identity, n_bounded, [(0, slot, share)],
        )  # fmt: skip

    def _resume(
        self,
        problem: StackedLevels,
        box: Box,
        buffers: TickBuffers,
        stack: tuple[NDArray[np.float64] | NDArray[np.int64], ...],
        tolerances: tuple[object, ...],
        gate: tuple[NDArray[np.float64], float, float, bool],
        memory: tuple[NDArray[np.float64], ...],
        slot: int,
        held_count: int,
        identity: bool,
        n_bounded: int,
        shares: list[tuple[int, int, float]],
    ) -> LexicographicResult:
        """The levels from ``slot`` on, where the compiled call handed the tick back: each
        level the descent could not solve by the backend (or by least squares when nothing
        bounds it), the call resumed after it; when a level fails, the later ones are not
        attempted."""
        record, command = memory[0], memory[1]
        n = problem.n
        layout = problem.layout
        levels = len(layout.row_counts)
        bands = tolerances[-1]
        assert isinstance(bands, np.ndarray)
        outputs = buffers.outputs
        held = buffers.held
        kernel_box = (box.lower, box.upper)
        x = command.copy()
        basis = _basis_before(buffers, record, slot, identity)
        compiled = self._closed_form and (n_bounded > 0 or layout.inequality_rows > 0)
        details: dict[int, str] = {}
        own_times: dict[int, float] = {}
        solved = True
        while slot < levels:
            note = ""  # why the compiled active-set method handed this level on, if it did
            if compiled:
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
                _write(record, slot, Pending(status, "", 0, 0.0, free, 0))
                held_count = hold_rows(held, held_count, own_C, own_d, x)
                slot += 1
                continue
            level_held = Held(held.C[:held_count], held.d[:held_count])
            outcome, x, basis, rank = self._solve_level(
                slot, A, b, own_C, own_d, level_held, x, basis, box, n_bounded, own_rows,
                outputs if slot + 1 < levels else None, float(bands[slot]), buffers,
            )  # fmt: skip
            constrained = n_bounded > 0 or held_count > 0 or own_C.shape[0] > 0
            report = backend_report(outcome, constrained, free, rank, note)
            _write(record, slot, report)
            details[slot] = report.detail
            own_times[slot] = report.solve_time
            slot += 1
            if not outcome.solved:
                solved = False
                for later in range(slot, levels):
                    free_later = n if basis is None else basis.shape[1]
                    not_attempted = Pending(LevelStatus.NOT_ATTEMPTED, "", 0, 0.0, free_later, 0)
                    _write(record, later, not_attempted)
                break
            held_count = hold_rows(held, held_count, own_C, own_d, x)
            if compiled and slot < levels:
                start = time.perf_counter()
                code, reached, held_count, identity, _ = solve_tick(
                    stack, kernel_box, tolerances, buffers.kernel_held, buffers.kernel_outputs,
                    gate, memory, slot, x,
                    buffers.identity if basis is None else basis, basis is None, held_count,
                    True,
                )  # fmt: skip
                share = (time.perf_counter() - start) / max(reached - slot, 1)
                shares.append((slot, reached, share))
                if code != TickCode.NEEDS_LEVEL:
                    return LexicographicResult.recorded(
                        command, record, True, tuple(shares), details, own_times,
                        finite=code == TickCode.FINISHED,
                    )  # fmt: skip
                slot = reached
                x = command.copy()
                basis = _basis_before(buffers, record, slot, identity)
        # every level done here (or a level failed): the norms, the record and the finite check
        code, _, _, _, _ = solve_tick(
            stack, kernel_box, tolerances, buffers.kernel_held, buffers.kernel_outputs, gate,
            memory, levels, x,
            buffers.identity, True, held_count, True,
        )  # fmt: skip
        return LexicographicResult.recorded(
            command, record, solved, tuple(shares), details, own_times,
            finite=code == TickCode.FINISHED,
        )  # fmt: skip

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
        n_bounded: int,
        own_rows: int,
        outputs: DescentOutputs | None,
        band: float,
        buffers: TickBuffers,
    ) -> tuple[QPOutcome, NDArray[np.float64], NDArray[np.float64] | None, int]:
        """One level by the backend's QP in the free coordinates (and the slacks of the level's
        own inequality rows, see :func:`level_qp`), or by least squares when nothing bounds it.
        ``own_rows``: how many of ``A``'s rows are the level's own (the rest were handed down);
        ``outputs``: where the singularity band's rows for the next level go (None: the last
        level, which keeps its whole rank); ``band``: the level's singularity band;
        ``buffers``: the level's warm start (read, and written when solved).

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
        warm = int(buffers.warm[slot])
        if n_bounded > 0 or own_C.shape[0] or held.C.shape[0]:
            qp = level_qp(
                projected, level_target, own_C, own_d, held, x, full_basis, box.lower, box.upper,
                self.damping,
                singular_values if own_rows == A.shape[0] else np.array([own_scale]),
            )  # fmt: skip
            guess = None
            if warm != NO_WARM_START:
                guess = np.concatenate(
                    [full_basis.T @ (buffers.warm_x[slot] - x), np.zeros(own_C.shape[0])]
                )
            duals = None
            if warm == WARM_ZERO_DUALS:
                duals = self._workspace.zeros(n_bounded)
            elif warm == WARM_BACKEND_DUALS:
                duals = self._backend_duals[slot]
            outcome = guarded_solve(
                self.backend, slot, qp.hessian, qp.gradient, qp.rows, qp.lower, qp.upper,
                guess, duals,
            )  # fmt: skip
        else:
            outcome = solve_unbounded((u, kept, vh), rank, target, self.damping, full_basis.T @ x)
        if not outcome.solved:
            return outcome, x, basis, 0
        z = outcome.z[: full_basis.shape[1]]
        x = np.minimum(np.maximum(x + (z if basis is None else basis @ z), box.lower), box.upper)
        buffers.warm_x[slot] = x
        if outcome.duals is not None:
            self._backend_duals[slot] = outcome.duals
            buffers.warm[slot] = WARM_BACKEND_DUALS
        elif warm == NO_WARM_START:
            buffers.warm[slot] = WARM_NO_DUALS
        if outputs is not None:
            outputs.carried[: pending.shape[0]] = pending
            outputs.carried_count[0] = pending.shape[0]
        return outcome, x, np.ascontiguousarray(rotated[:, rank:]), rank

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
        bands = np.array(override, dtype=np.float64)  # the compiled call's own (writable) copy
        if bands.shape != (levels,) or not all(0.0 <= band < 1.0 for band in bands.tolist()):
            raise InvalidArgumentError(
                f"singularity_bands must be {levels} values in [0, 1) (one per level), got "
                f"{bands!r}"
            )
        return bands


def _basis_before(
    buffers: TickBuffers, record: NDArray[np.float64], level: int, identity: bool
) -> NDArray[np.float64] | None:
    """The null-space basis (n, free) the compiled call left before ``level`` (None: ``I``)."""
    if identity:
        return None
    return np.ascontiguousarray(buffers.basis_out[:, : int(record[level, 2])])


def _write(record: NDArray[np.float64], level: int, report: Pending) -> None:
    """A level Python solved, into the tick's record (its norms come at the end)."""
    record[level, :4] = (
        STATUS_CODES[report.status],
        report.iterations,
        report.free_dimension,
        report.rank,
    )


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
