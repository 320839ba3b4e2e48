"""Compiled logarithm of a rotation and its Jacobian (numba), for tasks that compute their rows in
one compiled call.

``log3(R)`` is the rotation vector ``w = theta a`` (rad) with ``R = exp([w]_x)`` and
``0 <= theta <= pi``; ``log3_jacobian(w)`` is ``Jlog3``, the map with
``log3(R exp([d]_x)) = w + Jlog3 d + O(|d|^2)`` (Pinocchio's ``log3`` and ``Jlog3`` compute the
same quantities; the tests compare them).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Below this angle (rad) the Jacobian's coefficient ``1/theta^2 - cot(theta/2)/(2 theta)`` is
#: summed as its series (its two terms cancel); the series' first omitted term is below 1e-18.
SERIES_ANGLE = 1e-2


@njit(cache=True)
def log3(R: Matrix) -> Vector:
    """Rotation vector ``w`` (3,) (rad) of the rotation matrix ``R`` (3, 3), ``|w| <= pi``.

    The angle is ``atan2(sin, cos)`` from the skew and trace parts, accurate at every angle.
    Up to 90 degrees the axis comes from the skew part ``(R - R^T)/2 = sin(theta) [a]_x``;
    beyond, where that part shrinks towards a half turn, from the symmetric part
    ``(R + R^T)/2 - cos(theta) I = (1 - cos(theta)) a a^T``, its sign from the skew part.
    """
    v0 = 0.5 * (R[2, 1] - R[1, 2])
    v1 = 0.5 * (R[0, 2] - R[2, 0])
    v2 = 0.5 * (R[1, 0] - R[0, 1])
    sine = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    cosine = min(1.0, max(-1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    theta = math.atan2(sine, cosine)
    out = np.empty(3)
    if cosine >= 0.0:
        factor = theta / sine if sine > 0.0 else 1.0
        out[0] = factor * v0
        out[1] = factor * v1
        out[2] = factor * v2
        return out
    # the column of the symmetric part with the largest diagonal entry: a_k a, |a_k| >= 1/sqrt(3)
    k = 0
    if R[1, 1] > R[k, k]:
        k = 1
    if R[2, 2] > R[k, k]:
        k = 2
    column = np.empty(3)
    for i in range(3):
        column[i] = 0.5 * (R[i, k] + R[k, i]) - (cosine if i == k else 0.0)
    norm = math.sqrt(column[0] * column[0] + column[1] * column[1] + column[2] * column[2])
    if norm == 0.0:  # not a rotation matrix (e.g. -I): no axis
        out[:] = np.nan
        return out
    # the axis' sign: along the skew part (at exactly a half turn both signs are the same rotation)
    sign = 1.0 if column[0] * v0 + column[1] * v1 + column[2] * v2 >= 0.0 else -1.0
    for i in range(3):
        out[i] = sign * theta * column[i] / norm
    return out


@njit(cache=True)
def log3_jacobian(w: Vector) -> Matrix:
    """``Jlog3`` at the rotation vector ``w`` (3,), shape (3, 3)::

        Jlog3 = I + [w]_x / 2 + (1/theta^2 - cot(theta/2) / (2 theta)) [w]_x^2,  theta = |w|

    (finite for ``theta < 2 pi``; the identity at ``w = 0``).
    """
    squared = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    theta = math.sqrt(squared)
    if theta < SERIES_ANGLE:
        coefficient = 1.0 / 12.0 + squared * (1.0 / 720.0 + squared / 30240.0)
    else:
        half = 0.5 * theta
        coefficient = 1.0 / squared - math.cos(half) / (2.0 * theta * math.sin(half))
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            # [w]_x^2 = w w^T - theta^2 I
            out[i, j] = coefficient * (w[i] * w[j] - (squared if i == j else 0.0))
        out[i, i] += 1.0
    out[0, 1] -= 0.5 * w[2]
    out[0, 2] += 0.5 * w[1]
    out[1, 0] += 0.5 * w[2]
    out[1, 2] -= 0.5 * w[0]
    out[2, 0] -= 0.5 * w[1]
    out[2, 1] += 0.5 * w[0]
    return out
