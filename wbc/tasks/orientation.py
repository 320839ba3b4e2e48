"""Orientation of a frame in the world: 3 rows."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from ..validation import as_finite_vector
from .formulas import orientation_terms
from .task import CompiledTask


def as_rotation(value: ArrayLike, name: str = "rotation") -> NDArray[np.float64]:
    """``value`` as a rotation matrix (3, 3): finite, orthonormal to 1e-6, determinant +1."""
    matrix = np.array(value, dtype=float)
    if matrix.shape != (3, 3) or not np.isfinite(matrix).all():
        raise InvalidArgumentError(
            f"{name} must be a finite rotation matrix of shape (3, 3), got shape {matrix.shape}"
        )
    if not np.allclose(matrix.T @ matrix, np.eye(3), atol=1e-6) or np.linalg.det(matrix) < 0.0:
        raise InvalidArgumentError(
            f"{name} must be a rotation matrix (R^T R = I, det R = +1), got\n{matrix}"
        )
    return matrix


class OrientationTask(CompiledTask):
    """Turn ``frame`` to a target orientation in the world (3 rows), whatever its position.

    With ``R`` the frame's rotation in the world and ``R_d`` the target's, in world axes::

        e = log3(R_d R^T)                  (3,)      rad (a rotation vector)
        J = Jlog3(R_d R^T) J_w             (3, nv)
        feedforward = Jlog3(R_d R^T) R R_d^T w_d      rad/s

    ``J_w`` is the frame's angular Jacobian (world axes) and ``w_d`` the target's own angular
    velocity (rad/s, world). These are the rotation rows of :class:`FrameTask`. The error is
    continuous up to a half turn (``|e| < pi``); at exactly pi the direction is ambiguous.

    Parameters
    ----------
    config:
        Used to resolve the frame name and read the default target (the current orientation).
    frame:
        A frame name of the model.
    target:
        Desired rotation of ``frame`` in the world, a rotation matrix (3, 3); the current one if
        omitted.
    gain:
        Error feedback gain (1/s), >= 0.
    weight:
        The rows' weight in their level: a number or 3 (:attr:`Task.weight
        <wbc.tasks.task.Task.weight>`).
    """

    dimension = 3

    @checked_arguments
    def __init__(
        self,
        config: Configuration,
        frame: str,
        target: ArrayLike | None = None,
        gain: float = 20.0,
        name: str = "orientation",
        weight: ArrayLike = 1.0,
    ) -> None:
        self.allocate_block(3, rotation=9, angular_velocity=3)
        super().__init__(gain, name, config.model, weight)
        self.frame_id = config.get_frame_id(frame)
        self._support = config.frame_support(self.frame_id)
        self.frame = frame
        rotation = config.get_frame_rotation(self.frame_id) if target is None else target
        self._target = self.field("rotation").reshape(3, 3)  # a view: R_d row by row
        self._angular_velocity = self.field("angular_velocity")
        self._target[:] = as_rotation(rotation, "target")

    def set_target(self, rotation: ArrayLike, angular_velocity: ArrayLike | None = None) -> None:
        """Desired rotation (3, 3) in the world and its angular velocity ``w_d`` (3,), rad/s in
        world axes (zero if omitted). A ``pin.SE3`` gives its rotation."""
        if isinstance(rotation, pin.SE3):
            rotation = rotation.rotation
        self._target[:] = as_rotation(rotation, "rotation")
        if angular_velocity is None:
            self._angular_velocity[:] = 0.0
        else:
            self._angular_velocity[:] = as_finite_vector(angular_velocity, 3, "angular_velocity")

    @property
    def target(self) -> NDArray[np.float64]:
        """Desired rotation in the world, shape ``(3, 3)`` (a copy; see :meth:`set_target`)."""
        return self._target.copy()

    def compute_rotation(self, config: Configuration) -> NDArray[np.float64]:
        """The frame's rotation in the world, shape ``(3, 3)`` (a copy)."""
        return config.get_frame_rotation(self.frame_id).copy()

    def terms(self, config: Configuration) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:func:`~wbc.tasks.formulas.orientation_terms`: the Jacobian (3, nv) and the error,
        feed-forward and desired velocity (3, 3)."""
        return orientation_terms(
            config.frame_placements[self.frame_id], config.joint_jacobians, self._support,
            self.parameters, 0,
        )  # fmt: skip
