"""Compiled helpers of :class:`~wbc.constraints.CollisionAvoidance` (numba): which pairs may
have come near since they were last measured, the broad phase over them in one call (bounding
spheres and boxes), and the kept pairs' rows in one call.

Placements are rows of 12 numbers (see :mod:`wbc.placements`): the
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
    live: Indices,
    slack: Vector,
) -> Indices:
    """The pairs ``k`` of ``live`` (in its order) that may come within the influence distance.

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

    ``slack`` (P,) receives, for each pair of ``live``, the largest of the three tests'
    ``measure - reach`` (m): a lower bound of the pair's distance less the influence distance
    (negative for a kept pair; ``-inf`` when a measure is not a number).
    """
    kept = np.empty(live.shape[0], np.int64)
    world_a = np.empty(3)
    world_b = np.empty(3)
    found = 0
    for k in live:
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
        spheres = math.sqrt(square) - reach[k, 0]
        to_second = _box_gap(placements, b, centres[b], half_extents[b], world_a) - reach[k, 1]
        to_first = _box_gap(placements, a, centres[a], half_extents[a], world_b) - reach[k, 2]
        largest = max(spheres, max(to_second, to_first))
        finite = math.isfinite(spheres) and math.isfinite(to_second) and math.isfinite(to_first)
        slack[k] = largest if finite else -math.inf
        if spheres < 0.0 and to_second < 0.0 and to_first < 0.0:
            kept[found] = k
            found += 1
    return kept[:found]


@njit(cache=True)
def moved_pairs(
    q: Vector, reference: Matrix, levers: Matrix, slack: Vector, margin: float
) -> Indices:
    """The pairs ``k`` whose distance at ``q`` (nq,) may be within ``margin`` (m) of the
    influence distance, in pair order.

    ``slack[k]`` (P,) bounds pair ``k``'s distance less the influence distance (m) from below
    at the configuration ``reference[k]`` (P, nq); ``levers[k, j]`` (P, nq) bounds how far (m)
    any point of either geometry moves per unit of ``q_j`` (rad or m). Along the straight line
    from ``reference[k]`` to ``q`` the distance shrinks by at most
    ``sum_j levers[k, j] |q_j - reference[k, j]|``: a pair whose slack exceeds that by more
    than ``margin`` is still beyond the influence distance.
    """
    count = slack.shape[0]
    moved = np.empty(count, np.int64)
    found = 0
    for k in range(count):
        shrink = 0.0
        for j in range(q.shape[0]):
            shrink += levers[k, j] * abs(q[j] - reference[k, j])
        if not slack[k] - margin - shrink > 0.0:
            moved[found] = k
            found += 1
    return moved[:found]


@njit(cache=True)
def damper_rows(
    results: Matrix,
    jacobian: Matrix,
    support: NDArray[np.bool_],
    joint_first: Indices,
    joint_second: Indices,
    pairs: Indices,
    normal_from_points: float,
) -> tuple[Matrix, Matrix, NDArray[np.bool_]]:
    """The damper rows ``-n^T (J_b(p_b) - J_a(p_a))`` (k, nv) of the pairs ``pairs`` (k,),
    their unit normals ``n`` (k, 3) from a to b, and which pairs have both (k,): one
    :func:`damper_row` per pair (``results`` (k, 10) its rows; invalid pairs' rows are zero).
    ``joint_first``/``joint_second``: every pair's parent joints."""
    count = pairs.shape[0]
    nv = jacobian.shape[1]
    rows = np.zeros((count, nv))
    normals = np.zeros((count, 3))
    valid = np.zeros(count, np.bool_)
    for r in range(count):
        valid[r] = damper_row(
            results[r], jacobian, support, joint_first[pairs[r]], joint_second[pairs[r]],
            normal_from_points, rows[r], normals[r],
        )  # fmt: skip
        if not valid[r]:
            rows[r] = 0.0
            normals[r] = 0.0
    return rows, normals, valid


@njit(cache=True)
def damper_row(
    result: Vector,
    jacobian: Matrix,
    support: NDArray[np.bool_],
    a: int,
    b: int,
    normal_from_points: float,
    row: Vector,
    normal: Vector,
) -> bool:
    """Write one pair's damper row ``-n^T (J_b(p_b) - J_a(p_a))`` (nv,) into ``row`` and its
    unit normal ``n`` (3,) from a to b into ``normal``; whether the pair has both.

    ``result`` (10,) from coal: the signed distance ``d`` (m), the witness points ``p_a`` and
    ``p_b`` (world, m), coal's normal. The normal is ``(p_b - p_a) / d``, or coal's when
    ``|d| <= normal_from_points`` (m); a pair is valid when its points are finite and its
    normal's norm is within 1e-3 of 1 (else, e.g. a BVH mesh in contact, ``row`` is not
    written). ``jacobian`` (6, nv): the joints' ``WORLD`` Jacobian (linear rows, then angular),
    in which the velocity of a point ``p`` of a joint is ``J_lin q_dot + (J_ang q_dot) x p``,
    so ``n^T J(p) = n^T J_lin + (p x n)^T J_ang`` on the joint's ``support`` (njoints, nv)
    columns; ``a``, ``b``: the pair's parent joints.
    """
    distance = result[0]
    for i in range(1, 7):
        if not math.isfinite(result[i]):
            return False
    square = 0.0
    for i in range(3):
        if abs(distance) > normal_from_points:
            normal[i] = (result[4 + i] - result[1 + i]) / distance
        else:
            normal[i] = result[7 + i]
        square += normal[i] * normal[i]
    norm = math.sqrt(square)
    if not (math.isfinite(norm) and abs(norm - 1.0) <= 1e-3):
        return False
    moments = np.empty((2, 3))
    for i in range(3):
        normal[i] /= norm
    for side in range(2):
        p = result[1 + 3 * side : 4 + 3 * side]
        moments[side, 0] = p[1] * normal[2] - p[2] * normal[1]
        moments[side, 1] = p[2] * normal[0] - p[0] * normal[2]
        moments[side, 2] = p[0] * normal[1] - p[1] * normal[0]
    for c in range(jacobian.shape[1]):
        linear = 0.0
        angular_a = 0.0
        angular_b = 0.0
        for i in range(3):
            linear += normal[i] * jacobian[i, c]
            angular_a += moments[0, i] * jacobian[3 + i, c]
            angular_b += moments[1, i] * jacobian[3 + i, c]
        rate_a = linear + angular_a if support[a, c] else 0.0
        rate_b = linear + angular_b if support[b, c] else 0.0
        row[c] = rate_a - rate_b
    return True
