"""The compiled part of the collision reflex's reading (numba): from the two arms' external
joint torques and their hands' Jacobians, each arm's 13 estimated components (7 joint torques,
then its hand's wrench) and their ratios to the thresholds, in one call.

The hand's wrench ``F`` (6,) is the least-squares solution of ``J^T F = tau`` for the hand
Jacobian ``J`` (6, 7) (linear rows first, world axes) and the arm's torques ``tau`` (7,):
``F = (J J^T)^-1 J tau`` (by Cholesky), ``pinv(J^T) tau`` when ``J`` has full rank (away from the arm's
singularities; at one the wrench is not defined by the torques). See
:mod:`experiments.mujoco.reflex` for what the estimates model.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True)
def _least_squares_wrench(
    jacobian: NDArray[np.float64], tau: NDArray[np.float64], wrench: NDArray[np.float64]
) -> bool:
    """``wrench`` (6,) = ``(J J^T)^-1 J tau`` for ``jacobian`` ``J`` (6, 7) and ``tau`` (7,),
    by the Cholesky factor of ``J J^T``; False (``wrench`` unset) when that is not positive
    definite (a singular ``J``)."""
    normal = jacobian @ jacobian.T
    rhs = jacobian @ tau
    lower = np.zeros((6, 6))
    for j in range(6):
        pivot = normal[j, j]
        for k in range(j):
            pivot -= lower[j, k] * lower[j, k]
        if not pivot > 1e-300:
            return False
        lower[j, j] = np.sqrt(pivot)
        for i in range(j + 1, 6):
            entry = normal[i, j]
            for k in range(j):
                entry -= lower[i, k] * lower[j, k]
            lower[i, j] = entry / lower[j, j]
    for i in range(6):  # L y = rhs
        entry = rhs[i]
        for k in range(i):
            entry -= lower[i, k] * wrench[k]
        wrench[i] = entry / lower[i, i]
    for i in range(5, -1, -1):  # L^T F = y
        entry = wrench[i]
        for k in range(i + 1, 6):
            entry -= lower[k, i] * wrench[k]
        wrench[i] = entry / lower[i, i]
    return True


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
    ``|values| / limits``; the largest ratio, or -1 when a hand's Jacobian is singular."""
    for arm in range(2):
        tau = torques[7 * arm : 7 * arm + 7]
        values[arm, :7] = tau
        if not _least_squares_wrench(jacobians[arm], tau, values[arm, 7:]):
            return -1.0
    peak = 0.0
    for arm in range(2):
        for i in range(13):
            ratio = abs(values[arm, i]) / limits[arm, i]
            ratios[arm, i] = ratio
            peak = max(peak, ratio)
    return peak
