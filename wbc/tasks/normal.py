"""Align one axis of a frame (a paddle's normal) with a desired direction: 2 rows (report III.B)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .._validation import as_finite_vector
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from .task import Task


def _unit(vector: ArrayLike, name: str) -> NDArray[np.float64]:
    array = as_finite_vector(vector, 3, name)
    norm = math.sqrt(float(array @ array))
    if norm < 1e-9:
        raise InvalidArgumentError(f"{name} must be a non-zero 3-vector, got {array}")
    return array / norm


class NormalTask(Task):
    """Turn the frame's ``axis`` (local, default x) towards a desired world direction.

    Rotation about the axis itself does not move it, so the task has two rows: the angular
    velocity components along the two local axes ``A`` perpendicular to ``axis``::

        J = A R^T J_w                       (2, nv)
        e = A R^T (n x n_d)                  (2,)   n = R axis, n_d the desired normal
        feedforward = A R^T w_d              (2,)   w_d the desired normal's angular velocity

    The error vanishes when ``n = n_d`` (it is ``sin`` of the angle between them, so it shrinks
    again near a half turn: start within 90 degrees or follow a spline, as the report does).
    """

    dimension = 2

    def __init__(
        self,
        config: Configuration,
        frame: str,
        axis: ArrayLike = (1.0, 0.0, 0.0),
        gain: float = 20.0,
        name: str = "normal",
    ) -> None:
        super().__init__(gain, name)
        self.frame_id = config.get_frame_id(frame)
        self.frame = frame
        self.axis = _unit(axis, "axis")
        # (axis, first, second) is right-handed; for the x axis the rows are local y and z (report's A).
        helper = np.eye(3)[int(np.argmin(np.abs(self.axis)))]
        first = helper - np.dot(helper, self.axis) * self.axis
        first /= np.linalg.norm(first)
        self.selection = np.vstack([first, np.cross(self.axis, first)])
        error_map = self.selection @ pin.skew(self.axis)
        # Rows [error map; selection] and columns [n_d, w_d]: the target velocity is
        # gain * (E R^T n_d) + A R^T w_d, read off (maps @ R^T @ targets) in two products.
        self._maps = np.vstack([error_map, self.selection])
        self._targets = np.zeros((3, 2))
        self._targets[:, 0] = self.compute_normal(config)

    def set_target(self, normal: ArrayLike, angular_velocity: ArrayLike | None = None) -> None:
        """Desired normal (world, unit after normalisation) and its angular velocity (rad/s)."""
        unit = _unit(normal, "normal")
        velocity = (
            None
            if angular_velocity is None
            else as_finite_vector(angular_velocity, 3, "angular_velocity")
        )
        targets = np.zeros((3, 2))  # a fresh array: views returned earlier keep their values
        targets[:, 0] = unit
        if velocity is not None:
            targets[:, 1] = velocity
        self._targets = targets

    @property
    def target_normal(self) -> NDArray[np.float64]:
        """Desired unit normal in the world, shape ``(3,)`` (a copy; set with ``set_target``)."""
        return self._targets[:, 0].copy()

    @property
    def target_angular_velocity(self) -> NDArray[np.float64]:
        """Angular velocity of the desired normal (rad/s, world), shape ``(3,)`` (a copy)."""
        return self._targets[:, 1].copy()

    def compute_normal(self, config: Configuration) -> NDArray[np.float64]:
        """The frame's axis in the world, shape ``(3,)``."""
        return np.asarray(config.data.oMf[self.frame_id].rotation @ self.axis)

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """``A R^T (n x n_d)``, shape ``(2,)`` (rad, as sin of the misalignment)."""
        return self._projected(self._rotation_t(config))[:2, 0].copy()

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """``A R^T J_w``, shape ``(2, nv)``."""
        return self._jacobian(config, self._rotation_t(config))

    def compute_feedforward(self, config: Configuration) -> NDArray[np.float64]:
        """``A R^T w_d``, shape ``(2,)``."""
        return self._projected(self._rotation_t(config))[2:, 1].copy()

    def compute_jacobian_and_target(
        self, config: Configuration
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Jacobian ``(2, nv)`` and ``feedforward + gain * error`` ``(2,)``, reading R once."""
        rotation_t = self._rotation_t(config)
        projected = self._projected(rotation_t)
        target_velocity = projected[:2, 0] * self.gain
        target_velocity += projected[2:, 1]
        return self._jacobian(config, rotation_t), target_velocity

    def _rotation_t(self, config: Configuration) -> NDArray[np.float64]:
        return np.asarray(config.data.oMf[self.frame_id].rotation.T)

    def _projected(self, rotation_t: NDArray[np.float64]) -> NDArray[np.float64]:
        """``[E; A] R^T [n_d, w_d]`` (4, 2): the error is its top-left (2,), the feed-forward
        its bottom-right (2,). (R^T (n x n_d) = axis x (R^T n_d), as n = R axis: the error is
        the fixed map E of R^T n_d.)"""
        return np.asarray(self._maps @ (rotation_t @ self._targets))

    def _jacobian(
        self, config: Configuration, rotation_t: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return np.asarray(
            (self.selection @ rotation_t) @ config.get_frame_jacobian(self.frame_id)[3:]
        )
