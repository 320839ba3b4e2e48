"""Poses for the viewer: 4x4 homogeneous matrices (or :class:`pinocchio.SE3`), lengths in m."""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidArgumentError
from ..validation import as_finite_vector

Pose: TypeAlias = "NDArray[np.float64] | pin.SE3"
Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # meshcat y-axis→z


def as_matrix(pose: Pose | ArrayLike) -> NDArray[np.float64]:
    """Return ``pose`` (4x4 matrix or :class:`pinocchio.SE3`) as a finite (4, 4) float matrix."""
    T = np.asarray(pose.homogeneous if isinstance(pose, pin.SE3) else pose, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InvalidArgumentError(f"a pose must be a finite (4, 4) matrix or SE3, got {T.shape}")
    return T


def translation(p: ArrayLike) -> NDArray[np.float64]:
    """The pure translation by ``p``, shape (3,) in m, as a 4x4 matrix."""
    T = np.eye(4)
    T[:3, 3] = as_finite_vector(p, 3, "position")
    return T
