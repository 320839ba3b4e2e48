"""The solver's tail of one control tick in one compiled call (:func:`solve_tick`).

One call runs, on the buffers the solver allocated for the problem's shape
(:mod:`wbc.solver.buffers`):

0. the tasks' rows, when the caller gives the stack's slot table (:mod:`wbc.tasks.slots`):
   written into ``A`` and ``b`` and checked finite with the constraints' rows (else the call
   returns :attr:`TickCode.NOT_FINITE_ROWS` and Python names the task);
1. the box, when the caller gives the limits' table (:mod:`wbc.limits.table`): its rows
   evaluated and intersected into the box's arrays (:func:`~wbc.limits.boxes.limit_boxes`);
   then the start point: the box checked (``lower <= upper``, no NaN) and
   ``clip(0, lower, upper)``;
2. the band gate (:func:`wbc.gates.gate_step`), when the caller gives one: this tick's
   singularity band of every level, written into the bands the descent reads;
3. every level's descent (:func:`~wbc.solver.descent.descend_levels`): closed form or the exact
   active-set method, until a level needs the QP backend;
4. when every level is done: the residual and violation norms, the command's finite check and
   the gate's record of the residuals (the next tick's shortfall).

A level the descent cannot solve is handed back: the call returns :attr:`TickCode.NEEDS_LEVEL`
with the level, Python solves that level with the backend and calls again at the next level
(with ``level == p`` the call only finishes: step 4). Per level the call writes one row of the
tick's ``record`` (:data:`RECORD_COLUMNS`), which the result reads lazily.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any

import numpy as np
from numba import njit

from ..gates import gate_step
from ..limits.boxes import limit_boxes
from ..tasks.slots import assemble_rows
from ..validation import upper_rows_valid
from .descent import descend_levels
from .level_rules import (
    Box,
    DescentOutputs,
    Held,
    Matrix,
    Outcome,
    Stack,
    Tolerances,
    Vector,
    start_point,
)

#: Columns of the tick's per-level record (p, 6): the level's status code (an
#: :class:`~wbc.solver.level_rules.Outcome` of the compiled code, or a code of
#: :data:`~wbc.solver.pending_reports.STATUS_CODES` for a level Python solved), its iterations, free
#: dimension, rank, and at the final solution its residual and its violation.
STATUS, ITERATIONS, FREE, RANK, RESIDUAL, VIOLATION = range(6)
RECORD_COLUMNS = 6

#: ``warm`` (p,) int8 per level: what the level's last solve left for the backend's warm start.
NO_WARM_START, WARM_ZERO_DUALS, WARM_NO_DUALS, WARM_BACKEND_DUALS = range(4)


class TickCode(IntEnum):
    """What :func:`solve_tick` returns with."""

    #: Every level solved; the command is finite.
    FINISHED = 0
    #: Every level solved but the command is not finite.
    NOT_FINITE = 1
    #: The level returned needs the backend (``kinds`` says why); the state before it written.
    NEEDS_LEVEL = 2
    #: The box is empty or holds NaN: nothing else was done (the gate did not step).
    EMPTY_BOX = 3
    #: A task's or a constraint's row is not finite: nothing else was done.
    NOT_FINITE_ROWS = 4
    #: The collision constraint's candidates need coal's distances first: nothing else was
    #: done (:func:`wbc.constraints.tick.collision_tick`, which Python calls again once they
    #: are in its table).
    NEEDS_DISTANCES = 5


@njit(cache=True)
def solve_tick(
    stack: tuple[Any, ...],
    assembly: tuple[Any, ...],
    box: tuple[Any, ...],
    limits: tuple[Any, ...],
    tolerances: tuple[Any, ...],
    held: tuple[Any, ...],
    out: tuple[Any, ...],
    gate: tuple[Any, ...],
    memory: tuple[Any, ...],
    level: int,
    x: Vector,
    basis: Matrix,
    basis_is_identity: bool,
    held_count: int,
    descent: bool,
) -> tuple[int, int, int, bool, int]:
    """The solver's tail from ``level`` on (module docstring); the tuples are the fields of
    :class:`~wbc.solver.level_rules.Stack`, :class:`~wbc.solver.level_rules.Box`,
    :class:`~wbc.solver.level_rules.Tolerances`, :class:`~wbc.solver.level_rules.Held` and
    :class:`~wbc.solver.level_rules.DescentOutputs` (plain tuples unbox several times faster than
    named ones).

    ``assembly``: ``(on, *arguments)``, the arguments of
    :func:`~wbc.tasks.slots.assemble_rows` but ``A`` and ``b`` (the stack's), evaluated by the
    first call when ``on``.
    ``limits``: ``(table (rows, 2), parameters, q (nq,), velocity (n,), acceleration (n,), dt,
    on)`` of :meth:`~wbc.limits.table.LimitTable.kernel_arguments` (``on`` False: the box is
    given; True: the first call writes it into ``box``).
    ``gate``: ``(state (5, p), band, dt, on)`` of :class:`~wbc.gates.BandGate` (``on`` False:
    no gate; the bands are the tolerances'). ``memory``: ``(record (p, 6), command (n,), start
    (n,), bounded (n,) bool, warm_x (p, n), warm (p,) int8, basis_out (n, n))``: this tick's
    record and command, the start point and bounded rows, the warm starts the backend reads
    (each solved level's ``x`` and what its multipliers were) and the basis before a handed
    back level (its first ``free`` columns). ``level == 0``: the tick's first call (steps 1-2
    run, ``x`` is ignored: the start point; ``basis`` must be ``I``); later: the state after the
    levels Python solved. ``descent`` False: every level goes to Python (a backend without
    closed forms); so does every level of a problem with no bound and no inequality row.

    Returns ``(code, level, held_count, basis_is_identity, bounded_count)``: a
    :class:`TickCode`'s value (an int: numba would rebuild an enum member through Python on
    every return, ~1 us), the level handed back (``p`` when finished) and the state before it
    (``x`` in ``command``, the basis in ``basis_out``).
    """
    b, row_starts = stack[1], stack[2]
    low, high = box[0], box[1]
    record, command, start, bounded, warm_x, warm, basis_out = memory
    outputs = DescentOutputs(*out)
    levels = row_starts.shape[0] - 1
    count = 0
    for i in range(bounded.shape[0]):
        count += bounded[i]
    if level == 0:
        if assembly[0]:
            finite = assemble_rows(
                assembly[1], assembly[2], assembly[3], assembly[4], assembly[5], assembly[6],
                assembly[7], assembly[8], assembly[9], stack[0], b,
            )  # fmt: skip
            if not finite or not upper_rows_valid(stack[3], stack[4]):
                return TickCode.NOT_FINITE_ROWS.value, 0, 0, True, 0
        if limits[6]:
            limit_boxes(limits[0], limits[1], limits[2], limits[3], limits[4], limits[5], low, high)
        ordered, first, rows, count = start_point(low, high)
        if not ordered:
            return TickCode.EMPTY_BOX.value, 0, 0, True, 0
        start[:] = first
        bounded[:] = rows
        x = first
        basis_is_identity = True
        held_count = 0
        outputs.carried_count[0] = 0
        if gate[3]:
            gate_step(b, row_starts, gate[2], gate[0], gate[1], tolerances[11])
        if not (descent and (count > 0 or stack[3].shape[0] > 0)):
            command[:] = x
            return TickCode.NEEDS_LEVEL.value, 0, 0, True, count
    reached, x, basis, basis_is_identity, held_count = descend_levels(
        Stack(*stack), level, x, basis, basis_is_identity, Box(low, high), Held(*held),
        held_count, Tolerances(*tolerances), outputs,
    )  # fmt: skip
    for passed in range(level, reached):
        _record_level(outputs, passed, record, warm_x, warm)
    command[:] = x
    if reached < levels:
        free = basis.shape[1]
        record[reached, FREE] = free
        basis_out[:, :free] = basis
        return TickCode.NEEDS_LEVEL.value, reached, held_count, basis_is_identity, count
    for k in range(levels):
        record[k, RESIDUAL] = outputs.norms[k]
        record[k, VIOLATION] = outputs.violations[k]
    if gate[3]:
        gate[0][3, :] = outputs.norms
    for value in x:
        if not np.isfinite(value):
            return TickCode.NOT_FINITE.value, levels, held_count, basis_is_identity, count
    return TickCode.FINISHED.value, levels, held_count, basis_is_identity, count


@njit(cache=True)
def _record_level(
    outputs: DescentOutputs, level: int, record: Matrix, warm_x: Matrix, warm: Any
) -> None:
    """Copy a level the descent passed into the tick's record, and keep its ``x`` as the
    backend's warm start when it solved the level."""
    kind = outputs.kinds[level]
    record[level, STATUS] = kind
    record[level, FREE] = outputs.frees[level]
    solved = kind == Outcome.SOLVED_INTERIOR or kind == Outcome.SOLVED_ACTIVE_SET
    record[level, ITERATIONS] = outputs.iterations[level] if solved else 0
    record[level, RANK] = outputs.ranks[level] if solved else 0
    if solved:
        warm_x[level] = outputs.xs[level]
        warm[level] = WARM_ZERO_DUALS if kind == Outcome.SOLVED_INTERIOR else WARM_NO_DUALS
