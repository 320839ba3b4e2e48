"""The built-in tasks' rows, each task's in one compiled function (numba).

Each ``*_terms`` function returns a task's Jacobian and its ``terms`` (3, m): the error (row 0),
the feed-forward (row 1) and the desired velocity ``gain * error + feedforward`` (row 2). The
task's numbers are read from its parameter block (:class:`~wbc.tasks.task.BuiltInTask`) in an
array ``parameters`` from ``offset`` on: the gain, one weight per row, then the fields the
function names, in that order. The task's ``compute_*`` methods call the function on the task's
own block (``offset`` 0); the controller's compiled tick calls it on the blocks gathered into
one array (:mod:`wbc.tasks.slots`). Placements are rows (12,) of :mod:`wbc.placements`
(``R[i, j]`` at ``3 j + i``, then ``p``); frame Jacobians are world-aligned ``[J_v; J_w]``,
computed here from the joints' WORLD Jacobian ``data.J`` (6, nv) and the frame's support
columns (nv,) bool (:func:`~wbc.kinematics.frame_jacobian`): no Pinocchio call.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..kinematics import frame_jacobian
from .rotations import log3, log3_jacobian

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Support = NDArray[np.bool_]


@njit(cache=True)
def rotation_of_placement(placement: Vector) -> Matrix:
    """The rotation ``R`` (3, 3) of a placement row (12,): a copy, in compiled code, of what
    :func:`wbc.placements.rotation_of` views."""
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
def block_vector(parameters: Vector, start: int, size: int) -> Vector:
    """``parameters[start : start + size]`` (a copy)."""
    out = np.empty(size)
    for i in range(size):
        out[i] = parameters[start + i]
    return out


@njit(cache=True)
def block_matrix(parameters: Vector, start: int, rows: int) -> Matrix:
    """The matrix (rows, 3) stored row by row at ``parameters[start:]`` (a copy)."""
    out = np.empty((rows, 3))
    for i in range(rows):
        for j in range(3):
            out[i, j] = parameters[start + 3 * i + j]
    return out


@njit(cache=True)
def gained_terms(error: Vector, feedforward: Vector, gain: float) -> Matrix:
    """``[error; feedforward; gain * error + feedforward]``, shape (3, m)."""
    m = error.shape[0]
    terms = np.empty((3, m))
    for i in range(m):
        terms[0, i] = error[i]
        terms[1, i] = feedforward[i]
        terms[2, i] = gain * error[i] + feedforward[i]
    return terms


@njit(cache=True)
def point_terms(target: Vector, position: Vector, velocity: Vector, gain: float) -> Matrix:
    """A point's terms (3, 3): error ``p_d - p`` (m), feed-forward ``v_d`` (m/s), desired
    velocity; ``target`` p_d, ``position`` p and ``velocity`` v_d (3,), world axes."""
    error = np.empty(3)
    for i in range(3):
        error[i] = target[i] - position[i]
    return gained_terms(error, velocity, gain)


@njit(cache=True)
def position_terms(
    placement: Vector, joint_jacobians: Matrix, support: Support, parameters: Vector,
    offset: int,
) -> tuple[Matrix, Matrix]:  # fmt: skip
    """A frame origin's rows: Jacobian ``J_v`` (3, nv) and :func:`point_terms` (3, 3) of the
    frame at ``placement`` (12,) (``joint_jacobians`` (6, nv) and ``support`` (nv,): the
    module's); block: gain, 3 weights, the target ``p_d`` (3,), its velocity ``v_d`` (3,)."""
    jacobian = frame_jacobian(joint_jacobians, placement, support)[:3].copy()
    target = block_vector(parameters, offset + 4, 3)
    velocity = block_vector(parameters, offset + 7, 3)
    return jacobian, point_terms(target, placement[9:], velocity, parameters[offset])


@njit(cache=True)
def rotation_terms(
    rotation: Matrix, angular_jacobian: Matrix, target: Matrix, angular_velocity: Vector,
    gain: float,
) -> tuple[Matrix, Matrix]:  # fmt: skip
    """A frame's rotation rows: Jacobian ``Jlog3(M) J_w`` (3, nv) and terms (3, 3) with error
    ``log3(M)`` (rad), feed-forward ``Jlog3(M) M^T w_d`` (rad/s), ``M = R_d R^T``: the frame's
    rotation ``R`` and world angular Jacobian ``J_w`` (3, nv), the target ``R_d`` (3, 3) and its
    angular velocity ``w_d`` (3,), world axes."""
    mismatch = combine_rows(target, rotation.T)  # R_d R^T
    error = log3(mismatch)
    log_jacobian = log3_jacobian(error)
    feedforward = map_rotated(log_jacobian, mismatch, angular_velocity)
    return combine_rows(log_jacobian, angular_jacobian), gained_terms(error, feedforward, gain)


@njit(cache=True)
def orientation_terms(
    placement: Vector, joint_jacobians: Matrix, support: Support, parameters: Vector,
    offset: int,
) -> tuple[Matrix, Matrix]:  # fmt: skip
    """:func:`rotation_terms` of the frame at ``placement`` (12,) (``joint_jacobians`` (6, nv)
    and ``support`` (nv,): the module's); block: gain, 3 weights, the target ``R_d`` (9, row
    by row), its angular velocity ``w_d`` (3,)."""
    rotation = rotation_of_placement(placement)
    angular = frame_jacobian(joint_jacobians, placement, support)[3:]
    target = block_matrix(parameters, offset + 4, 3)
    angular_velocity = block_vector(parameters, offset + 13, 3)
    return rotation_terms(rotation, angular, target, angular_velocity, parameters[offset])


@njit(cache=True)
def frame_terms(
    placement: Vector, joint_jacobians: Matrix, support: Support, parameters: Vector,
    offset: int,
) -> tuple[Matrix, Matrix]:  # fmt: skip
    """A frame's pose rows: Jacobian ``[J_v; Jlog3 J_w]`` (6, nv) and terms (3, 6), the
    :func:`point_terms` then the :func:`rotation_terms` (``joint_jacobians`` (6, nv) and
    ``support`` (nv,): the module's); block: gain, 6 weights, the target's rotation ``R_d``
    (9, row by row) and translation ``p_d`` (3,), its velocity ``[v_d; w_d]`` (6,)."""
    gain = parameters[offset]
    target_rotation = block_matrix(parameters, offset + 7, 3)
    target_translation = block_vector(parameters, offset + 16, 3)
    velocity = block_vector(parameters, offset + 19, 6)
    world = frame_jacobian(joint_jacobians, placement, support)
    position = point_terms(target_translation, placement[9:], velocity[:3], gain)
    rotation = rotation_of_placement(placement)
    angular, turn = rotation_terms(rotation, world[3:], target_rotation, velocity[3:], gain)
    nv = world.shape[1]
    jacobian = np.empty((6, nv))
    terms = np.empty((3, 6))
    for i in range(3):
        for c in range(nv):
            jacobian[i, c] = world[i, c]
            jacobian[3 + i, c] = angular[i, c]
        for j in range(3):
            terms[i, j] = position[i, j]
            terms[i, 3 + j] = turn[i, j]
    return jacobian, terms


@njit(cache=True)
def relative_pose_terms(
    placement_1: Vector, placement_2: Vector, joint_jacobians: Matrix, support_1: Support,
    support_2: Support, parameters: Vector, offset: int,
) -> tuple[Matrix, Matrix]:  # fmt: skip
    """Frame 1's placement in frame 2 against its target ``(R_d12, p_d12)``: Jacobian (6, nv)
    ``[R_2^T (J_v1 - J_v2 + [o]_x J_w2) ; Jlog3(M) R_2^T (J_w1 - J_w2)]`` and terms (3, 6) with
    error ``[p_d12 - R_2^T o ; log3(M)]``, ``o = p_1 - p_2``, ``M = R_d12 (R_2^T R_1)^T``, and a
    zero feed-forward (frame 2's axes; the frames' world Jacobians ``J_1/2`` (6, nv) from
    ``joint_jacobians`` and their supports, as in the module); block: gain, 6 weights, the
    target's rotation ``R_d12`` (9, row by row) and translation ``p_d12`` (3,)."""
    gain = parameters[offset]
    target_rotation = block_matrix(parameters, offset + 7, 3)
    target_translation = block_vector(parameters, offset + 16, 3)
    jacobian_1 = frame_jacobian(joint_jacobians, placement_1, support_1)
    jacobian_2 = frame_jacobian(joint_jacobians, placement_2, support_2)
    separation = np.empty(3)  # o = p_1 - p_2, world
    for i in range(3):
        separation[i] = placement_1[9 + i] - placement_2[9 + i]
    error = np.empty(6)
    relative = np.empty((3, 3))  # R_12 = R_2^T R_1
    for i in range(3):
        position = 0.0
        for k in range(3):
            position += placement_2[3 * i + k] * separation[k]
        error[i] = target_translation[i] - position
        for j in range(3):
            value = 0.0
            for k in range(3):
                value += placement_2[3 * i + k] * placement_1[3 * j + k]
            relative[i, j] = value
    turn = log3(combine_rows(target_rotation, relative.T))
    error[3:] = turn
    log_rotated = combine_rows(log3_jacobian(turn), rotation_of_placement(placement_2).T)
    o0, o1, o2 = separation[0], separation[1], separation[2]
    nv = jacobian_1.shape[1]
    jacobian = np.empty((6, nv))
    linear = np.empty(3)
    angular = np.empty(3)
    for c in range(nv):
        w0, w1, w2 = jacobian_2[3, c], jacobian_2[4, c], jacobian_2[5, c]
        linear[0] = jacobian_1[0, c] - jacobian_2[0, c] + (o1 * w2 - o2 * w1)
        linear[1] = jacobian_1[1, c] - jacobian_2[1, c] + (o2 * w0 - o0 * w2)
        linear[2] = jacobian_1[2, c] - jacobian_2[2, c] + (o0 * w1 - o1 * w0)
        for i in range(3):
            angular[i] = jacobian_1[3 + i, c] - jacobian_2[3 + i, c]
        for i in range(3):
            jacobian[i, c] = (
                placement_2[3 * i] * linear[0]
                + placement_2[3 * i + 1] * linear[1]
                + placement_2[3 * i + 2] * linear[2]
            )
            jacobian[3 + i, c] = (
                log_rotated[i, 0] * angular[0]
                + log_rotated[i, 1] * angular[1]
                + log_rotated[i, 2] * angular[2]
            )
    return jacobian, gained_terms(error, np.zeros(6), gain)


@njit(cache=True)
def normal_terms(
    placement: Vector, joint_jacobians: Matrix, support: Support, parameters: Vector,
    offset: int,
) -> tuple[Matrix, Matrix]:  # fmt: skip
    """An axis' alignment rows: Jacobian ``S R^T J_w`` (k, nv) and terms (3, k) with error
    ``E R^T n_d`` and feed-forward ``S R^T w_d``: ``selection`` S and ``error_map`` E (k, 3), the
    frame's placement (12,) (its angular Jacobian from ``joint_jacobians`` and ``support``, as
    in the module), the target normal ``n_d`` and its angular velocity ``w_d`` (3,), world
    axes; block: gain, 2 weights, ``n_d`` (3,), ``w_d`` (3,), S (6, row by row), E (6)."""
    target_normal = block_vector(parameters, offset + 3, 3)
    angular_velocity = block_vector(parameters, offset + 6, 3)
    selection = block_matrix(parameters, offset + 9, 2)
    error_map = block_matrix(parameters, offset + 15, 2)
    gain = parameters[offset]
    rotation = rotation_of_placement(placement)
    angular_jacobian = frame_jacobian(joint_jacobians, placement, support)[3:]
    jacobian = combine_rows(combine_rows(selection, rotation.T), angular_jacobian)
    error = map_rotated(error_map, rotation, target_normal)
    feedforward = map_rotated(selection, rotation, angular_velocity)
    return jacobian, gained_terms(error, feedforward, gain)


@njit(cache=True)
def posture_error(q: Vector, parameters: Vector, offset: int) -> Vector:
    """The posture's error ``q_d - q`` (nv,) on a model whose joints are all vector spaces
    (``nq == nv``: what ``pinocchio.difference`` gives there); block: gain, ``nv`` weights,
    the target ``q_d`` (nq,), the bound ``max_speed`` (rad/s, ``inf``: none)."""
    n = q.shape[0]
    error = np.empty(n)
    for i in range(n):
        error[i] = parameters[offset + 1 + n + i] - q[i]
    return error


@njit(cache=True)
def posture_velocity(error: Vector, parameters: Vector, offset: int, nq: int) -> Vector:
    """The posture's desired velocity (nv,): ``gain * error`` scaled down so that its fastest
    joint moves at ``max_speed`` when it would move faster, plus the (zero) feed-forward; the
    block as for :func:`posture_error` (``nv = error.shape[0]``, the target of ``nq``)."""
    n = error.shape[0]
    gain = parameters[offset]
    max_speed = parameters[offset + 1 + n + nq]
    correction = np.empty(n)
    fastest = 0.0
    for i in range(n):
        correction[i] = gain * error[i]
        fastest = max(fastest, abs(correction[i]))
    if fastest > max_speed:
        scale = max_speed / fastest
        for i in range(n):
            correction[i] *= scale
    for i in range(n):
        correction[i] += 0.0
    return correction
