"""Joint position limits over one step: ``q + q_dot dt`` stays within ``[q_min, q_max]``.

Scalar joints (revolute, prismatic: one coordinate in ``q`` and in ``v``) are bounded exactly.
The translation of a free flyer, a planar joint or a translation joint is bounded too, through
the joint's rotation (see :class:`PositionLimit`); orientations (quaternions, angles of
spherical and continuous joints) have no position limits and stay unbounded.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from ..validation import as_finite_vector, as_nonnegative
from .boxes import LimitKind
from .limit import CommandHistory
from .table import TableRow, TabulatedLimit

#: Joints whose first ``q`` coordinates are a translation moved by their first ``v`` coordinates.
TRANSLATION_JOINTS = {"JointModelFreeFlyer": 3, "JointModelPlanar": 2, "JointModelTranslation": 3}

#: Exponent of the split of a world axis's room between local axes (see ``translation_box``).
SHARE_EXPONENT = 0.5


def scalar_joint_indices(model: pin.Model) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """For every velocity coordinate (nv,): the index of its position coordinate, and whether it
    belongs to a joint with one degree of freedom in both ``q`` and ``v`` (revolute, prismatic)."""
    q_index = np.zeros(model.nv, dtype=np.int64)
    scalar = np.zeros(model.nv, dtype=bool)
    for joint in model.joints[1:]:
        if joint.nq == 1 and joint.nv == 1:
            q_index[joint.idx_v] = joint.idx_q
            scalar[joint.idx_v] = True
    return q_index, scalar


class Translation(NamedTuple):
    """One joint's translation: ``size`` (2 or 3) coordinates at ``q[q_first:]``, moved by
    ``v[v_first:]`` through the rotation read from ``q`` (``kind`` is the joint's short name)."""

    kind: str
    q_first: int
    v_first: int
    size: int


def translation_joints(model: pin.Model) -> list[Translation]:
    """The free-flyer, planar and translation joints of ``model``."""
    found = []
    for joint in model.joints[1:]:
        kind = joint.shortname()
        if kind in TRANSLATION_JOINTS:
            found.append(Translation(kind, joint.idx_q, joint.idx_v, TRANSLATION_JOINTS[kind]))
    return found


def joint_rotation(joint: Translation, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """``R`` (size, size) with ``d(translation)/dt = R v[v_first:v_first + size]``."""
    if joint.kind == "JointModelFreeFlyer":
        x, y, z, w = q[joint.q_first + 3 : joint.q_first + 7]
        s = 2.0 / (x * x + y * y + z * z + w * w)
        return np.array(
            [
                [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
                [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
                [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
            ]
        )
    if joint.kind == "JointModelPlanar":
        c, s = q[joint.q_first + 2 : joint.q_first + 4]
        norm = math.hypot(c, s)
        return np.array([[c, -s], [s, c]]) / norm
    return np.eye(joint.size)


def translation_box(
    rotation: NDArray[np.float64], room_lower: NDArray[np.float64], room_upper: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A box on ``v`` (k,) with ``room_lower <= R v <= room_upper`` (k,) for all ``v`` in it.

    World axis ``i`` gives local axis ``j`` the share ``w_ij = |R_ij|^p / sum_k |R_ik|^p`` of its
    room (``p`` = :data:`SHARE_EXPONENT`): ``R_ij v_j`` in ``w_ij [room_lower_i, room_upper_i]``.
    The shares of a row sum to 1, so the sum ``(R v)_i`` stays in the room; a zero ``R_ij``
    gives no constraint, and with ``p < 1`` the bound grows without limit as ``R_ij -> 0`` (the
    box is continuous in ``R``) and is exact for an axis-aligned ``R``. Where the constraints of
    two world axes leave no common ``v_j`` (only outside the range), both bounds are their
    midpoint.
    """
    magnitude = np.abs(rotation)
    weight = magnitude**SHARE_EXPONENT
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = weight / weight.sum(axis=1, keepdims=True) / rotation  # w_ij / R_ij, signed
        first = scale * room_lower[:, None]
        second = scale * room_upper[:, None]
    active = magnitude > 0.0  # elsewhere scale is finite and non-zero: no 0 * inf
    low = np.where(active, np.minimum(first, second), -np.inf).max(axis=0)
    high = np.where(active, np.maximum(first, second), np.inf).min(axis=0)
    empty = low > high
    if empty.any():
        middle = 0.5 * (low + high)
        low = np.where(empty, middle, low)
        high = np.where(empty, middle, high)
    return low, high


def _finite_or_infinite(limit: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pinocchio's "no limit", +-DBL_MAX, as +-inf (so that ``(limit - q) / dt`` cannot overflow)."""
    return np.where(np.abs(limit) >= np.finfo(float).max, np.copysign(np.inf, limit), limit)


class PositionLimit(TabulatedLimit):
    """Keep every bounded joint inside ``[q_min, q_max]`` after one forward-Euler step.

    What is bounded, per velocity coordinate:

    * **revolute and prismatic joints** (one coordinate in ``q`` and ``v``): exactly, by the
      model's ``lowerPositionLimit``/``upperPositionLimit``;
    * **the translation of a free flyer** (``q = [x y z qx qy qz qw]``, ``v = [v_local; w]``),
      **a planar joint** (``q = [x y cos sin]``, ``v = [vx vy w]``) **and a translation joint**:
      the model's limits on ``x, y (, z)`` (in the joint's parent frame: the world for a base)
      over one step, to first order in ``dt``. The linear velocity of a free flyer or planar
      joint is in its *local* frame, ``d[x y z]/dt = R v_local``, so a world box on ``x, y, z`` is
      a rotated box on ``v_local``; the limit bounds ``v_local`` by a box inside it (see
      :func:`translation_box`): exact when the base is axis-aligned, conservative otherwise
      (turned 45 degrees about z, ``vx`` and ``vy`` get 1/sqrt(2) of the room of ``x`` and ``y``). The base's rotation during the step moves it by a
      further ``O(dt^2 |w| |v|)``, not bounded. A translation joint's velocity is ``d[x y z]/dt``
      itself: exact;
    * **orientations** (the free flyer's and planar joint's angular velocity, spherical joints,
      continuous joints): unbounded.

    Limits of +-DBL_MAX (pinocchio's default "none") count as none. Outside a limit the box
    moves the joint back towards its range (any speed the other limits allow) and never further
    out. Note that example-robot-data gives every free flyer the limits [-1, 1] (a sampling
    range, for ``pin.randomConfiguration``; Talos's base starts at z = 1.02 m, outside it):
    for such a model pass ``bound_translations=False`` or set the model's limits first.

    Parameters
    ----------
    model:
        The Pinocchio model.
    margin:
        Keep this far (rad or m) inside the position limits, >= 0.
    bound_translations:
        Bound the translations of free-flyer, planar and translation joints (default) or leave
        them unbounded, as orientations are.

    Attributes
    ----------
    q_min, q_max:
        Per velocity coordinate (nv,), after the margin: rad or m, ``-inf``/``inf`` where
        unbounded. For a free flyer's or planar joint's linear coordinates: the limits of its
        ``x, y (, z)`` in the parent frame, which its local velocity moves through ``R``.
    """

    name = "position"

    @checked_arguments
    def __init__(
        self, model: pin.Model, margin: float = 0.0, bound_translations: bool = True
    ) -> None:
        margin = as_nonnegative(margin, "margin")
        self._q_index, self._bounded = scalar_joint_indices(model)
        self._translations = translation_joints(model) if bound_translations else []
        for joint in self._translations:
            self._q_index[joint.v_first : joint.v_first + joint.size] = np.arange(
                joint.q_first, joint.q_first + joint.size
            )
        q_lower = _finite_or_infinite(np.array(model.lowerPositionLimit, dtype=float))
        q_upper = _finite_or_infinite(np.array(model.upperPositionLimit, dtype=float))
        lower = q_lower[self._q_index] + margin
        upper = q_upper[self._q_index] - margin
        translated = np.zeros(model.nv, dtype=bool)
        for joint in self._translations:
            translated[joint.v_first : joint.v_first + joint.size] = True
        self._scalar = self._bounded.copy()
        self._bounded = self._bounded | translated
        self.q_min = np.where(self._bounded, lower, -np.inf)
        self.q_max = np.where(self._bounded, upper, np.inf)
        empty = np.flatnonzero(self.q_min > self.q_max)
        if empty.size:
            raise InvalidArgumentError(
                f"margin {margin} leaves an empty position range for velocity coordinates "
                f"{empty.tolist()}: it must be at most half of each joint's range"
            )
        self.q_min.setflags(write=False)
        self.q_max.setflags(write=False)
        # The position row sees the translations as unbounded; the box row after it bounds them.
        self._scalar_min = np.where(self._scalar, self.q_min, -np.inf)
        self._scalar_max = np.where(self._scalar, self.q_max, np.inf)

    def table_rows(self) -> tuple[TableRow, ...]:
        """A position row: ``(q_min - q) / dt <= q_dot <= (q_max - q) / dt`` on the scalar
        joints (nv,); with translations, a box row after it that :meth:`fill` writes."""
        position = TableRow(
            LimitKind.POSITION,
            np.concatenate([self._q_index.astype(np.float64), self._scalar_min, self._scalar_max]),
        )
        if not self._translations:
            return (position,)
        nv = self._q_index.shape[0]
        unbounded = np.concatenate([np.full(nv, -np.inf), np.full(nv, np.inf)])
        return position, TableRow(LimitKind.BOX, unbounded, filled=True)

    def fill(
        self,
        config: Configuration,
        dt: float,
        history: CommandHistory,
        blocks: Sequence[NDArray[np.float64]],
    ) -> None:
        """The box of :func:`translation_box` on the translations' velocity coordinates, into
        the box row's block (the other coordinates stay unbounded)."""
        q = config.q
        nv = self._q_index.shape[0]
        lower, upper = blocks[1][:nv], blocks[1][nv:]
        for joint in self._translations:
            v = slice(joint.v_first, joint.v_first + joint.size)
            position = q[joint.q_first : joint.q_first + joint.size]
            lower[v], upper[v] = translation_box(
                joint_rotation(joint, q),
                (self.q_min[v] - position) / dt,
                (self.q_max[v] - position) / dt,
            )

    def joint_positions(self, q: ArrayLike) -> NDArray[np.float64]:
        """The position of every velocity coordinate's joint (nv,), rad or m: for a
        translation's coordinates its ``x, y (, z)``; 0 where unbounded."""
        q_arr = as_finite_vector(q, None, "q")
        return np.where(self._bounded, q_arr[self._q_index], 0.0)

    def violation(self, q: ArrayLike) -> float:
        """Largest distance (rad or m) by which ``q`` (nq,) is outside the limits (0 inside)."""
        return float(self.violations(as_finite_vector(q, None, "q")[None, :])[0])

    def violations(self, q_log: ArrayLike) -> NDArray[np.float64]:
        """:meth:`violation` of every row of ``q_log`` (T, nq) at once, shape (T,)."""
        log = np.asarray(q_log, dtype=float)
        if log.ndim != 2 or not np.isfinite(log).all():
            raise InvalidArgumentError(
                f"q_log must be a finite (T, nq) array, got shape {log.shape}"
            )
        position = np.where(self._bounded, log[:, self._q_index], 0.0)
        excess = np.maximum(self.q_min - position, position - self.q_max)
        return np.maximum(0.0, np.max(excess, axis=1, initial=0.0))
