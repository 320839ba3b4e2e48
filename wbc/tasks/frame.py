"""Pose of a frame in the world: position and orientation, 6 rows."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from ..validation import as_finite_vector, finite_vector
from .formulas import frame_terms
from .task import CompiledTask


def se3_parts(
    target: object, name: str = "target"
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The rotation (3, 3) and translation (3,) of ``target``, a finite ``pinocchio.SE3``
    (fresh arrays); a clear error otherwise."""
    if not isinstance(target, pin.SE3):
        raise InvalidArgumentError(
            f"{name} must be a pinocchio.SE3, got {type(target).__name__} {target!r}"
        )
    rotation, translation = target.rotation, target.translation
    if not (finite_vector(translation) and finite_vector(rotation.ravel(order="K"))):
        raise InvalidArgumentError(f"{name} must be finite, got\n{target}")
    return rotation, translation


class FrameTask(CompiledTask):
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
    weight:
        The rows' weight in their level: a number or 6 (:attr:`Task.weight
        <wbc.tasks.task.Task.weight>`; e.g. ``[1, 1, 1, 0.1, 0.1, 0.1]`` to trade 1 cm for
        0.1 rad).
    """

    dimension = 6

    @checked_arguments
    def __init__(
        self,
        config: Configuration,
        frame: str,
        target: pin.SE3 | None = None,
        gain: float = 20.0,
        name: str = "frame",
        weight: ArrayLike = 1.0,
    ) -> None:
        self.allocate_block(6, rotation=9, translation=3, velocity=6)
        super().__init__(gain, name, config.model, weight)
        self._target_rotation = self.field("rotation").reshape(3, 3)  # a view: row by row
        self._target_translation = self.field("translation")
        self._velocity = self.field("velocity")
        self.frame_id = config.get_frame_id(frame)
        self._support = config.frame_support(self.frame_id)
        self.frame = frame
        self.set_target(config.data.oMf[self.frame_id] if target is None else target)

    def set_target(self, target: pin.SE3, velocity: ArrayLike | None = None) -> None:
        """Desired placement (``pin.SE3``, world) and its velocity ``[v_d; w_d]`` (6,), m/s and
        rad/s in world axes (zero if omitted)."""
        rotation, translation = se3_parts(target)
        self._target_rotation[:] = rotation
        self._target_translation[:] = translation
        if velocity is None:
            self._velocity[:] = 0.0
        else:
            self._velocity[:] = as_finite_vector(velocity, 6, "velocity")

    @property
    def target(self) -> pin.SE3:
        """Desired placement of ``frame`` in the world (a copy; set with :meth:`set_target`)."""
        return pin.SE3(self._target_rotation, self._target_translation)

    def compute_placement(self, config: Configuration) -> pin.SE3:
        """The frame's placement in the world (a copy)."""
        return pin.SE3(config.data.oMf[self.frame_id])

    def terms(self, config: Configuration) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:func:`~wbc.tasks.formulas.frame_terms`: the Jacobian (6, nv) and the error,
        feed-forward and desired velocity (3, 6)."""
        return frame_terms(
            config.frame_placements[self.frame_id], config.joint_jacobians, self._support,
            self.parameters, 0,
        )  # fmt: skip
