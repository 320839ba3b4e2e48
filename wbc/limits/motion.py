"""Joint position, velocity, acceleration and jerk limits with braking: a viable box per tick.

The admitted set (per joint, for a fixed ``dt``; limits already shrunk by the margins): a state
``(p, v, a)`` -- position, last command, its backward difference -- is admitted when

* ``|a| <= A``;
* ``v + dt R(a) <= V`` and ``v - dt R(-a) >= -V``, with ``R(a) = sum_{k>=1} max(a - k J dt, 0)``
  (the velocity still gained while the acceleration is ramped to 0 at the jerk limit);
* ``p + E(v, a) <= q_max`` and ``p - E(-v, -a) >= q_min``, with ``E`` the largest further
  displacement under the hardest braking (acceleration lowered by ``J dt`` per tick to ``-A``).

Every condition is necessary for any limit-respecting future, each is nondecreasing along the
next command ``u`` (next state ``(p + u dt, u, (u - v) / dt)``), so each cuts the command's
acceleration/jerk interval at one end: the box is an interval. It is never empty from an
admitted state, and every command in it leads to an admitted state (controlled invariance):
the admitted set is the discrete-time viability kernel of the limits. ``docs/panda-limits.md``
has the proof and the conditions on the limits it needs (checked here at construction).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from ..validation import as_finite_vector, as_nonnegative, as_positive
from .boxes import LimitKind
from .envelope import VelocityEnvelope
from .kinematic import KinematicLimits
from .limit import CommandHistory
from .position import scalar_joint_indices
from .table import TableRow, TabulatedLimit
from .viability import braking_commands, state_excess

if TYPE_CHECKING:  # wbc.checks imports the limits package: imported where it is called
    from ..checks.commands import CommandCheck


def _per_coordinate(value: ArrayLike, nv: int, name: str, allow_inf: bool) -> NDArray[np.float64]:
    """``value`` as rates (nv,), every entry > 0 (``inf`` only when ``allow_inf``)."""
    array = np.array(value, dtype=float)
    if (
        array.shape != (nv,)
        or not np.all(array > 0.0)
        or not (allow_inf or np.isfinite(array).all())
    ):
        kind = "> 0 (inf: no limit)" if allow_inf else "finite and > 0"
        raise InvalidArgumentError(
            f"{name} must have shape ({nv},) with every entry {kind}, got shape {array.shape}: "
            f"{array}"
        )
    return array


def _positions(
    given: ArrayLike | None, default: NDArray[np.float64], name: str
) -> NDArray[np.float64]:
    """``given`` as positions (nv,) without NaN (infinite: no limit); ``default`` if None."""
    if given is None:
        return default
    array = np.array(given, dtype=float)
    if array.shape != default.shape or np.any(np.isnan(array)):
        raise InvalidArgumentError(
            f"{name} must have shape {default.shape} without NaN, got {array.shape}: {array}"
        )
    return array


def stopping_distance_bound(
    velocity: NDArray[np.float64], acceleration: NDArray[np.float64], jerk: NDArray[np.float64]
) -> NDArray[np.float64]:
    """A bound (rad, any ``dt``) on the hardest braking's displacement from any state within
    the velocity and acceleration limits: ``w^2 / (2 A) + 2 A w / J``, ``w = V + A^2 / (2 J)``."""
    peak = velocity + acceleration**2 / (2.0 * jerk)
    return peak**2 / (2.0 * acceleration) + 2.0 * acceleration * peak / jerk


class MotionLimit(TabulatedLimit):
    """Position, velocity, acceleration and jerk limits with braking-aware positions.

    The box of a tick keeps the next state in the admitted set (module docstring); it replaces
    :class:`~wbc.limits.VelocityLimit` and :class:`~wbc.limits.PositionLimit`, and should be the
    controller's first limit (an earlier limit winning over it could leave the admitted set).
    ``dt`` must stay the same during a motion (the admitted set depends on it).

    Parameters
    ----------
    model:
        The Pinocchio model; positions come from its scalar joints (others are unbounded).
    acceleration_limit, jerk_limit:
        Per velocity coordinate (nv,), rad/s^2 and rad/s^3, finite and > 0.
    velocity_limit:
        (nv,) rad/s, > 0 (``inf``: none); the model's ``velocityLimit`` by default.
    position_lower, position_upper:
        (nv,) rad, per velocity coordinate (``-inf``/``inf``: none); the model's by default.
    position_margin:
        Keep this far (rad, >= 0) inside the position limits.
    rate_margin:
        Shrink the velocity, acceleration and jerk limits by this fraction (in [0, 0.5)), so
        that round-off never reaches the robot's limits.
    envelope:
        A position-based velocity envelope (:class:`~wbc.limits.VelocityEnvelope`, (nv,), an
        FR3's), shrunk by the same margins; every command then stays under it at the position
        it leads to, for ever (``docs/panda-limits.md``). None: no envelope.
    """

    name = "motion"

    @checked_arguments
    def __init__(
        self,
        model: pin.Model,
        acceleration_limit: ArrayLike,
        jerk_limit: ArrayLike,
        velocity_limit: ArrayLike | None = None,
        position_lower: ArrayLike | None = None,
        position_upper: ArrayLike | None = None,
        position_margin: float = 1e-6,
        rate_margin: float = 1e-6,
        envelope: VelocityEnvelope | None = None,
    ) -> None:
        nv = model.nv
        self._q_index, scalar = scalar_joint_indices(model)
        if velocity_limit is None:
            velocity = np.array(model.velocityLimit, dtype=float)
            velocity[velocity <= 0.0] = np.inf
        else:
            velocity = _per_coordinate(velocity_limit, nv, "velocity_limit", allow_inf=True)
        acceleration = _per_coordinate(acceleration_limit, nv, "acceleration_limit", False)
        jerk = _per_coordinate(jerk_limit, nv, "jerk_limit", allow_inf=False)
        model_lower = np.array(model.lowerPositionLimit, dtype=float)[self._q_index]
        model_upper = np.array(model.upperPositionLimit, dtype=float)[self._q_index]
        lower = _positions(position_lower, np.where(scalar, model_lower, -np.inf), "position_lower")
        upper = _positions(position_upper, np.where(scalar, model_upper, np.inf), "position_upper")
        self.limits = KinematicLimits.of(lower, upper, velocity, acceleration, jerk)
        margin = as_nonnegative(position_margin, "position_margin")
        rate = as_nonnegative(rate_margin, "rate_margin")
        if rate >= 0.5:
            raise InvalidArgumentError(f"rate_margin must be in [0, 0.5), got {rate_margin}")
        self._q_min = self.limits.q_min + margin
        self._q_max = self.limits.q_max - margin
        self._v_max = self.limits.velocity * (1.0 - rate)
        self._a_max = self.limits.acceleration * (1.0 - rate)
        self._j_max = self.limits.jerk * (1.0 - rate)
        if envelope is not None and envelope.size != nv:
            raise InvalidArgumentError(f"envelope must have {nv} coordinates, got {envelope.size}")
        #: The envelope as given (None: none).
        self.envelope = envelope
        shrunk = VelocityEnvelope.none(nv) if envelope is None else envelope.shrunk(rate, margin)
        self._envelope = shrunk.as_rows()
        self._validate()

    @classmethod
    def from_limits(
        cls,
        model: pin.Model,
        limits: KinematicLimits,
        envelope: VelocityEnvelope | None = None,
        **margins: float,
    ) -> MotionLimit:
        """The limit for ``limits`` given per velocity coordinate (nv,) (e.g. a robot's data),
        with an optional velocity ``envelope``."""
        return cls(
            model, limits.acceleration, limits.jerk, limits.velocity, limits.q_min, limits.q_max,
            envelope=envelope, **margins,
        )  # fmt: skip

    def _validate(self) -> None:
        """The conditions the viability proof needs (docs/panda-limits.md)."""
        bounded = np.isfinite(self._q_min) | np.isfinite(self._q_max)
        unlimited = np.flatnonzero(bounded & ~np.isfinite(self._v_max))
        if unlimited.size:
            raise InvalidArgumentError(
                f"velocity coordinates {unlimited.tolist()} have position limits but no velocity "
                f"limit: braking before a position limit needs a finite velocity limit"
            )
        slow = np.flatnonzero(self._v_max <= self._a_max**2 / self._j_max)
        if slow.size:
            raise InvalidArgumentError(
                f"velocity coordinates {slow.tolist()}: the velocity limit must exceed "
                f"acceleration^2 / jerk (the velocity change of a jerk-limited acceleration ramp)"
            )
        span = self._q_max - self._q_min
        needed = 2.0 * stopping_distance_bound(self._v_max, self._a_max, self._j_max)
        narrow = np.flatnonzero(np.isfinite(span) & ~(span > needed))
        if narrow.size:
            raise InvalidArgumentError(
                f"velocity coordinates {narrow.tolist()}: position range {span[narrow]} (after "
                f"the margin) must exceed twice the stopping distance {needed[narrow]} rad"
            )

    @property
    def admitted_limits(self) -> KinematicLimits:
        """The limits the admitted set is built on: ``limits`` shrunk by the margins (nv,)."""
        return KinematicLimits.of(self._q_min, self._q_max, self._v_max, self._a_max, self._j_max)

    @property
    def admitted_envelope(self) -> VelocityEnvelope | None:
        """The envelope the admitted set is built on: ``envelope`` shrunk by the margins."""
        if self.envelope is None:
            return None
        rows = self._envelope
        return VelocityEnvelope.of(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3])

    def table_rows(self) -> tuple[TableRow, ...]:
        """One motion row (:mod:`~wbc.limits.boxes`): the viable box (nv,) of a tick from the
        joint positions, the last command and its rate, under the admitted limits and envelope."""
        rows = self._envelope
        block = [self._q_index.astype(np.float64), self._q_min, self._q_max, self._v_max,
                 self._a_max, self._j_max, rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]]  # fmt: skip
        return (TableRow(LimitKind.MOTION, np.concatenate(block)),)

    def braking_command(
        self, config: Configuration, dt: float, history: CommandHistory, snap: float = 1e-12
    ) -> NDArray[np.float64]:
        """A command (nv,) in the box that brakes every joint towards rest as fast as the limits
        allow; issued every tick (and recorded in ``history``), it reaches exactly zero velocity
        and acceleration in finitely many ticks. ``snap`` (rad/s): a landing command this close
        to 0 is replaced by exactly 0 (even when round-off put the box ``snap`` away from 0)."""
        box = self.bounds(config, dt, history)
        return braking_commands(
            box.lower, box.upper, history.velocity, history.acceleration, dt, self._j_max, snap
        )

    def excess(
        self, q: ArrayLike, velocity: ArrayLike, acceleration: ArrayLike, dt: float
    ) -> NDArray[np.float64]:
        """Per velocity coordinate (nv,): how far ``(q, velocity, acceleration)`` is outside the
        admitted set, relative to ``1 + |limit|`` (<= 0: inside). ``q`` (nq,)."""
        nv = self._q_index.shape[0]
        return state_excess(
            as_finite_vector(q, None, "q"), self._q_index,
            as_finite_vector(velocity, nv, "velocity"),
            as_finite_vector(acceleration, nv, "acceleration"), as_positive(dt, "dt"),
            self._q_min, self._q_max, self._v_max, self._a_max, self._j_max, self._envelope,
        )  # fmt: skip

    def admits(
        self,
        q: ArrayLike,
        velocity: ArrayLike,
        acceleration: ArrayLike,
        dt: float,
        tolerance: float = 1e-12,
    ) -> bool:
        """Whether the state is in the admitted set (up to ``tolerance``, relative)."""
        return bool(np.all(self.excess(q, velocity, acceleration, dt) <= tolerance))

    def check(
        self, q_dot: ArrayLike, dt: float, positions: ArrayLike | None = None
    ) -> CommandCheck:
        """:func:`~wbc.checks.check_commands` against the nominal limits (no margins),
        and the nominal envelope when there is one (with ``positions``)."""
        from ..checks.commands import check_commands  # the offline checker, on the limits

        return check_commands(q_dot, dt, self.limits, positions, envelope=self.envelope)
