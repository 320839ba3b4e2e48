"""A controller's limits as one table: rows of ``(kind, offset)`` into one parameter array,
evaluated and intersected in priority order by one compiled kernel
(:func:`~wbc.limits.boxes.limit_boxes`).

* The built-in limits (:class:`TabulatedLimit`: :class:`~wbc.limits.VelocityLimit`,
  :class:`~wbc.limits.PositionLimit`, :class:`~wbc.limits.MotionLimit`) give their rows once,
  when the table is built; their own ``bounds`` evaluate a table of their rows alone, so the
  controller's box and a limit's box are the same computation.
* A user's limit (any :class:`~wbc.limits.Limit`, or a subclass of a built-in one that
  overrides ``bounds``) is a box row; the table's pre-pass (:meth:`LimitTable.prepare`) calls
  its ``bounds`` and writes the box into the row's block every tick. So do the rows a built-in
  limit computes in Python (a position limit's free-flyer, planar and translation joints,
  :meth:`TabulatedLimit.fill`).

The controller runs the pre-pass and hands :meth:`LimitTable.kernel_arguments` to the solver's
compiled tick, which evaluates the table before its start point (:mod:`wbc.solver.tick`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from .boxes import BLOCK_WIDTHS, LimitKind, limit_boxes
from .limit import Box, CommandHistory, Limit


class TableRow(NamedTuple):
    """One row a built-in limit puts in the table: its ``kind``, its block's values (shape
    ``(BLOCK_WIDTHS[kind] * n,)``, :mod:`~wbc.limits.boxes`) and whether the limit's
    :meth:`~TabulatedLimit.fill` writes the block every tick (``filled``)."""

    kind: LimitKind
    parameters: NDArray[np.float64]
    filled: bool = False


class TabulatedLimit:
    """Base of the built-in limits: rows of the limits' table instead of Python per tick.

    A subclass gives ``name``, :meth:`table_rows` and, when some of its rows are computed in
    Python, :meth:`fill`. Its :meth:`bounds` (the :class:`~wbc.limits.Limit` protocol) evaluates
    a table of its own rows; a subclass that overrides ``bounds`` is a Python limit to the table.
    """

    name: str

    def table_rows(self) -> tuple[TableRow, ...]:
        """The limit's rows, in the order they are intersected."""
        raise NotImplementedError

    def fill(
        self,
        config: Configuration,
        dt: float,
        history: CommandHistory,
        blocks: Sequence[NDArray[np.float64]],
    ) -> None:
        """Write this tick's values of the ``filled`` rows into ``blocks`` (views of the table's
        parameters, one per row of :meth:`table_rows`). Nothing by default."""

    def bounds(self, config: Configuration, dt: float, history: CommandHistory) -> Box:
        """The limit's box (nv,) for a step of ``dt`` s from ``config`` after ``history``."""
        table = self.__dict__.get("_own_table")
        if table is None:
            nv = history.velocity.shape[0]
            table = self.__dict__["_own_table"] = LimitTable((self,), nv, own_rows=True)
        return table.bounds(config, dt, history)


def is_tabulated(limit: Limit) -> bool:
    """Whether the table evaluates ``limit``'s rows (a built-in limit whose ``bounds`` is the
    table's) rather than calling its ``bounds`` in the pre-pass."""
    return isinstance(limit, TabulatedLimit) and type(limit).bounds is TabulatedLimit.bounds


class LimitTable:
    """The limits of a controller, in priority order, as one table (module docstring).

    Parameters
    ----------
    limits:
        The limits, most important first.
    nv:
        Velocity coordinates of the model (the size of every box).
    own_rows:
        Evaluate every :class:`TabulatedLimit` by its rows, even one whose subclass overrides
        ``bounds`` (what :meth:`TabulatedLimit.bounds` needs, so that an override may call it).

    Attributes
    ----------
    has_pre_pass:
        Whether some rows are Python's (a user's limit, a position limit's translations).
    table:
        ``(rows, 2)`` int64: each row's :class:`~wbc.limits.boxes.LimitKind` and its block's
        offset in ``parameters``.
    parameters:
        Every row's block, one after the other (float64).
    """

    @checked_arguments
    def __init__(self, limits: Sequence[Limit], nv: int, own_rows: bool = False) -> None:
        self.nv = nv
        kinds: list[int] = []
        blocks: list[NDArray[np.float64]] = []
        python: list[tuple[Limit, int]] = []  # a user's limit and its row
        filled: list[tuple[TabulatedLimit, int, int]] = []  # a built-in, its first row, rows
        for limit in limits:
            if isinstance(limit, TabulatedLimit) and (own_rows or is_tabulated(limit)):
                rows = limit.table_rows()
                if any(row.filled for row in rows):
                    filled.append((limit, len(blocks), len(rows)))
            else:
                python.append((limit, len(blocks)))
                rows = (TableRow(LimitKind.BOX, np.full(2 * nv, np.nan), filled=True),)
            for row in rows:
                if row.parameters.shape != (BLOCK_WIDTHS[row.kind] * nv,):
                    size = row.parameters.shape[0] // BLOCK_WIDTHS[row.kind]
                    raise InvalidArgumentError(
                        f"limit {limit.name!r} has {size} velocity coordinates, the controller's "
                        f"model {nv}: build it on the controller's model"
                    )
                kinds.append(int(row.kind))
                blocks.append(row.parameters)
        offsets = np.cumsum([0] + [block.shape[0] for block in blocks])[:-1]
        self.table = np.column_stack([kinds, offsets]).astype(np.int64).reshape(len(kinds), 2)
        self.parameters = np.concatenate(blocks) if blocks else np.zeros(0)
        views = [
            self.parameters[offset : offset + block.shape[0]]
            for offset, block in zip(offsets.tolist(), blocks, strict=True)
        ]
        #: A user's limits: the limit and its row's lower and upper half.
        self._python = [(limit, views[row][:nv], views[row][nv:]) for limit, row in python]
        #: Built-in limits with rows computed in Python: the limit and its rows' blocks.
        self._filled = [(limit, views[row : row + count]) for limit, row, count in filled]
        #: Whether :meth:`prepare` has anything to write (else a tick may skip it).
        self.has_pre_pass = bool(self._python or self._filled)

    def prepare(self, config: Configuration, dt: float, history: CommandHistory) -> None:
        """The pre-pass: every user limit's box, and the built-in limits' Python rows, written
        into their blocks for this tick."""
        nv = self.nv
        for limit, lower, upper in self._python:
            box = limit.bounds(config, dt, history)
            if box.lower.shape != (nv,) or box.upper.shape != (nv,):
                raise InvalidArgumentError(
                    f"a limit's box must have shape ({nv},), got {box.lower.shape} and "
                    f"{box.upper.shape} from limit {limit.name!r}"
                )
            lower[:] = box.lower
            upper[:] = box.upper
        for tabulated, blocks in self._filled:
            tabulated.fill(config, dt, history, blocks)

    def kernel_arguments(
        self, config: Configuration, dt: float, history: CommandHistory
    ) -> tuple[Any, ...]:
        """The table's arguments of the solver's compiled tick (:func:`~wbc.solver.tick.solve_tick`'s
        ``limits``): the table, the parameters, ``q``, the last command and its rate, ``dt`` and
        True (evaluate). Call :meth:`prepare` first."""
        return (
            self.table, self.parameters, config.q, history.velocity, history.acceleration, dt,
            True,
        )  # fmt: skip

    def bounds(self, config: Configuration, dt: float, history: CommandHistory) -> Box:
        """The pre-pass and the table's box (nv,) for a step of ``dt`` s (new arrays)."""
        self.prepare(config, dt, history)
        lower = np.empty(self.nv)
        upper = np.empty(self.nv)
        limit_boxes(
            self.table, self.parameters, config.q, history.velocity, history.acceleration, dt,
            lower, upper,
        )  # fmt: skip
        return Box(lower, upper)


def intersect(boxes: list[Box], nv: int) -> Box:
    """The intersection of the boxes in priority order, never empty when the first is not (the
    table's kernel on box rows).

    Each box is projected into the intersection of the boxes before it: where two limits
    disagree (no common velocity for a joint), the earlier limit wins and the later one is met
    as closely as the earlier allows. Without boxes, the unbounded box of size ``nv``.
    """
    for box in boxes:
        if box.lower.shape != (nv,) or box.upper.shape != (nv,):
            raise InvalidArgumentError(
                f"a limit's box must have shape ({nv},), got {box.lower.shape} and "
                f"{box.upper.shape}"
            )
    table = np.array(
        [(int(LimitKind.BOX), 2 * nv * k) for k in range(len(boxes))], dtype=np.int64
    ).reshape(len(boxes), 2)
    parameters = np.concatenate(
        [np.concatenate([box.lower, box.upper]).astype(np.float64) for box in boxes]
        or [np.zeros(0)]
    )
    lower = np.empty(nv)
    upper = np.empty(nv)
    no_state = np.zeros(nv)
    no_q = np.zeros(0)
    no_q.setflags(write=False)  # as a configuration's q: one compiled signature
    limit_boxes(table, parameters, no_q, no_state, no_state, 1.0, lower, upper)
    return Box(lower, upper)
