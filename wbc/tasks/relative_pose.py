"""Relative pose of one frame in another: a closed kinematic chain (6 rows)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from .formulas import relative_pose_terms
from .frame import se3_parts
from .task import CompiledTask


class RelativePoseTask(CompiledTask):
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
    gain:
        Error feedback gain (1/s), >= 0.
    weight:
        The rows' weight in their level: a number or 6 (:attr:`Task.weight
        <wbc.tasks.task.Task.weight>`).
    """

    dimension = 6

    @checked_arguments
    def __init__(
        self,
        config: Configuration,
        frame: str,
        reference_frame: str,
        target: pin.SE3 | None = None,
        gain: float = 20.0,
        name: str = "relative_pose",
        weight: ArrayLike = 1.0,
    ) -> None:
        self.allocate_block(6, rotation=9, translation=3)
        super().__init__(gain, name, config.model, weight)
        self._target_rotation = self.field("rotation").reshape(3, 3)  # a view: row by row
        self._target_translation = self.field("translation")
        self.frame_id = config.get_frame_id(frame)
        self.reference_frame_id = config.get_frame_id(reference_frame)
        if self.frame_id == self.reference_frame_id:
            raise InvalidArgumentError("frame and reference_frame must differ")
        self.frame = frame
        self.reference_frame = reference_frame
        self._supports = (
            config.frame_support(self.frame_id),
            config.frame_support(self.reference_frame_id),
        )
        self.set_target(pin.SE3.Identity() if target is None else target)

    def set_target(self, target: pin.SE3) -> None:
        """Desired placement of ``frame`` in ``reference_frame``."""
        rotation, translation = se3_parts(target)
        self._target_rotation[:] = rotation
        self._target_translation[:] = translation

    @property
    def target(self) -> pin.SE3:
        """Desired placement of ``frame`` in ``reference_frame`` (a copy; set with ``set_target``)."""
        return pin.SE3(self._target_rotation, self._target_translation)

    def compute_relative_transform(self, config: Configuration) -> pin.SE3:
        """Measured placement of ``frame`` in ``reference_frame`` (a new SE3)."""
        placements = config.data.oMf  # read in place: actInv makes the one new SE3
        return placements[self.reference_frame_id].actInv(placements[self.frame_id])

    def terms(self, config: Configuration) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:func:`~wbc.tasks.formulas.relative_pose_terms`: the Jacobian (6, nv) and the error,
        (zero) feed-forward and desired velocity (3, 6)."""
        placements = config.frame_placements
        return relative_pose_terms(
            placements[self.frame_id], placements[self.reference_frame_id],
            config.joint_jacobians, self._supports[0], self._supports[1], self.parameters, 0,
        )  # fmt: skip
