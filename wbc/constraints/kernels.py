"""Compiled helpers of :class:`~wbc.constraints.CollisionAvoidance` (numba): the broad phase
over every pair in one call.

Placements are rows of 12 numbers (see :func:`~wbc.constraints.geometry.placement_rows`): the
rotation ``R`` column-major (``R[i, j]`` at ``3 j + i``), then the translation (m).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Indices = NDArray[np.int64]


@njit(cache=True)
def broad_phase(
    placements: Matrix, centres: Matrix, first: Indices, second: Indices, reach: Vector
) -> Indices:
    """The pairs ``k`` whose bounding-sphere centres (``centres`` (n, 3), m, in each geometry's
    frame, placed by ``placements`` (n, 12)) are closer than ``reach[k]`` (m), in pair order.

    ``first``/``second`` (P,): each pair's geometry indices; ``reach`` (P,): the sum of the two
    radii plus the influence distance (``inf`` for unbounded shapes).
    """
    count = first.shape[0]
    kept = np.empty(count, np.int64)
    found = 0
    for k in range(count):
        a = first[k]
        b = second[k]
        square = 0.0
        for i in range(3):
            world_a = placements[a, 9 + i]
            world_b = placements[b, 9 + i]
            for j in range(3):
                world_a += placements[a, 3 * j + i] * centres[a, j]
                world_b += placements[b, 3 * j + i] * centres[b, j]
            square += (world_a - world_b) ** 2
        if math.sqrt(square) < reach[k]:
            kept[found] = k
            found += 1
    return kept[:found]


@njit(cache=True)
def witness_normals(
    distance: Vector, points: NDArray[np.float64], coal_normal: Matrix, normal_from_points: float
) -> tuple[Matrix, NDArray[np.bool_]]:
    """Each pair's normal before normalisation (k, 3): ``(p_b - p_a) / d``, or coal's normal
    ``coal_normal`` (k, 3) when ``|d| <= normal_from_points`` (m); and whether both witness
    points (``points`` (2, k, 3), m: ``p_a`` then ``p_b``) are finite (k,). ``distance`` (k,) m.
    A pair without finite points gets a zero normal."""
    count = distance.shape[0]
    normals = np.zeros((count, 3))
    valid = np.zeros(count, np.bool_)
    for r in range(count):
        finite = True
        for side in range(2):
            for i in range(3):
                finite = finite and math.isfinite(points[side, r, i])
        if not finite:
            continue
        valid[r] = True
        if abs(distance[r]) > normal_from_points:
            for i in range(3):
                normals[r, i] = (points[1, r, i] - points[0, r, i]) / distance[r]
        else:
            for i in range(3):
                normals[r, i] = coal_normal[r, i]
    return normals, valid


@njit(cache=True)
def unit_normals_and_moments(
    normals: Matrix, norms: Vector, points: NDArray[np.float64]
) -> tuple[Matrix, NDArray[np.float64]]:
    """``n / |n|`` (k, 3) and, per side, the moment ``p x n`` (2, k, 3) of the unit normal at
    each witness point (``points`` (2, k, 3), m), as ``np.cross`` computes it."""
    count = normals.shape[0]
    unit = np.empty((count, 3))
    moments = np.empty((2, count, 3))
    for r in range(count):
        for i in range(3):
            unit[r, i] = normals[r, i] / norms[r]
        for side in range(2):
            p = points[side, r]
            moments[side, r, 0] = p[1] * unit[r, 2] - p[2] * unit[r, 1]
            moments[side, r, 1] = p[2] * unit[r, 0] - p[0] * unit[r, 2]
            moments[side, r, 2] = p[0] * unit[r, 1] - p[1] * unit[r, 0]
    return unit, moments


@njit(cache=True)
def damper_rows(
    linear: Matrix,
    angular: NDArray[np.float64],
    support: NDArray[np.bool_],
    joint_first: Indices,
    joint_second: Indices,
) -> Matrix:
    """``-(n^T J_b(p_b) - n^T J_a(p_a))`` (k, nv) from ``linear`` = ``n^T J_lin`` (k, nv) and
    ``angular`` = ``(p x n)^T J_ang`` (2, k, nv) (first then second side) of the full ``WORLD``
    Jacobian: each side keeps only its joint's ``support`` (njoints, nv) columns."""
    count, nv = linear.shape
    rows = np.empty((count, nv))
    for r in range(count):
        a = joint_first[r]
        b = joint_second[r]
        for c in range(nv):
            rate_a = linear[r, c] + angular[0, r, c] if support[a, c] else 0.0
            rate_b = linear[r, c] + angular[1, r, c] if support[b, c] else 0.0
            rows[r, c] = -(rate_b - rate_a)
    return rows
