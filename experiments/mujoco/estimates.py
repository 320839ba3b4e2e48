"""The compiled part of the collision reflex's reading (numba): from the two arms' external
joint torques and their hands' Jacobians, each arm's 13 estimated components (7 joint torques,
then its hand's wrench) and their ratios to the thresholds, in one call.

The hand's wrench ``F`` (6,) is the least-squares solution of ``J^T F = tau`` for the hand
Jacobian ``J`` (6, 7) (linear rows first, world axes) and the arm's torques ``tau`` (7,):
``F = (J J^T)^-1 J tau``, ``pinv(J^T) tau`` when ``J`` has full rank (away from the arm's
singularities; at one the wrench is not defined by the torques). See
:mod:`experiments.mujoco.reflex` for what the estimates model.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True)
def estimate_components(
    torques: NDArray[np.float64],
    jacobians: NDArray[np.float64],
    limits: NDArray[np.float64],
    values: NDArray[np.float64],
    ratios: NDArray[np.float64],
) -> float:
    """Fill ``values`` (2, 13) with each arm's joint torques ``torques[7 a : 7 a + 7]`` (N.m)
    and its hand's wrench (N, N.m) from ``jacobians[a]`` (6, 7), and ``ratios`` (2, 13) with
    ``|values| / limits``; the largest ratio. A singular ``J J^T`` raises ``LinAlgError``."""
    for arm in range(2):
        jacobian = jacobians[arm]
        tau = torques[7 * arm : 7 * arm + 7]
        wrench = np.linalg.solve(jacobian @ jacobian.T, jacobian @ tau)
        values[arm, :7] = tau
        values[arm, 7:] = wrench
    peak = 0.0
    for arm in range(2):
        for i in range(13):
            ratio = abs(values[arm, i]) / limits[arm, i]
            ratios[arm, i] = ratio
            peak = max(peak, ratio)
    return peak
