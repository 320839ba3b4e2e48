"""Pose of a frame in the world: position and orientation, 6 rows."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from ..validation import as_finite_vector
from .rotations import log3, log3_jacobian
from .task import Task


def as_se3(target: object, name: str = "target") -> pin.SE3:
    """``target`` as a finite ``pinocchio.SE3`` (a copy); a clear error otherwise."""
    if not isinstance(target, pin.SE3):
        raise InvalidArgumentError(
            f"{name} must be a pinocchio.SE3, got {type(target).__name__} {target!r}"
        )
    if not np.all(np.isfinite(target.homogeneous)):
        raise InvalidArgumentError(f"{name} must be finite, got\n{target}")
    return pin.SE3(target)


class RotationError(NamedTuple):
    """The rotation error of one frame at one configuration (shared by error and Jacobian)."""

    error: NDArray[np.float64]  # log3(R_d R^T), world axes (3,), rad
    jacobian_log: NDArray[np.float64]  # Jlog3(R_d R^T) (3, 3)
    rotation_error: NDArray[np.float64]  # R_d R^T (3, 3)


def rotation_error(rotation: NDArray[np.float64], target: NDArray[np.float64]) -> RotationError:
    """``log3(R_d R^T)`` and its log Jacobian, for rotations ``R`` and ``R_d`` (3, 3)."""
    mismatch = target @ rotation.T
    error = log3(mismatch)
    return RotationError(error, log3_jacobian(error), mismatch)


class FrameTask(Task):
    """Move ``frame`` to a target placement in the world (6 rows: position, then orientation).

    With ``R``, ``p`` the frame's rotation and origin in the world and ``R_d``, ``p_d`` the
    target's, the error and the Jacobian are, in **world axes** (the axes of
    :class:`PositionTask` and of :meth:`Configuration.get_frame_jacobian
    <wbc.configuration.Configuration.get_frame_jacobian>`)::

        e = [ p_d - p ;  log3(R_d R^T) ]                   (6,)      m, rad
        J = [ J_v ;  Jlog3(R_d R^T) J_w ]                  (6, nv)
        feedforward = [ v_d ;  Jlog3(R_d R^T) R R_d^T w_d ] (6,)     m/s, rad/s

    ``J_v``, ``J_w`` are the frame's world-aligned linear and angular Jacobians; ``Jlog3`` makes
    the rotation rows the exact derivative of the error (it is the identity at the target), and
    ``v_d``, ``w_d`` are the target's own linear and angular velocity (world). The position rows
    are those of :class:`PositionTask`; the rotation rows those of :class:`OrientationTask`.

    This is :class:`RelativePoseTask` with the world as the reference frame, computed without
    the reference frame's (zero) Jacobian. Unlike pink's and mink's frame tasks, whose errors
    are in the frame's local axes, a gain here acts on world axes: a diagonal gain is isotropic
    either way, and the residuals read as world displacements (m) and rotation vectors (rad).

    Parameters
    ----------
    config:
        Used to resolve the frame name and read the default target (the current placement).
    frame:
        A frame name of the model.
    target:
        Desired placement of ``frame`` in the world (``pin.SE3``); the current one if omitted.
    gain:
        Error feedback gain (1/s), >= 0.
    """

    dimension = 6

    def __init__(
        self,
        config: Configuration,
        frame: str,
        target: pin.SE3 | None = None,
        gain: float = 20.0,
        name: str = "frame",
    ) -> None:
        super().__init__(gain, name, config.model)
        self.frame_id = config.get_frame_id(frame)
        self.frame = frame
        placement = config.data.oMf[self.frame_id] if target is None else target
        self._target = as_se3(placement)
        self._feedforward = np.zeros(6)
        self._cache: tuple[Configuration | None, int, RotationError | None] = (None, -1, None)

    def set_target(self, target: pin.SE3, velocity: ArrayLike | None = None) -> None:
        """Desired placement (``pin.SE3``, world) and its velocity ``[v_d; w_d]`` (6,), m/s and
        rad/s in world axes (zero if omitted)."""
        self._target = as_se3(target)
        self._feedforward = (
            np.zeros(6) if velocity is None else as_finite_vector(velocity, 6, "velocity")
        )
        self._cache = (None, -1, None)

    @property
    def target(self) -> pin.SE3:
        """Desired placement of ``frame`` in the world (a copy; set with :meth:`set_target`)."""
        return pin.SE3(self._target)

    def compute_placement(self, config: Configuration) -> pin.SE3:
        """The frame's placement in the world (a copy)."""
        return pin.SE3(config.data.oMf[self.frame_id])

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """``[p_d - p; log3(R_d R^T)]``, shape ``(6,)`` (m, rad; world axes)."""
        error = np.empty(6)
        np.subtract(self._target.translation, config.get_frame_position(self.frame_id), error[:3])
        error[3:] = self._rotation(config).error
        return error

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """``[J_v; Jlog3 J_w]``, shape ``(6, nv)``."""
        frame_jacobian = config.get_frame_jacobian(self.frame_id)
        jacobian = np.empty_like(frame_jacobian)
        jacobian[:3] = frame_jacobian[:3]
        np.matmul(self._rotation(config).jacobian_log, frame_jacobian[3:], out=jacobian[3:])
        return jacobian

    def compute_feedforward(self, config: Configuration) -> NDArray[np.float64]:
        """``[v_d; Jlog3 (R_d R^T)^T w_d]``, shape ``(6,)`` (m/s, rad/s)."""
        if not self._feedforward.any():
            return np.zeros(6)
        rotation = self._rotation(config)
        feedforward = self._feedforward.copy()
        feedforward[3:] = rotation.jacobian_log @ (rotation.rotation_error.T @ feedforward[3:])
        return feedforward

    def _rotation(self, config: Configuration) -> RotationError:
        """The rotation error and its log Jacobian, computed once per configuration update."""
        cached_config, revision, cached = self._cache
        if cached is not None and cached_config is config and revision == config.revision:
            return cached
        computed = rotation_error(config.get_frame_rotation(self.frame_id), self._target.rotation)
        self._cache = (config, config.revision, computed)
        return computed
