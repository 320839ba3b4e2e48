"""Compiled helpers of the tasks (numba): small products that numpy's per-call overhead makes
slow (a ``(3, 3) @ (3, nv)`` product costs more to dispatch than to compute).

Each is the plain formula written out; the task's docstring states what it computes.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .rotations import log3, log3_jacobian

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


@njit(cache=True)
def relative_placement(
    placement_1: Vector,
    placement_2: Vector,
    target_rotation: Matrix,
    target_translation: Vector,
) -> Matrix:
    """Frame 1's placement in frame 2 against its target ``(R_d12, p_d12)``, packed in one
    (5, 3) array (one array to return is cheaper than three).

    From the world placements of frames 1 and 2 as rows (12,) of :mod:`wbc.placements`
    (``R[i, j]`` at ``3 j + i``, then ``p``): row 0 is the offset ``p_1 - p_2`` (world, m),
    row 1 the position error ``p_d12 - R_2^T (p_1 - p_2)`` (frame 2's axes, m), rows 2:5 the
    rotation mismatch ``R_d12 R_12^T`` with ``R_12 = R_2^T R_1``.
    """
    out = np.empty((5, 3))
    for i in range(3):
        out[0, i] = placement_1[9 + i] - placement_2[9 + i]
    relative = np.empty((3, 3))  # R_12 = R_2^T R_1
    for i in range(3):
        position = 0.0
        for k in range(3):
            position += placement_2[3 * i + k] * out[0, k]
        out[1, i] = target_translation[i] - position
        for j in range(3):
            value = 0.0
            for k in range(3):
                value += placement_2[3 * i + k] * placement_1[3 * j + k]
            relative[i, j] = value
    for i in range(3):
        for j in range(3):
            value = 0.0
            for k in range(3):
                value += target_rotation[i, k] * relative[j, k]
            out[2 + i, j] = value
    return out


@njit(cache=True)
def relative_jacobian(
    placement_2: Vector,
    relative: Matrix,
    log_jacobian: Matrix,
    jacobian_1: Matrix,
    jacobian_2: Matrix,
) -> Matrix:
    """``[R_2^T (J_v1 - J_v2 + [o]_x J_w2) ; Jlog R_2^T (J_w1 - J_w2)]``, shape ``(6, nv)``.

    ``placement_2`` is frame 2's placement row (12,) (``R_2[i, j]`` at ``3 j + i``),
    ``relative`` the output of :func:`relative_placement` (its row 0 is ``o = p_1 - p_2``,
    world), ``log_jacobian`` ``Jlog3`` of the rotation mismatch (3, 3), ``jacobian_1``/``jacobian_2`` the frames'
    world-aligned Jacobians ``[J_v; J_w]`` (6, nv).
    """
    log_rotated = np.empty((3, 3))  # Jlog R_2^T
    for i in range(3):
        for j in range(3):
            value = 0.0
            for k in range(3):
                value += log_jacobian[i, k] * placement_2[3 * k + j]
            log_rotated[i, j] = value
    o0, o1, o2 = relative[0, 0], relative[0, 1], relative[0, 2]
    nv = jacobian_1.shape[1]
    out = np.empty((6, nv))
    linear = np.empty(3)
    angular = np.empty(3)
    for c in range(nv):
        w0, w1, w2 = jacobian_2[3, c], jacobian_2[4, c], jacobian_2[5, c]
        linear[0] = jacobian_1[0, c] - jacobian_2[0, c] + (o1 * w2 - o2 * w1)
        linear[1] = jacobian_1[1, c] - jacobian_2[1, c] + (o2 * w0 - o0 * w2)
        linear[2] = jacobian_1[2, c] - jacobian_2[2, c] + (o0 * w1 - o1 * w0)
        angular[0] = jacobian_1[3, c] - w0
        angular[1] = jacobian_1[4, c] - w1
        angular[2] = jacobian_1[5, c] - w2
        for i in range(3):
            out[i, c] = (
                placement_2[3 * i] * linear[0]
                + placement_2[3 * i + 1] * linear[1]
                + placement_2[3 * i + 2] * linear[2]
            )
            out[3 + i, c] = (
                log_rotated[i, 0] * angular[0]
                + log_rotated[i, 1] * angular[1]
                + log_rotated[i, 2] * angular[2]
            )
    return out


@njit(cache=True)
def rotation_of_placement(placement: Vector) -> Matrix:
    """The rotation ``R`` (3, 3) of a placement row (12,) (``R[i, j]`` at ``3 j + i``): a copy,
    in compiled code, of what :func:`wbc.placements.rotation_of` views."""
    rotation = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            rotation[i, j] = placement[3 * j + i]
    return rotation


@njit(cache=True)
def combine_rows(matrix: Matrix, rows: Matrix) -> Matrix:
    """``M rows``: ``matrix`` M (k, 3), ``rows`` (3, nv); the result (k, nv)."""
    k = matrix.shape[0]
    nv = rows.shape[1]
    out = np.empty((k, nv))
    for c in range(nv):
        for i in range(k):
            out[i, c] = (
                matrix[i, 0] * rows[0, c] + matrix[i, 1] * rows[1, c] + matrix[i, 2] * rows[2, c]
            )
    return out


@njit(cache=True)
def project_rows(selection: Matrix, rotation: Matrix, rows: Matrix) -> Matrix:
    """``(S R^T) rows``: ``selection`` S (k, 3), ``rotation`` R (3, 3), ``rows`` (3, nv); the
    result (k, nv) (e.g. a frame's world angular Jacobian turned into selected local axes)."""
    return combine_rows(combine_rows(selection, rotation.T), rows)


@njit(cache=True)
def map_rotated(matrix: Matrix, rotation: Matrix, vector: Vector) -> Vector:
    """``M (R^T v)``: ``matrix`` M (k, 3), ``rotation`` R (3, 3), ``vector`` v (3,) in the
    world; the result (k,) (e.g. a world vector's components along selected local axes)."""
    local = np.empty(3)  # R^T v
    for j in range(3):
        local[j] = (
            rotation[0, j] * vector[0] + rotation[1, j] * vector[1] + rotation[2, j] * vector[2]
        )
    k = matrix.shape[0]
    out = np.empty(k)
    for i in range(k):
        out[i] = matrix[i, 0] * local[0] + matrix[i, 1] * local[1] + matrix[i, 2] * local[2]
    return out


@njit(cache=True)
def relative_pose_rows(
    placement_1: Vector,
    placement_2: Vector,
    target_rotation: Matrix,
    target_translation: Vector,
    jacobian_1: Matrix,
    jacobian_2: Matrix,
    gain: float,
) -> tuple[Matrix, Vector]:
    """The relative-pose task's Jacobian (6, nv) and desired velocity ``gain * e`` (6,) in one
    call: :func:`relative_placement`, then ``e = [p_d12 - p_12; log3(M)]`` and
    :func:`relative_jacobian` with ``Jlog3(M)`` (arguments as theirs; ``gain`` in 1/s)."""
    relative = relative_placement(placement_1, placement_2, target_rotation, target_translation)
    rotation_error = log3(relative[2:])
    jacobian = relative_jacobian(
        placement_2, relative, log3_jacobian(rotation_error), jacobian_1, jacobian_2
    )
    desired = np.empty(6)
    for i in range(3):
        desired[i] = gain * relative[1, i]
        desired[3 + i] = gain * rotation_error[i]
    return jacobian, desired


@njit(cache=True)
def normal_rows(
    selection: Matrix,
    error_map: Matrix,
    placement: Vector,
    angular_jacobian: Matrix,
    target_normal: Vector,
    angular_velocity: Vector,
    gain: float,
) -> tuple[Matrix, Vector]:
    """The normal task's Jacobian ``S R^T J_w`` (k, nv) and desired velocity
    ``gain * E R^T n_d + S R^T w_d`` (k,) in one call: ``selection`` S and ``error_map`` E
    (k, 3), the frame's placement row (12,) (``R[i, j]`` at ``3 j + i``), its world angular
    Jacobian (3, nv), the target normal ``n_d`` and its angular velocity ``w_d`` (3,) (world)."""
    rotation = rotation_of_placement(placement)
    jacobian = project_rows(selection, rotation, angular_jacobian)
    error = map_rotated(error_map, rotation, target_normal)
    feedforward = map_rotated(selection, rotation, angular_velocity)
    desired = np.empty(selection.shape[0])
    for i in range(selection.shape[0]):
        desired[i] = gain * error[i] + feedforward[i]
    return jacobian, desired


@njit(cache=True)
def gained_error(target: Vector, current: Vector, feedforward: Vector, gain: float) -> Vector:
    """``feedforward + gain * (target - current)``, each (m,)."""
    out = np.empty(target.shape[0])
    for i in range(target.shape[0]):
        out[i] = feedforward[i] + gain * (target[i] - current[i])
    return out


@njit(cache=True)
def orientation_rows(
    placement: Vector,
    angular_jacobian: Matrix,
    target: Matrix,
    angular_velocity: Vector,
    gain: float,
) -> tuple[Matrix, Vector]:
    """The orientation task's Jacobian ``Jlog3(M) J_w`` (3, nv) and desired velocity
    ``gain * log3(M) + Jlog3(M) M^T w_d`` (3,) with ``M = R_d R^T``, in one call: the frame's
    placement row (12,) (``R[i, j]`` at ``3 j + i``), its world angular Jacobian (3, nv), the
    target rotation ``R_d`` (3, 3) and its angular velocity ``w_d`` (3,) (world)."""
    mismatch = combine_rows(target, rotation_of_placement(placement).T)  # R_d R^T
    error = log3(mismatch)
    log_jacobian = log3_jacobian(error)
    feedforward = map_rotated(log_jacobian, mismatch, angular_velocity)
    desired = np.empty(3)
    for i in range(3):
        desired[i] = gain * error[i] + feedforward[i]
    return combine_rows(log_jacobian, angular_jacobian), desired
