"""Relative pose of one frame in another: a closed kinematic chain (6 rows)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from .kernels import relative_jacobian, relative_placement, relative_pose_rows
from .rotations import log3, log3_jacobian
from .task import Task


class RelativePoseTask(Task):
    """Keep ``frame`` at a fixed placement relative to ``reference_frame`` (6 rows).

    With ``1 = frame`` and ``2 = reference_frame``, the measured relative placement is
    ``p_12 = R_2^T (p_1 - p_2)``, ``R_12 = R_2^T R_1`` and the error, in frame 2's axes, is::

        e = [ p_d12 - p_12 ;  log3(R_d12 R_12^T) ]        (m, rad)

    The Jacobian, also in frame 2's axes, is::

        J = [ R_2^T (J_v1 - J_v2 + [p_1 - p_2]_x J_w2) ;  Jlog3 . R_2^T (J_w1 - J_w2) ]

    The rate of ``p_12`` involves the reference frame's angular Jacobian ``J_w2``; ``Jlog3`` (the
    Jacobian of the rotation log) makes the rotation rows the exact derivative of the error (it is
    the identity at the target).

    Parameters
    ----------
    config:
        Used only to resolve and validate frame names at construction.
    frame, reference_frame:
        Frame names of the model.
    target:
        Desired placement of ``frame`` in ``reference_frame`` (``pin.SE3``); identity if omitted.
    """

    dimension = 6

    def __init__(
        self,
        config: Configuration,
        frame: str,
        reference_frame: str,
        target: pin.SE3 | None = None,
        gain: float = 20.0,
        name: str = "relative_pose",
    ) -> None:
        super().__init__(gain, name, config.model)
        self.frame_id = config.get_frame_id(frame)
        self.reference_frame_id = config.get_frame_id(reference_frame)
        if self.frame_id == self.reference_frame_id:
            raise InvalidArgumentError("frame and reference_frame must differ")
        self.frame = frame
        self.reference_frame = reference_frame
        self._target_rotation = np.eye(3)
        self._target_translation = np.zeros(3)
        # (config, revision, placement_2 (12,), relative_placement's (5, 3) output)
        self._cache: tuple[Configuration | None, int, NDArray[np.float64], NDArray[np.float64]]
        self._cache = (None, -1, np.zeros(12), np.empty((5, 3)))
        if target is not None:
            self.set_target(target)

    def set_target(self, target: pin.SE3) -> None:
        """Desired placement of ``frame`` in ``reference_frame``."""
        if not isinstance(target, pin.SE3):
            raise InvalidArgumentError(
                f"target must be a pinocchio.SE3, got {type(target).__name__}"
            )
        if not np.all(np.isfinite(target.homogeneous)):
            raise InvalidArgumentError(f"target must be finite, got\n{target}")
        self._target_rotation = np.array(target.rotation)
        self._target_translation = np.array(target.translation)
        self._cache = (None, -1, np.zeros(12), np.empty((5, 3)))  # the errors depend on the target

    @property
    def target(self) -> pin.SE3:
        """Desired placement of ``frame`` in ``reference_frame`` (a copy; set with ``set_target``)."""
        return pin.SE3(self._target_rotation, self._target_translation)

    def compute_relative_transform(self, config: Configuration) -> pin.SE3:
        """Measured placement of ``frame`` in ``reference_frame``."""
        transform_frame_to_world = config.get_transform_frame_to_world(self.frame_id)
        transform_reference_to_world = config.get_transform_frame_to_world(self.reference_frame_id)
        return transform_reference_to_world.actInv(transform_frame_to_world)

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """``[p_d12 - p_12; log3(R_d12 R_12^T)]``, shape ``(6,)`` (m, rad)."""
        relative = self._relative(config)[1]
        error = np.empty(6)
        error[:3] = relative[1]
        error[3:] = log3(relative[2:])
        return error

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """Shape ``(6, nv)``; see the class docstring."""
        placement_2, relative = self._relative(config)
        # M = R_d R_12^T moves as M exp(-[w_12] dt), so d/dt log3(M) = -Jlog3(M) w_12.
        return relative_jacobian(
            placement_2,
            relative,
            log3_jacobian(log3(relative[2:])),
            config.get_frame_jacobian(self.frame_id),
            config.get_frame_jacobian(self.reference_frame_id),
        )

    def fused_rows(self, config: Configuration) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``compute_jacobian`` and ``compute_desired_velocity`` in one compiled call."""
        placements = config.frame_placements
        return relative_pose_rows(
            placements[self.frame_id], placements[self.reference_frame_id],
            self._target_rotation, self._target_translation,
            config.get_frame_jacobian(self.frame_id),
            config.get_frame_jacobian(self.reference_frame_id), self.gain,
        )  # fmt: skip

    def _relative(self, config: Configuration) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Frame 2's placement row (12,) (:attr:`Configuration.frame_placements
        <wbc.configuration.Configuration.frame_placements>`) and
        :func:`~wbc.tasks.kernels.relative_placement`'s (5, 3) output (offset, position error,
        rotation mismatch), once per update."""
        cached_config, revision, placement_2, relative = self._cache
        if cached_config is config and revision == config.revision:
            return placement_2, relative
        placements = config.frame_placements
        placement_2 = placements[self.reference_frame_id]
        relative = relative_placement(
            placements[self.frame_id], placement_2, self._target_rotation,
            self._target_translation,
        )  # fmt: skip
        self._cache = (config, config.revision, placement_2, relative)
        return placement_2, relative
