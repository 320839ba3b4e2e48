"""A robot's published joint limits as data, mapped onto a model's velocity coordinates by joint
name: the way to give :class:`~wbc.MotionLimit` (or :func:`~wbc.check_commands`) the limits its
maker publishes (``docs/your-robot.md``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..arguments import checked_dataclass
from ..exceptions import InvalidArgumentError
from .joint_names import table_rows
from .kinematic import KinematicLimits
from .motion import MotionLimit


@checked_dataclass
@dataclass(frozen=True)
class JointLimit:
    """One joint's published limits: position range (rad) and the largest speed (rad/s, finite),
    acceleration (rad/s^2) and jerk (rad/s^3), each symmetric and > 0; ``inf`` for an
    acceleration or jerk the maker does not publish (a :class:`~wbc.MotionLimit` needs them)."""

    name: str
    q_min: float
    q_max: float
    velocity: float
    acceleration: float
    jerk: float

    def __post_init__(self) -> None:
        rates = (self.velocity, self.acceleration, self.jerk)
        if not all(isinstance(v, (int, float)) and v > 0.0 for v in rates) or not math.isfinite(
            self.velocity
        ):
            raise InvalidArgumentError(
                f"joint {self.name!r}: velocity must be finite and > 0, acceleration and jerk "
                f"> 0 (inf: not published), got {rates}"
            )
        if not (self.q_min < self.q_max) or math.isnan(self.q_min) or math.isnan(self.q_max):
            raise InvalidArgumentError(
                f"joint {self.name!r}: q_min < q_max needed (infinite: no limit), got "
                f"({self.q_min}, {self.q_max})"
            )


def published_limits(
    model: pin.Model,
    table: Sequence[JointLimit],
    prefixes: Sequence[str] = (),
    robot: str = "robot",
) -> KinematicLimits:
    """The limits of ``table`` per velocity coordinate of ``model`` (nv,), found by joint name
    (:func:`table_rows`)."""
    rows = table_rows(model, [joint.name for joint in table], prefixes, robot)
    values = np.array(
        [[table[k].q_min, table[k].q_max, table[k].velocity, table[k].acceleration,
          table[k].jerk] for k in rows]
    ).reshape(model.nv, 5).T  # fmt: skip
    return KinematicLimits.of(*values)


def published_motion_limit(
    model: pin.Model,
    table: Sequence[JointLimit],
    prefixes: Sequence[str] = (),
    robot: str = "robot",
    **margins: float,
) -> MotionLimit:
    """A :class:`~wbc.MotionLimit` with :func:`published_limits` (``margins``: its
    ``position_margin`` and ``rate_margin``)."""
    return MotionLimit.from_limits(
        model, published_limits(model, table, prefixes, robot), None, **margins
    )
