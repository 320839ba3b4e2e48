"""A stack's collision constraint inside the controller's one compiled call, with a resume.

:func:`collision_tick` is the compiled entry of a stack whose inequality rows are one
:class:`~wbc.constraints.CollisionAvoidance`'s (docs/extending.md, "Collision in the
compiled call"):

1. the first call runs the constraint's moved-pairs test (:func:`~wbc.constraints.front.
   collision_front`). Nothing moved, or the broad phase leaves no candidate: the rows are
   known (none) and the call goes on into the solver's tail (:func:`~wbc.solver.tick.
   solve_tick`): the whole tick is this one call;
2. candidates left: it wrote the geometry placements, and returns
   :attr:`~wbc.solver.tick.TickCode.NEEDS_DISTANCES`. Python asks coal for their distances
   (:meth:`CollisionAvoidance.measure`, into the constraint's table) and calls again: the
   call keeps the pairs (:func:`~wbc.constraints.front.keep_pairs`) and goes on into the
   solver's tail. A tick with pairs near costs two calls.

The rows go into the tick's ``C``, ``d`` and the level's inequality starts; the solver's
memory of each row count (its working sets and rotations, kept per count as for rows
Python counts) is a view of the banks (:meth:`~wbc.solver.buffers.Workspace.banks`).
Compiled code only returns codes; Python raises from them (:mod:`wbc.solver.lexicographic`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..configuration import Configuration
from ..solver import LevelLayout, StackedLevels
from ..solver.tick import TickCode, solve_tick
from . import front
from .collision import CollisionAvoidance
from .front import collision_front, damper_bounds, keep_pairs


@njit(cache=True)
def collision_tick(
    contact: tuple[Any, ...],
    level: int,
    dt: float,
    stack: tuple[Any, ...],
    assembly: tuple[Any, ...],
    box: tuple[Any, ...],
    limits: tuple[Any, ...],
    tolerances: tuple[Any, ...],
    banks: tuple[Any, ...],
    outputs: tuple[Any, ...],
    gate: tuple[Any, ...],
    memory: tuple[Any, ...],
    descent: bool,
) -> tuple[int, int, int, bool, int, int]:
    """The tick of a stack whose level ``level`` holds the collision constraint ``contact``
    (:meth:`CollisionAvoidance.tick_arguments`), for a step of ``dt`` s.

    ``stack``: ``(A, b, row_starts, C (R, n), d (R,), inequality_starts (p + 1,))``, the last
    three written here (``R`` the constraint's ``max_rows``); ``banks``: the solver's banks
    (:class:`~wbc.solver.buffers.TickBanks`), ``outputs`` the descent's shared outputs;
    the other arguments are :func:`~wbc.solver.tick.solve_tick`'s for the tick's first call.
    Returns ``solve_tick``'s five values and the number of rows ``k``, or
    ``(NEEDS_DISTANCES, 0, 0, True, 0, 0)`` when coal must measure the candidates first.
    """
    q, joints, jacobian, support, arguments, table, margins, parents, kept = contact
    pairs, coherence, bounds, geometries, candidates, state, parameters = arguments
    if state[front.STAGE] == front.START:
        if collision_front(
            q, joints, pairs, coherence, bounds, geometries, candidates, state, parameters
        ):  # fmt: skip
            state[front.STAGE] = front.MEASURING
            return TickCode.NEEDS_DISTANCES.value, 0, 0, True, 0, 0
    elif state[front.STAGE] == front.MEASURING:
        keep_pairs(
            table, candidates, margins, coherence[2], (jacobian, support, parents[0], parents[1]),
            kept, state, parameters,
        )  # fmt: skip
    state[front.STAGE] = front.KEPT
    count = state[front.KEPT_COUNT]
    A, b, row_starts, C, d, starts = stack
    rows, values = kept[2], kept[1]
    for r in range(count):
        C[r] = rows[r]
    damper_bounds(values, count, parameters, dt, d)
    levels = row_starts.shape[0] - 1
    for j in range(levels + 1):
        starts[j] = 0 if j <= level else count
    states, rotations, sizes, held_C, held_d, identity = banks
    width = A.shape[1] + count
    descent_outputs = (
        outputs[0], outputs[1], outputs[2], outputs[3], outputs[4], outputs[5],
        states[count][: levels * width].reshape((levels, width)), outputs[7],
        rotations[count], sizes[count], outputs[10], outputs[11],
    )  # fmt: skip
    code, reached, held_count, is_identity, bounded = solve_tick(
        (A, b, row_starts, C[:count], d[:count], starts), assembly, box, limits, tolerances,
        (held_C[:count], held_d[:count]), descent_outputs, gate, memory, 0, memory[1],
        identity, True, 0, descent,
    )  # fmt: skip
    return code, reached, held_count, is_identity, bounded, count


class CollisionRows:
    """A stack's one built-in collision constraint, its rows computed in the controller's
    compiled call (:func:`collision_tick`): the resume protocol's Python side.

    ``constraint`` sits in level ``level`` of levels with ``row_counts`` equality rows and
    ``names``; :attr:`max_rows` bounds the rows it gives.
    """

    def __init__(
        self,
        constraint: CollisionAvoidance,
        level: int,
        row_counts: tuple[int, ...],
        names: tuple[str, ...] | None,
    ) -> None:
        self.constraint = constraint
        self.level = level
        self.max_rows = constraint.max_rows
        self._row_counts = row_counts
        self._names = names
        self._layouts: dict[int, LevelLayout] = {}
        self._tick: tuple[Configuration, float] | None = None
        #: The last tick's levels, with its rows (:meth:`problem`).
        self.last_problem: StackedLevels | None = None

    def prepare(self, config: Configuration, dt: float) -> None:
        """The tick's configuration and step (s), before the solver's call."""
        self._tick = (config, dt)

    def solve(
        self,
        stack: tuple[Any, ...],
        assembly: tuple[Any, ...],
        box: tuple[Any, ...],
        limits: tuple[Any, ...],
        tolerances: tuple[Any, ...],
        banks: tuple[Any, ...],
        outputs: tuple[Any, ...],
        gate: tuple[Any, ...],
        memory: tuple[Any, ...],
        descent: bool,
    ) -> tuple[int, int, int, bool, int, int]:
        """The tick's first compiled call (:func:`collision_tick`), resumed once coal has
        measured the candidates if it asked for them; its six values."""
        assert self._tick is not None, "prepare() comes first"
        config, dt = self._tick
        constraint = self.constraint
        contact = constraint.tick_arguments(config)
        while True:
            result = collision_tick(
                contact, self.level, dt, stack, assembly, box, limits, tolerances, banks,
                outputs, gate, memory, descent,
            )  # fmt: skip
            if result[0] != TickCode.NEEDS_DISTANCES:
                break
            constraint.measure()
        constraint.updated(config)
        return result

    def problem(
        self,
        A: NDArray[np.float64],
        b: NDArray[np.float64],
        C: NDArray[np.float64],
        d: NDArray[np.float64],
        count: int,
    ) -> StackedLevels:
        """The tick's levels: ``A``, ``b`` and the first ``count`` rows of ``C``, ``d``."""
        layout = self._layouts.get(count)
        if layout is None:
            counts = [0] * len(self._row_counts)
            counts[self.level] = count
            layout = self._layouts[count] = LevelLayout(self._row_counts, self._names, counts)
        self.last_problem = StackedLevels.filled(A, b, layout, C[:count], d[:count])
        return self.last_problem


def compiled_collision(
    constraints: tuple[tuple[Any, ...], ...], row_counts: tuple[int, ...], names: tuple[str, ...]
) -> CollisionRows | None:
    """The :class:`CollisionRows` of a stack whose only inequality constraint (``constraints``:
    each level's) is a :class:`CollisionAvoidance` (not a subclass's override of its rows:
    that one is Python's); None otherwise (the rows come from the Python pre-pass)."""
    found = [(level, c) for level, items in enumerate(constraints) for c in items]
    if len(found) != 1:
        return None
    level, constraint = found[0]
    if not isinstance(constraint, CollisionAvoidance) or (
        type(constraint).compute_inequalities is not CollisionAvoidance.compute_inequalities
    ):
        return None
    return CollisionRows(constraint, level, row_counts, names)
