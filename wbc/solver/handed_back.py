"""The levels the solver's compiled tick hands back (:mod:`wbc.solver.tick`): each one solved
in Python by the QP backend (or by least squares when nothing bounds it), the compiled call
resumed at the next level, and finished (norms, finite check, the gate's record) by one more
call when the last level was Python's or a level failed."""

from __future__ import annotations

import time
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .backend_level import guarded_solve, level_qp, solve_unbounded
from .backends import QPBackend, QPOutcome
from .buffers import TickBuffers, Workspace
from .level_rules import Box, DescentOutputs, Held, band_rank, hand_down, hold_rows, rank_of
from .linalg import full_svd
from .linalg import singular_values as singular_values_of
from .pending_reports import Pending, backend_report, handed_on
from .problem import StackedLevels
from .results import STATUS_CODES, LevelStatus, LexicographicResult
from .tick import (
    NO_WARM_START,
    WARM_BACKEND_DUALS,
    WARM_NO_DUALS,
    WARM_ZERO_DUALS,
    TickCode,
    solve_tick,
)
from .tolerances import RANK_ATOL, RANK_RTOL


class TickCall(NamedTuple):
    """A tick's arguments of :func:`~wbc.solver.tick.solve_tick` that every call of it shares:
    the stack, the box, the limits' table (evaluated by the first call only) and the
    tolerances as plain tuples, the gate, the ``memory`` tuple
    (the tick's record and command first) and the buffers they come from."""

    stack: tuple[Any, ...]
    assembly: tuple[Any, ...]
    box: tuple[NDArray[np.float64], NDArray[np.float64]]
    limits: tuple[Any, ...]
    tolerances: tuple[Any, ...]
    gate: tuple[NDArray[np.float64], float, float, bool]
    memory: tuple[NDArray[Any], ...]
    buffers: TickBuffers


class HandedBack:
    """What the solver keeps to solve the levels handed back: the backend, the damping, the
    workspace (identities, zero multipliers), whether the backend accepts closed forms (then
    the compiled descent runs between the levels handed back) and the backend's last
    multipliers per level (the warm starts; :mod:`wbc.solver.tick` says which kind each level
    has)."""

    def __init__(
        self, backend: QPBackend, damping: float, workspace: Workspace, closed_form: bool
    ) -> None:
        self.backend = backend
        self.damping = damping
        self._closed_form = closed_form  # the compiled descent runs (see LexicographicSolver)
        self._workspace = workspace
        self._duals: dict[int, NDArray[np.float64]] = {}

    def resume(
        self,
        problem: StackedLevels,
        call: TickCall,
        slot: int,
        held_count: int,
        identity: bool,
        n_bounded: int,
        shares: list[tuple[int, int, float]],
    ) -> LexicographicResult:
        """The levels from ``slot`` on, where the compiled call handed the tick back: each
        level the descent could not solve by the backend (or by least squares when nothing
        bounds it), the call resumed after it; when a level fails, the later ones are not
        attempted; ``shares``: the compiled calls' ``(first, last, share)`` so far."""
        stack, assembly, kernel_box, limits, tolerances, gate, memory, buffers = call
        box = Box(*kernel_box)
        record, command = memory[0], memory[1]
        n = problem.n
        layout = problem.layout
        levels = len(layout.row_counts)
        bands = tolerances[-1]
        assert isinstance(bands, np.ndarray)
        outputs = buffers.outputs
        held = buffers.held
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
                    stack, assembly, kernel_box, limits, tolerances, buffers.kernel_held,
                    buffers.kernel_outputs, gate, memory, slot, x,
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
            stack, assembly, kernel_box, limits, tolerances, buffers.kernel_held, buffers.kernel_outputs,
            gate, memory, levels, x,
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
                duals = self._duals[slot]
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
            self._duals[slot] = outcome.duals
            buffers.warm[slot] = WARM_BACKEND_DUALS
        elif warm == NO_WARM_START:
            buffers.warm[slot] = WARM_NO_DUALS
        if outputs is not None:
            outputs.carried[: pending.shape[0]] = pending
            outputs.carried_count[0] = pending.shape[0]
        return outcome, x, np.ascontiguousarray(rotated[:, rank:]), rank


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
