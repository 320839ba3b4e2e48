"""Compiled helpers of :class:`~wbc.constraints.CollisionAvoidance` (numba): the broad phase
over every pair in one call (bounding spheres and boxes).

Placements are rows of 12 numbers (see :func:`~wbc.constraints.geometry.placement_view`): the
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
def _box_gap(placements: Matrix, box: int, centre: Vector, half: Vector, point: Vector) -> float:
    """Distance (m) from the world ``point`` (3,) to the oriented box of geometry ``box``: its
    local box (``centre`` (3,), half extents ``half`` (3,), in its frame) placed by
    ``placements[box]``; 0 inside (or for infinite extents)."""
    square = 0.0
    for j in range(3):
        local = 0.0  # (R^T (point - t))_j - centre_j
        for i in range(3):
            local += placements[box, 3 * j + i] * (point[i] - placements[box, 9 + i])
        excess = abs(local - centre[j]) - half[j]
        if excess > 0.0:
            square += excess * excess
    return math.sqrt(square)


@njit(cache=True)
def broad_phase(
    placements: Matrix,
    centres: Matrix,
    half_extents: Matrix,
    first: Indices,
    second: Indices,
    reach: Matrix,
) -> Indices:
    """The pairs ``k`` that may come within the influence distance, in pair order.

    Each geometry is bounded by a sphere and a box, both centred at ``centres`` (n, 3) (m, in
    its own frame; the box's half extents ``half_extents`` (n, 3) m), placed by ``placements``
    (n, 12). ``first``/``second`` (P,): each pair's
    geometry indices. A pair is kept when its sphere centres are closer than ``reach[k, 0]``
    (the two radii plus the influence distance) and each sphere centre is closer to the other
    geometry's box than ``reach[k, 1]`` (first's centre to second's box) and ``reach[k, 2]``
    (second's centre to first's box): its radius, the box's swept-sphere radius and the
    influence distance. Each test bounds the pair's distance from below, so no pair within
    reach is dropped; the box test drops the pairs with a large flat shape (a table) that the
    sphere test keeps.
    """
    count = first.shape[0]
    kept = np.empty(count, np.int64)
    world_a = np.empty(3)
    world_b = np.empty(3)
    found = 0
    for k in range(count):
        a = first[k]
        b = second[k]
        square = 0.0
        for i in range(3):
            world_a[i] = placements[a, 9 + i]
            world_b[i] = placements[b, 9 + i]
            for j in range(3):
                world_a[i] += placements[a, 3 * j + i] * centres[a, j]
                world_b[i] += placements[b, 3 * j + i] * centres[b, j]
            square += (world_a[i] - world_b[i]) ** 2
        if not math.sqrt(square) < reach[k, 0]:
            continue
        if not _box_gap(placements, b, centres[b], half_extents[b], world_a) < reach[k, 1]:
            continue
        if not _box_gap(placements, a, centres[a], half_extents[a], world_b) < reach[k, 2]:
            continue
        kept[found] = k
        found += 1
    return kept[:found]


@njit(cache=True)
def witness_normals(
    distance: Vector, points: NDArray[np.float64], coal_normal: Matrix, normal_from_points: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Each pair's normal before normalisation: ``(p_b - p_a) / d``, or coal's normal
    ``coal_normal`` (k, 3) when ``|d| <= normal_from_points`` (m); and whether both witness
    points (``points`` (2, k, 3), m: ``p_a`` then ``p_b``) are finite (k,). ``distance`` (k,) m.

    The normals come as two views of one buffer, rows (k, 1, 3) and columns (k, 3, 1), for
    NumPy's ``rows @ columns`` (np.linalg.norm's ``ddot``, to the bit). A pair without finite
    points gets a zero normal.
    """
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
    return normals.reshape((count, 1, 3)), normals.reshape((count, 3, 1)), valid


@njit(cache=True)
def unit_normals_and_moments(
    normals: NDArray[np.float64],
    squares: NDArray[np.float64],
    valid: NDArray[np.bool_],
    points: NDArray[np.float64],
) -> tuple[NDArray[np.float64], bool]:
    """The unit normals ``n / |n|`` and, per side, the moment ``p x n`` of the unit normal at
    each witness point (``points`` (2, k, 3), m), as ``np.cross`` computes it, stacked (3, k,
    1, 3): ``n``, ``p_a x n``, ``p_b x n``. ``|n|^2`` is ``squares`` (k, 1, 1). ``valid`` (k,)
    is updated in place: a pair is kept when its norm is finite and within 1e-3 of 1 (else: no
    normal, e.g. a BVH mesh in contact). Also returns whether every pair is valid."""
    count = normals.shape[0]
    weights = np.zeros((3, count, 1, 3))
    for r in range(count):
        norm = math.sqrt(squares[r, 0, 0])
        if not (valid[r] and math.isfinite(norm) and abs(norm - 1.0) <= 1e-3):
            valid[r] = False
            continue
        n = weights[0, r, 0]
        for i in range(3):
            n[i] = normals[r, 0, i] / norm
        for side in range(2):
            p = points[side, r]
            moment = weights[1 + side, r, 0]
            moment[0] = p[1] * n[2] - p[2] * n[1]
            moment[1] = p[2] * n[0] - p[0] * n[2]
            moment[2] = p[0] * n[1] - p[1] * n[0]
    return weights, bool(valid.all())


@njit(cache=True)
def damper_rows(
    rates: NDArray[np.float64],
    support: NDArray[np.bool_],
    joint_first: Indices,
    joint_second: Indices,
    pairs: Indices,
) -> Matrix:
    """``-(n^T J_b(p_b) - n^T J_a(p_a))`` (k, nv) of the pairs ``pairs`` (k,) from ``rates``
    (3, k, 1, nv): ``n^T J_lin``, ``(p_a x n)^T J_ang``, ``(p_b x n)^T J_ang`` with the full
    ``WORLD`` Jacobian; each side keeps only its joint's ``support`` (njoints, nv) columns.
    ``joint_first``/``joint_second``: every pair's parent joints."""
    count = pairs.shape[0]
    nv = rates.shape[3]
    rows = np.empty((count, nv))
    for r in range(count):
        a = joint_first[pairs[r]]
        b = joint_second[pairs[r]]
        for c in range(nv):
            rate_a = rates[0, r, 0, c] + rates[1, r, 0, c] if support[a, c] else 0.0
            rate_b = rates[0, r, 0, c] + rates[2, r, 0, c] if support[b, c] else 0.0
            rows[r, c] = -(rate_b - rate_a)
    return rows
