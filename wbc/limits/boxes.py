"""The limits' boxes in one compiled call (numba): a table of rows evaluated and intersected in
priority order.

A controller's limits are one table (:class:`~wbc.limits.table.LimitTable`): rows
``(kind, offset)`` (int64, ``(rows, 2)``), each a :class:`LimitKind` and the offset of its block
in one float64 parameter array. Per velocity coordinate ``i`` of ``n``, a row's block holds
(:data:`BLOCK_WIDTHS` times ``n`` entries, one ``n``-vector after the other):

* :attr:`LimitKind.BOX` ``[lower, upper]``: a box given as numbers, rad/s or m/s (a velocity
  limit's, written once; a user's Python limit's, or the part of a built-in limit Python
  computes, written by the table's pre-pass every tick);
* :attr:`LimitKind.POSITION` ``[index, q_min, q_max]``: ``(q_min - p) / dt <= u <= (q_max - p)
  / dt`` with ``p = q[index]`` (the coordinate of ``q`` the joint's position is, stored as a
  float: exact below 2^53), rad or m;
* :attr:`LimitKind.MOTION` ``[index, q_min, q_max, v_max, a_max, j_max, envelope q_lower,
  envelope q_upper, envelope offset, envelope deceleration]``: the viable box of
  :func:`~wbc.limits.viability.motion_interval` from the joint's position, the last command
  and its rate.

Each row's box is projected into the intersection of the rows before it: where two disagree,
the earlier wins and the later is met as closely as the earlier allows.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .viability import motion_interval

Vector = NDArray[np.float64]


class LimitKind(IntEnum):
    """What a row of the limits' table computes (module docstring). An :class:`~enum.IntEnum`,
    so numba compiles it and the table's int64 column stores it."""

    #: A box given as numbers: ``[lower, upper]``.
    BOX = 0
    #: One step to the position limits: ``[index, q_min, q_max]``.
    POSITION = 1
    #: Position, velocity, acceleration, jerk and envelope with braking (10 vectors).
    MOTION = 2


#: Vectors of ``n`` entries in a row's block, by kind.
BLOCK_WIDTHS = {LimitKind.BOX: 2, LimitKind.POSITION: 3, LimitKind.MOTION: 10}


@njit(cache=True)
def limit_boxes(
    table: NDArray[np.int64], parameters: Vector, q: Vector, velocity: Vector,
    acceleration: Vector, dt: float, lower: Vector, upper: Vector,
) -> None:  # fmt: skip
    """The intersection of the table's rows in priority order into ``lower``, ``upper`` (n,).

    ``q`` (nq,) the configuration, ``velocity`` and ``acceleration`` (n,) the last command and
    its backward difference (:class:`~wbc.limits.CommandHistory`), ``dt`` (s) the step. Never
    empty when the first row's box is not; without rows ``(-inf, inf)``.
    """
    n = lower.shape[0]
    if table.shape[0] == 0:
        lower[:] = -np.inf
        upper[:] = np.inf
        return
    up_side = np.empty(3)
    down_side = np.empty(3)
    for row in range(table.shape[0]):
        kind = table[row, 0]
        block = parameters[table[row, 1] :]
        for i in range(n):
            if kind == LimitKind.BOX:
                low = block[i]
                high = block[n + i]
            elif kind == LimitKind.POSITION:
                position = q[int(block[i])]
                low = (block[n + i] - position) / dt
                high = (block[2 * n + i] - position) / dt
            else:
                up_side[0] = block[7 * n + i]
                down_side[0] = -block[6 * n + i]
                up_side[1] = down_side[1] = block[8 * n + i]
                up_side[2] = down_side[2] = block[9 * n + i]
                low, high = motion_interval(
                    q[int(block[i])], velocity[i], acceleration[i], dt, block[n + i],
                    block[2 * n + i], block[3 * n + i], block[4 * n + i], block[5 * n + i],
                    up_side, down_side,
                )  # fmt: skip
            if row == 0:
                lower[i] = low
                upper[i] = high
            else:
                before_low = lower[i]
                before_high = upper[i]
                lower[i] = min(max(low, before_low), before_high)
                upper[i] = min(max(high, before_low), before_high)
