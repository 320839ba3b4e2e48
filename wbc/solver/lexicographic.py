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
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidArgumentError
from ..validation import as_nonnegative
from .backends import QPBackend, make_backend
from .buffers import Workspace
from .handed_back import HandedBack, TickCall
from .level_rules import (
    Box,
    make_tolerances,
)
from .problem import LevelLayout, StackedLevels, box_start
from .results import LexicographicResult
from .tick import (
    RECORD_COLUMNS,
    TickCode,
    solve_tick,
)
from .tick_arguments import NO_ASSEMBLY, NO_GATE_STATE, NO_LIMITS, CompiledRows

_FLOAT64 = np.dtype(np.float64)
_FINISHED = TickCode.FINISHED.value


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
        self._tick_tolerances: tuple[Any, ...] = (None, None, ())
        self._bands: dict[int, NDArray[np.float64]] = {}
        self._closed_form = bool(getattr(self.backend, "accepts_closed_form", False))
        self._workspace = Workspace()
        self._handed_back = HandedBack(
            self.backend, self.damping, self._workspace, self._closed_form
        )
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
        limits: tuple[Any, ...] | None = None,
        assembly: tuple[Any, ...] | None = None,
        rows: CompiledRows | None = None,
    ) -> LexicographicResult:
        """Solve validated levels in ``box`` (:class:`~wbc.solver.level_rules.Box`, checked here:
        shape ``(n,)``, no NaN, ``lower <= upper``; else :class:`~wbc.exceptions.InvalidArgumentError`).

        ``singularity_bands`` (p,), each in ``[0, 1)``: this call's band of every level in
        place of the solver's ``singularity_band``.

        ``limits``: a limits' table (:meth:`~wbc.limits.table.LimitTable.kernel_arguments`),
        evaluated in the same compiled call into ``box``'s arrays (float64, shape ``(n,)``,
        written), then checked as a given box is.

        ``assembly``: the stack's slot table (:meth:`~wbc.stack.StackAssembly.kernel_arguments`),
        assembled in the same compiled call into ``problem``'s ``A`` and ``b`` (which
        :meth:`~StackedLevels.filled` made); a non-finite row raises
        :class:`~wbc.exceptions.InvalidArgumentError`.

        ``rows``: inequality rows counted in the compiled call (:class:`CompiledRows`);
        ``problem`` then has none of its own: ``rows.problem`` makes the tick's.

        A level whose QP fails stops the descent: ``x`` is then the higher levels' solution and
        the failed level reports :attr:`~LevelStatus.FAILED`, the later ones
        :attr:`~LevelStatus.NOT_ATTEMPTED`.
        """
        bands = self._level_bands(len(problem.layout), singularity_bands)
        gate = (NO_GATE_STATE, 0.0, 0.0, False)
        return self._solve(
            problem, box, bands, gate, NO_LIMITS if limits is None else limits,
            NO_ASSEMBLY if assembly is None else (True, *assembly), rows,
        )  # fmt: skip

    def solve_gated(
        self,
        problem: StackedLevels,
        box: Box,
        state: NDArray[np.float64],
        bands: NDArray[np.float64],
        band: float,
        dt: float,
        limits: tuple[Any, ...] | None = None,
        assembly: tuple[Any, ...] | None = None,
        rows: CompiledRows | None = None,
    ) -> LexicographicResult:
        """:meth:`solve_stacked` with every level's band set by a band gate in the same
        compiled call (:func:`wbc.gates.gate_step`): ``state`` (5, p) the gate's state and
        ``bands`` (p,) where its bands go, ``band`` its widest band, ``dt`` (s) the step; the
        state records the residuals when every level is done (:class:`~wbc.gates.BandGate`);
        ``limits``, ``assembly`` and ``rows`` as for :meth:`solve_stacked`."""
        gate = (state, band, dt, True)
        return self._solve(
            problem, box, bands, gate, NO_LIMITS if limits is None else limits,
            NO_ASSEMBLY if assembly is None else (True, *assembly), rows,
        )  # fmt: skip

    def _solve(
        self,
        problem: StackedLevels,
        box: Box,
        bands: NDArray[np.float64],
        gate: tuple[NDArray[np.float64], float, float, bool],
        limits: tuple[Any, ...],
        assembly: tuple[Any, ...],
        rows: CompiledRows | None = None,
    ) -> LexicographicResult:
        """The tick in one compiled call (:func:`~wbc.solver.tick.solve_tick`, or ``rows``'
        entry that counts the inequality rows first), resumed after each level the backend
        solves (:class:`~wbc.solver.handed_back.HandedBack`)."""
        n = problem.n
        low, high = box
        # The dtype's identity first: a float64 array's is the one instance (no comparison).
        if not (
            type(low) is np.ndarray and type(high) is np.ndarray
            and low.shape == high.shape == (n,)
            and (low.dtype is _FLOAT64 or low.dtype == _FLOAT64)
            and (high.dtype is _FLOAT64 or high.dtype == _FLOAT64)
        ):  # fmt: skip
            if limits[6]:
                raise InvalidArgumentError(
                    f"with limits, the box must be two float64 arrays of shape ({n},) to write"
                )
            low, high = box_start(box, n)[0]  # raises for a shape other than (n,)
        layout = problem.layout
        levels = len(layout.row_counts)
        # The call's tolerances, kept while the tolerances and the bands are the same objects
        # (a controller's bands are one array from tick to tick, written in place).
        source, given, tolerances = self._tick_tolerances
        if source is not self._tolerances or given is not bands:
            tolerances = (*self._tolerances[:-1], bands)
            self._tick_tolerances = (self._tolerances, bands, tolerances)
        record = np.empty((levels, RECORD_COLUMNS))
        command = np.empty(n)
        if rows is None:
            buffers = self._workspace.buffers(levels, n, layout.inequality_rows)
            # The compiled call's arguments as plain tuples of the fields of level_rules.Stack,
            # Box, Tolerances (see solve_tick).
            stack = (
                problem.A, problem.b, layout.row_starts, problem.C, problem.d,
                layout.inequality_starts,
            )  # fmt: skip
            memory = (record, command, *buffers.memory_tail)
            start = time.perf_counter()
            code, slot, held_count, identity, n_bounded = solve_tick(
                stack, assembly, (low, high), limits, tolerances, buffers.kernel_held,
                buffers.kernel_outputs, gate, memory, 0, command, buffers.identity, True, 0,
                self._closed_form,
            )  # fmt: skip
        else:  # the rows are counted in the compiled call, its memory per count in banks
            banks = self._workspace.banks(levels, n, rows.max_rows)
            C, d = np.empty((rows.max_rows, n)), np.empty(rows.max_rows)
            starts = np.empty(levels + 1, dtype=np.int64)
            memory = (record, command, *self._workspace.buffers(levels, n, 0).memory_tail)
            start = time.perf_counter()
            code, slot, held_count, identity, n_bounded, count = rows.solve(
                (problem.A, problem.b, layout.row_starts, C, d, starts), assembly, (low, high),
                limits, tolerances, banks.kernel, banks.kernel_outputs, gate, memory,
                self._closed_form,
            )  # fmt: skip
            problem = rows.problem(problem.A, problem.b, C, d, count)
            layout = problem.layout
            buffers = self._workspace.buffers(levels, n, count)
            stack = (
                problem.A, problem.b, layout.row_starts, problem.C, problem.d,
                layout.inequality_starts,
            )  # fmt: skip
        elapsed = time.perf_counter() - start
        share = elapsed / max(slot, 1)
        if code == _FINISHED:  # the common case, one test (the call returns the code's int)
            return LexicographicResult.recorded(
                command, record, True, ((0, levels, share),), finite=True
            )
        if code == TickCode.NOT_FINITE_ROWS:
            problem.check_values()  # raises, naming the level and the array
        if code == TickCode.EMPTY_BOX:
            box_start(Box(low, high), n)  # raises the box's error
        if code != TickCode.NEEDS_LEVEL:
            return LexicographicResult.recorded(
                command, record, True, ((0, levels, share),), finite=code == TickCode.FINISHED
            )
        call = TickCall(stack, assembly, (low, high), limits, tolerances, gate, memory, buffers)
        return self._handed_back.resume(
            problem, call, slot, held_count, identity, n_bounded, [(0, slot, share)]
        )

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
