"""A position-based velocity envelope: near its ends a joint may move towards an end only as fast
as it can still stop before it (an FR3's joint velocity limits, libfranka
``joint_velocity_limits.h``).

Per joint, towards the upper end (the lower one mirrored):

    ``v <= max(0, -velocity_offset + sqrt(2 deceleration (q_upper - q)))``

with ``q_upper`` the envelope's reference position (rad), ``velocity_offset`` (rad/s) and
``deceleration`` (rad/s^2); the flat velocity limit caps it. :class:`~wbc.MotionLimit` honours it
over a whole future (its ``envelope`` argument); :meth:`VelocityEnvelope.bounds` gives the bounds
at given positions. The curve is computed once, in :mod:`~wbc.limits.envelope_bounds`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_dataclass
from ..exceptions import InvalidArgumentError
from ..validation import as_finite_vector
from .envelope_bounds import envelope_bounds
from .joint_names import table_rows


@checked_dataclass
@dataclass(frozen=True)
class EnvelopeJoint:
    """One joint's published envelope (libfranka's ``PositionBasedJointVelocityLimitConstants``,
    from the robot's URDF): reference positions ``q_lower`` < ``q_upper`` (rad, the URDF's
    ``<limit lower upper>``), ``velocity_offset`` (rad/s, >= 0) and ``deceleration`` (rad/s^2,
    > 0, the URDF's ``<position_based_velocity_limits>``)."""

    name: str
    q_lower: float
    q_upper: float
    velocity_offset: float
    deceleration: float

    def __post_init__(self) -> None:
        values = (self.q_lower, self.q_upper, self.velocity_offset, self.deceleration)
        if not all(math.isfinite(value) for value in values):
            raise InvalidArgumentError(f"envelope of joint {self.name!r}: finite values needed")
        if not (self.q_lower < self.q_upper and self.velocity_offset >= 0.0 < self.deceleration):
            raise InvalidArgumentError(
                f"envelope of joint {self.name!r}: q_lower < q_upper, velocity_offset >= 0 and "
                f"deceleration > 0 needed, got {values}"
            )


@checked_dataclass
@dataclass(frozen=True)
class VelocityEnvelope:
    """The envelope per coordinate, shape ``(n,)`` each (read-only): reference positions
    ``q_lower`` / ``q_upper`` (rad; ``-inf`` / ``inf``: that side has none), ``offset`` (rad/s,
    >= 0) and ``deceleration`` (rad/s^2, > 0). Build with :meth:`of` to have them checked."""

    q_lower: NDArray[np.float64]
    q_upper: NDArray[np.float64]
    offset: NDArray[np.float64]
    deceleration: NDArray[np.float64]

    @classmethod
    def of(
        cls, q_lower: ArrayLike, q_upper: ArrayLike, offset: ArrayLike, deceleration: ArrayLike
    ) -> VelocityEnvelope:
        """Checked arrays: one shape ``(n,)``, ``q_lower < q_upper``, ``offset >= 0`` finite,
        ``deceleration > 0`` finite."""
        arrays = [
            np.array(value, dtype=float) for value in (q_lower, q_upper, offset, deceleration)
        ]
        if len({array.shape for array in arrays}) != 1 or arrays[0].ndim != 1:
            raise InvalidArgumentError(
                f"the envelope's arrays must share one shape (n,), got "
                f"{[array.shape for array in arrays]}"
            )
        low, high, offsets, decelerations = arrays
        if np.any(np.isnan(low) | np.isnan(high)) or not np.all(low < high):
            raise InvalidArgumentError(f"the envelope needs q_lower < q_upper, got {low}, {high}")
        if not (np.all(np.isfinite(offsets)) and np.all(offsets >= 0.0)):
            raise InvalidArgumentError(f"the envelope's offsets must be finite and >= 0: {offsets}")
        if not (np.all(np.isfinite(decelerations)) and np.all(decelerations > 0.0)):
            raise InvalidArgumentError(
                f"the envelope's decelerations must be finite and > 0: {decelerations}"
            )
        for array in arrays:
            array.setflags(write=False)
        return cls(low, high, offsets, decelerations)

    @classmethod
    def none(cls, n: int) -> VelocityEnvelope:
        """No envelope on any of ``n`` coordinates."""
        return cls.of(np.full(n, -np.inf), np.full(n, np.inf), np.zeros(n), np.ones(n))

    @property
    def size(self) -> int:
        """Number of coordinates ``n``."""
        return int(self.q_lower.shape[0])

    def bounds(self, positions: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The velocity bounds ``(lower, upper)`` (n,) rad/s at ``positions`` (n,) rad (without
        the flat velocity limit)."""
        p = as_finite_vector(positions, self.size, "positions")
        return envelope_bounds(p, self.q_lower, self.q_upper, self.offset, self.deceleration)

    def shrunk(self, rate_margin: float, position_margin: float) -> VelocityEnvelope:
        """``(1 - rate_margin)`` times this envelope, its references moved ``position_margin``
        rad inwards: the same curve with offset ``(1 - r) offset`` and deceleration
        ``(1 - r)^2 deceleration``, everywhere at or below this one."""
        keep = 1.0 - rate_margin
        return VelocityEnvelope.of(
            self.q_lower + position_margin, self.q_upper - position_margin,
            keep * self.offset, keep**2 * self.deceleration,
        )  # fmt: skip

    def as_rows(self) -> NDArray[np.float64]:
        """``(n, 4)``: per coordinate ``q_lower, q_upper, offset, deceleration`` (the kernels'
        layout)."""
        return np.ascontiguousarray(
            np.column_stack([self.q_lower, self.q_upper, self.offset, self.deceleration])
        )


def published_envelope(
    model: pin.Model,
    joints: Sequence[EnvelopeJoint],
    prefixes: Sequence[str] = (),
    robot: str = "robot",
) -> VelocityEnvelope:
    """The envelope of ``joints`` per velocity coordinate of ``model`` (nv,), by joint name
    (:func:`~wbc.limits.joint_names.table_rows`)."""
    rows = [joints[k] for k in table_rows(model, [joint.name for joint in joints], prefixes, robot)]
    return VelocityEnvelope.of(
        [j.q_lower for j in rows], [j.q_upper for j in rows],
        [j.velocity_offset for j in rows], [j.deceleration for j in rows],
    )  # fmt: skip
