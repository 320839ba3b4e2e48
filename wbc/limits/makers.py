"""The joint limits robot makers publish, as :class:`PublishedTable` data with their source.

Each table maps onto a model by joint name through :func:`~wbc.limits.published_limits`:
``PANDA.limits(model)`` or ``PANDA.motion_limit(model)`` for a Pinocchio model whose joints
carry the maker's names (optionally behind prefixes, e.g. ``("left_", "right_")``). Units:
positions rad, velocity rad/s, acceleration rad/s^2, jerk rad/s^3; ``inf`` where the maker
publishes no value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import pinocchio as pin

from ..arguments import checked_dataclass
from ..exceptions import InvalidArgumentError
from .envelope import EnvelopeJoint, VelocityEnvelope, published_envelope
from .kinematic import KinematicLimits
from .motion import MotionLimit
from .published import JointLimit, published_limits


@checked_dataclass
@dataclass(frozen=True)
class PublishedTable:
    """A robot's published joint limits: ``joints`` (one :class:`JointLimit` per joint, by the
    joint names of the robot's usual URDF) and where they come from (``source``, ``url``)."""

    robot: str
    source: str
    url: str
    joints: tuple[JointLimit, ...]
    #: The position-based velocity envelope, by the same joint names (empty: none published).
    envelope: tuple[EnvelopeJoint, ...] = ()
    #: Where the envelope comes from ("" without one).
    envelope_source: str = ""

    def renamed(self, old_prefix: str, new_prefix: str) -> PublishedTable:
        """The same table with every joint name's ``old_prefix`` replaced by ``new_prefix``
        (e.g. an FR3's limits on a model whose joints carry a Panda's names, ``fr3_`` ->
        ``panda_``: the two arms share their kinematics)."""

        def name(old: str) -> str:
            if not old.startswith(old_prefix):
                raise InvalidArgumentError(f"joint {old!r} does not start with {old_prefix!r}")
            return new_prefix + old.removeprefix(old_prefix)

        return replace(
            self,
            joints=tuple(replace(joint, name=name(joint.name)) for joint in self.joints),
            envelope=tuple(replace(joint, name=name(joint.name)) for joint in self.envelope),
        )

    def limits(self, model: pin.Model, prefixes: Sequence[str] = ()) -> KinematicLimits:
        """The table per velocity coordinate of ``model`` (nv,), by joint name (after removing
        each of ``prefixes``); every joint of ``model`` must be in the table."""
        return published_limits(model, self.joints, prefixes, self.robot)

    def velocity_envelope(
        self, model: pin.Model, prefixes: Sequence[str] = ()
    ) -> VelocityEnvelope | None:
        """The envelope per velocity coordinate of ``model`` (nv,), by joint name; None when the
        table has none."""
        if not self.envelope:
            return None
        return published_envelope(model, self.envelope, prefixes, self.robot)

    def motion_limit(
        self, model: pin.Model, prefixes: Sequence[str] = (), **margins: float
    ) -> MotionLimit:
        """A :class:`~wbc.MotionLimit` on the table (``margins``: its ``position_margin`` and
        ``rate_margin``), with the table's velocity envelope when it has one. Needs published
        acceleration and jerk limits for every joint."""
        missing = [j.name for j in self.joints if math.isinf(j.acceleration + j.jerk)]
        if missing:
            raise InvalidArgumentError(
                f"the {self.robot} table ({self.source}) publishes no acceleration or jerk limit "
                f"for {missing}: use limits() with VelocityLimit/PositionLimit, or build a "
                f"MotionLimit with your own acceleration_limit and jerk_limit"
            )
        return MotionLimit.from_limits(
            model, self.limits(model, prefixes), self.velocity_envelope(model, prefixes), **margins
        )


def _franka(
    prefix: str, rows: Sequence[tuple[float, float, float, float, float]]
) -> tuple[JointLimit, ...]:
    return tuple(JointLimit(f"{prefix}_joint{k}", *row) for k, row in enumerate(rows, start=1))


#: Franka Emika Panda (FER), arm joints 1-7 (``panda_joint1`` ... ``panda_joint7``).
PANDA = PublishedTable(
    robot="Panda",
    source='Franka Control Interface documentation, "Robot and interface specifications", '
    '"Limits for Panda", joint space',
    url="https://frankaemika.github.io/docs/control_parameters.html",
    joints=_franka("panda", [
        (-2.8973, 2.8973, 2.175, 15.0, 7500.0),
        (-1.7628, 1.7628, 2.175, 7.5, 3750.0),
        (-2.8973, 2.8973, 2.175, 10.0, 5000.0),
        (-3.0718, -0.0698, 2.175, 12.5, 6250.0),
        (-2.8973, 2.8973, 2.61, 15.0, 7500.0),
        (-0.0175, 3.7525, 2.61, 20.0, 10000.0),
        (-2.8973, 2.8973, 2.61, 20.0, 10000.0),
    ]),
)  # fmt: skip

#: Franka Research 3, arm joints 1-7 (``fr3_joint1`` ... ``fr3_joint7``, franka_description).
#: Joint space as published (FCI docs ``control-parameters-joint-fr3.csv``; acceleration and
#: jerk also libfranka ``rate_limiting.h``, ``kMaxJointAcceleration`` / ``kMaxJointJerk``, less
#: its 1e-3 margin). The position-based velocity envelope: the robot's own URDF (libfranka
#: ``test/fr3.urdf``: ``<limit lower upper>`` and ``<position_based_velocity_limits>``, read by
#: ``JointVelocityLimitsConfig``, ``joint_velocity_limits.h``), the same numbers the deprecated
#: ``computeUpperLimitsJointVelocity`` / ``computeLowerLimitsJointVelocity`` hard-code
#: (``rate_limiting.h``, with ``2 deceleration`` folded in: 12.0, 5.17, 7.0, 8.0, 34.0, 11.0,
#: 34.0). Its reference positions lie just outside the published ranges; where the envelope
#: reaches 0 (``q_upper - offset^2 / (2 deceleration)``) it is inside them for joints 1, 4, 6.
FR3 = PublishedTable(
    robot="FR3",
    source='Franka Control Interface documentation, "Robot and interface specifications", '
    '"Limits for Franka Research 3", joint space (control-parameters-joint-fr3.csv)',
    url="https://frankaemika.github.io/docs/control_parameters.html#limits-for-franka-research-3",
    joints=_franka("fr3", [
        (-2.7437, 2.7437, 2.62, 10.0, 5000.0),
        (-1.7837, 1.7837, 2.62, 10.0, 5000.0),
        (-2.9007, 2.9007, 2.62, 10.0, 5000.0),
        (-3.0421, -0.1518, 2.62, 10.0, 5000.0),
        (-2.8065, 2.8065, 5.26, 10.0, 5000.0),
        (0.5445, 4.5169, 4.18, 10.0, 5000.0),
        (-3.0159, 3.0159, 5.26, 10.0, 5000.0),
    ]),
    envelope=tuple(
        EnvelopeJoint(f"fr3_joint{k}", *row) for k, row in enumerate([
            # q_lower, q_upper (rad), velocity_offset (rad/s), deceleration (rad/s^2)
            (-2.7501, 2.7501, 0.30, 6.0),
            (-1.7918, 1.7918, 0.20, 2.585),
            (-2.9065, 2.9065, 0.20, 3.5),
            (-3.0481, -0.1458, 0.30, 4.0),
            (-2.8101, 2.8101, 0.35, 17.0),
            (0.54092, 4.5205, 0.35, 5.5),
            (-3.0196, 3.0196, 0.35, 17.0),
        ], start=1)
    ),
    envelope_source="libfranka 0.21: test/fr3.urdf (<position_based_velocity_limits>, <limit>), "
    "joint_velocity_limits.h; rate_limiting.h computeUpperLimitsJointVelocity",
)  # fmt: skip

_UR_RANGE, _UR_SPEED = math.radians(360.0), math.radians(180.0)

#: Universal Robots UR5e, joints by the names of UR's URDF (``shoulder_pan_joint`` ...
#: ``wrist_3_joint``): every joint +-360 deg at up to 180 deg/s. UR publishes no joint
#: acceleration or jerk limit there (``inf``).
UR5E = PublishedTable(
    robot="UR5e",
    source='Universal Robots, "UR5e Technical specifications", joint ranges and speeds',
    url="https://www.universal-robots.com/products/ur5e/",
    joints=tuple(
        JointLimit(name, -_UR_RANGE, _UR_RANGE, _UR_SPEED, math.inf, math.inf)
        for name in ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                     "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
    ),
)  # fmt: skip
