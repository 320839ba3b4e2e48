"""Align one axis of a frame (a paddle's normal) with a desired direction: 2 rows."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from ..validation import as_finite_vector
from .formulas import normal_terms
from .task import CompiledTask


def unit_vector(vector: ArrayLike, name: str) -> NDArray[np.float64]:
    """``vector`` (3,) normalised; refuses a zero or non-finite vector."""
    array = as_finite_vector(vector, 3, name)
    norm = math.sqrt(float(array @ array))
    if norm < 1e-9:
        raise InvalidArgumentError(f"{name} must be a non-zero 3-vector, got {array}")
    return array / norm


class NormalTask(CompiledTask):
    """Turn the frame's ``axis`` (local, default x) towards a desired world direction.

    Rotation about the axis itself does not move it, so the task has two rows: the angular
    velocity components along the two local axes ``A`` (2, 3) perpendicular to ``axis``::

        J = A R^T J_w                        (2, nv)
        e = A R^T (n x n_d)                  (2,)   n = R axis, n_d the desired normal
        feedforward = A R^T w_d              (2,)   w_d the desired normal's angular velocity

    The error vanishes when ``n = n_d`` (it is ``sin`` of the angle between them, so it shrinks
    again near a half turn: start within 90 degrees or follow a spline). ``weight`` is the rows'
    weight in their level, a number or 2 (:attr:`Task.weight <wbc.tasks.task.Task.weight>`).
    """

    dimension = 2

    @checked_arguments
    def __init__(
        self,
        config: Configuration,
        frame: str,
        axis: ArrayLike = (1.0, 0.0, 0.0),
        gain: float = 20.0,
        name: str = "normal",
        weight: ArrayLike = 1.0,
    ) -> None:
        self.allocate_block(2, normal=3, angular_velocity=3, selection=6, error_map=6)
        super().__init__(gain, name, config.model, weight)
        self.frame_id = config.get_frame_id(frame)
        self._support = config.frame_support(self.frame_id)
        self.frame = frame
        self.axis = unit_vector(axis, "axis")
        # (axis, first, second) is right-handed; for the x axis the rows are local y and z.
        helper = np.eye(3)[int(np.argmin(np.abs(self.axis)))]
        first = helper - np.dot(helper, self.axis) * self.axis
        first /= np.linalg.norm(first)
        self.selection = self.field("selection").reshape(2, 3)  # views of the block
        self._error_map = self.field("error_map").reshape(2, 3)
        self._target_normal = self.field("normal")
        self._feedforward_angular_velocity = self.field("angular_velocity")
        self.selection[:] = np.vstack([first, np.cross(self.axis, first)])
        # R^T (n x n_d) = axis x (R^T n_d), as n = R axis: the error is a fixed map of R^T n_d.
        self._error_map[:] = self.selection @ pin.skew(self.axis)
        self._target_normal[:] = self.compute_normal(config)

    def set_target(self, normal: ArrayLike, angular_velocity: ArrayLike | None = None) -> None:
        """Desired normal ``n_d`` (world, normalised here) and its angular velocity ``w_d``
        (rad/s, world; zero if omitted)."""
        unit = unit_vector(normal, "normal")
        if angular_velocity is None:
            self._feedforward_angular_velocity[:] = 0.0
        else:
            self._feedforward_angular_velocity[:] = as_finite_vector(
                angular_velocity, 3, "angular_velocity"
            )
        self._target_normal[:] = unit

    @property
    def target_normal(self) -> NDArray[np.float64]:
        """Desired unit normal ``n_d`` in the world, shape ``(3,)`` (a copy; see ``set_target``)."""
        return self._target_normal.copy()

    @property
    def feedforward_angular_velocity(self) -> NDArray[np.float64]:
        """Angular velocity ``w_d`` of the desired normal (rad/s, world), shape ``(3,)`` (a copy)."""
        return self._feedforward_angular_velocity.copy()

    def compute_normal(self, config: Configuration) -> NDArray[np.float64]:
        """The frame's axis in the world, shape ``(3,)``."""
        return np.asarray(config.get_frame_rotation(self.frame_id) @ self.axis)

    def terms(self, config: Configuration) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:func:`~wbc.tasks.formulas.normal_terms`: the Jacobian (2, nv) and the error,
        feed-forward and desired velocity (3, 2)."""
        return normal_terms(
            config.frame_placements[self.frame_id], config.joint_jacobians, self._support,
            self.parameters, 0,
        )  # fmt: skip
