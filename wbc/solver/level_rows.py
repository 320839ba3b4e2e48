"""The rows of a bounded level, built once for both of its solvers (compiled).

A bounded level searches ``x + D u`` (``D`` (n, f): orthonormal free directions, ``u`` (f,)) with
one slack per own inequality row. :func:`level_rows` writes its constraints ``low <= G (u, s)
<= high`` in that order: the box's bounded rows (snapped), the higher levels' held rows that the
level can move, then its own rows. The compiled active-set method (:mod:`wbc.solver.descent`,
``D`` the rotated directions ``Z V``, columns then scaled to its least-distance coordinates) and
the QP backend (:func:`wbc.solver.backend_level.level_qp`, ``D = Z``) read the same rows.

Each own row's slack is *shifted*: ``s = w - s0`` with ``s0 = max(C x - d, 0)`` the row's excess
at ``x``, so ``(u, s) = 0`` is feasible and the level's ``||w||^2`` is ``||s + s0||^2``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .level_rules import held_slack, snapped_slack
from .tolerances import MOVABLE_ROW_TOL

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


class LevelRows(NamedTuple):
    """A bounded level's constraints ``low <= G (u, s) <= high``: ``G`` (m, f + q), ``low`` and
    ``high`` (m,), ``places`` (m,) int64 each row's place among the level's states (box row
    ``i``: ``i``; held row ``r``: ``n + r``; own row ``r``: ``n + held_count + r``) and
    ``excess`` (q,) the own rows' ``s0 = max(C x - d, 0)``."""

    G: Matrix
    low: Vector
    high: Vector
    places: NDArray[np.int64]
    excess: Vector


@njit(cache=True)
def level_rows(
    directions: Matrix,
    x: Vector,
    lower: Vector,
    upper: Vector,
    held_C: Matrix,
    held_d: Vector,
    held_count: int,
    own_C: Matrix,
    own_d: Vector,
    snap: float,
) -> LevelRows:
    """The rows of a bounded level at ``x`` (n,) along ``directions`` (n, f) under the box
    ``lower <= x <= upper`` (n,), the held rows ``held_C[:held_count] x <= held_d`` and its own
    rows ``own_C`` (q, n) ``x <= own_d`` (q,) with shifted slacks (module docstring).

    A held row the level cannot move (``|C_h D|`` entrywise below ``MOVABLE_ROW_TOL`` times the
    row's own size) is left out: a zero row with a zero bound is a degenerate constraint.
    """
    n, free = directions.shape
    own = own_C.shape[0]
    bounded = np.flatnonzero(np.isfinite(lower) | np.isfinite(upper))
    along = np.empty((held_count, free))
    moving = np.zeros(held_count, dtype=np.bool_)
    for r in range(held_count):
        along[r] = held_C[r] @ directions
        moving[r] = np.abs(along[r]).max() > MOVABLE_ROW_TOL * max(1.0, np.abs(held_C[r]).max())
    m = bounded.shape[0] + int(moving.sum()) + own
    G = np.zeros((m, free + own))
    low = np.full(m, -np.inf)
    high = np.empty(m)
    index = np.empty(m, dtype=np.int64)
    k = 0
    for i in bounded:
        G[k, :free] = directions[i]
        low[k], high[k] = snapped_slack(lower[i], upper[i], x[i], snap)
        index[k] = i
        k += 1
    for r in range(held_count):
        if moving[r]:
            G[k, :free] = along[r]
            high[k] = held_slack(held_C[r], held_d[r], x, snap)
            index[k] = n + r
            k += 1
    excess = np.empty(own)
    for r in range(own):
        value = own_C[r] @ x
        excess[r] = max(value - own_d[r], 0.0)
        G[k, :free] = own_C[r] @ directions
        G[k, free + r] = -1.0
        high[k] = max(own_d[r] - value, 0.0)
        index[k] = n + held_count + r
        k += 1
    return LevelRows(G, low, high, index, excess)
