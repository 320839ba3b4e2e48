"""Compiled helpers of the limits (numba)."""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Vector = NDArray[np.float64]


@njit(cache=True)
def position_box(
    q: Vector, q_index: NDArray[np.int64], q_min: Vector, q_max: Vector, dt: float
) -> tuple[Vector, Vector]:
    """``(q_min - p) / dt`` and ``(q_max - p) / dt`` (nv,) with ``p[i] = q[q_index[i]]``.

    For an unbounded coordinate (``q_min = -inf``, ``q_max = inf``) any finite ``q`` gives
    ``(-inf, inf)``. Outside the range both bounds have the same sign: back towards it.
    """
    n = q_index.shape[0]
    lower = np.empty(n)
    upper = np.empty(n)
    for i in range(n):
        position = q[q_index[i]]
        lower[i] = (q_min[i] - position) / dt
        upper[i] = (q_max[i] - position) / dt
    return lower, upper


@njit(cache=True)
def intersect_boxes(
    lower: Vector, upper: Vector, new_lower: Vector, new_upper: Vector
) -> tuple[Vector, Vector]:
    """``new`` projected into ``[lower, upper]`` (nv,): never empty when ``lower <= upper``."""
    n = lower.shape[0]
    out_lower = np.empty(n)
    out_upper = np.empty(n)
    for i in range(n):
        out_lower[i] = min(max(new_lower[i], lower[i]), upper[i])
        out_upper[i] = min(max(new_upper[i], lower[i]), upper[i])
    return out_lower, out_upper
