"""The arguments of the solver's compiled tick (:func:`~wbc.solver.tick.solve_tick`) that
stand for a part it does not run (no gate, a given box, given rows), typed as a controller's
so that the entry keeps one compiled signature, and the protocol of inequality rows that a
compiled entry counts itself before the tail (:class:`CompiledRows`)."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from .problem import StackedLevels

#: The gate argument of :func:`~wbc.solver.tick.solve_tick` when no gate steps: its state is
#: never read (``on`` is False).
NO_GATE_STATE = np.zeros((5, 0))


def _no_limits() -> tuple[object, ...]:
    """The ``limits`` argument of :func:`~wbc.solver.tick.solve_tick` when the box is given
    (``on`` False), typed as a controller's (a read-only ``q``: one compiled signature)."""
    q = np.zeros(0)
    q.setflags(write=False)
    return (np.zeros((0, 2), dtype=np.int64), np.zeros(0), q, np.zeros(0), np.zeros(0), 0.0, False)


NO_LIMITS = _no_limits()


def _no_assembly() -> tuple[object, ...]:
    """The ``assembly`` argument of :func:`~wbc.solver.tick.solve_tick` when the stack is given
    (``on`` False), typed as a controller's (the configuration's read-only arrays: one
    compiled signature)."""

    def read_only(array: NDArray[Any]) -> NDArray[Any]:
        array.setflags(write=False)
        return array

    return (
        False, np.zeros((0, 8), dtype=np.int64), np.zeros((0, 2), dtype=np.int64), np.zeros(0),
        read_only(np.zeros((1, 12))), read_only(np.zeros((6, 2), order="F")),
        read_only(np.zeros((1, 0), dtype=np.bool_)), read_only(np.zeros(0)), np.zeros((0, 0)),
        np.zeros(0),
    )  # fmt: skip


NO_ASSEMBLY = _no_assembly()


class CompiledRows(Protocol):
    """Inequality rows that a compiled entry counts and writes before it runs the solver's
    tail (:func:`wbc.constraints.tick.collision_tick`): at most :attr:`max_rows`. ``solve``
    takes :func:`~wbc.solver.tick.solve_tick`'s first-call arguments (``C`` (R, n), ``d``
    (R,) and the inequality starts to write; the banks and shared outputs of
    :meth:`~wbc.solver.buffers.Workspace.banks` for the held rows and the descent's
    memory) and returns its five values and the row count; ``problem`` gives the tick's
    levels with those rows."""

    max_rows: int

    def solve(self, *arguments: Any) -> tuple[int, int, int, bool, int, int]: ...

    def problem(
        self,
        A: NDArray[np.float64],
        b: NDArray[np.float64],
        C: NDArray[np.float64],
        d: NDArray[np.float64],
        count: int,
    ) -> StackedLevels: ...
