"""Frame Jacobians from the joints' world Jacobian (``data.J``), in compiled code.

:meth:`Configuration.update <wbc.configuration.Configuration.update>` runs
``pinocchio.computeJointJacobians`` once per tick: ``data.J`` (6, nv) then holds every joint's
motion axis in the WORLD frame (linear part at the world's origin, rows ``[v; w]``). A frame's
Jacobian with world-aligned axes at the frame's origin ``p`` follows without a Pinocchio call::

    J_v = J_lin - p x J_ang,    J_w = J_ang      on the columns that support the frame

and zero on every other column: what ``pinocchio.getFrameJacobian(..., LOCAL_WORLD_ALIGNED)``
computes, with the same operations (equal to it bit for bit). The tasks' compiled rows
(:mod:`wbc.tasks.formulas`) and :meth:`~wbc.configuration.Configuration.get_frame_jacobian` call
:func:`frame_jacobian`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit
from numpy.typing import NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


def joint_supports(model: pin.Model) -> NDArray[np.bool_]:
    """``(njoints, nv)``: the velocity columns of each joint's Jacobian (its supporting joints';
    none for the universe), i.e. where ``getJointJacobian`` may be nonzero."""
    support = np.zeros((model.njoints, model.nv), dtype=bool)
    for joint in range(1, model.njoints):
        for parent in model.supports[joint]:
            if parent > 0:
                first = model.joints[parent].idx_v
                support[joint, first : first + model.joints[parent].nv] = True
    return support


@njit(cache=True)
def frame_jacobian(
    joint_jacobians: Matrix, placement: Vector, support: NDArray[np.bool_]
) -> Matrix:
    """The frame Jacobian (6, nv), rows ``[J_v; J_w]`` with world axes at the frame's origin:
    ``joint_jacobians`` the WORLD joint Jacobian ``data.J`` (6, nv), ``placement`` the frame's
    placement row (12,) of :mod:`wbc.placements` (its origin at ``9:12``), ``support`` (nv,)
    the columns of the frame's parent joint (:func:`joint_supports`)."""
    nv = joint_jacobians.shape[1]
    out = np.zeros((6, nv))
    p0, p1, p2 = placement[9], placement[10], placement[11]
    for c in range(nv):
        if not support[c]:
            continue
        w0, w1, w2 = joint_jacobians[3, c], joint_jacobians[4, c], joint_jacobians[5, c]
        out[0, c] = joint_jacobians[0, c] - (p1 * w2 - p2 * w1)
        out[1, c] = joint_jacobians[1, c] - (p2 * w0 - p0 * w2)
        out[2, c] = joint_jacobians[2, c] - (p0 * w1 - p1 * w0)
        out[3, c] = w0
        out[4, c] = w1
        out[5, c] = w2
    return out
