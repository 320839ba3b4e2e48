"""``python -m tests.fr3_setter ARGS``: ``experiments.set_ball`` with the FR3's published table
(:data:`wbc.limits.FR3`, on the dual Panda model's joint names) as the setter's motion limit.

A stand-in for the ``fer`` branch's ``--robot-model fr3`` (the setter's limits follow the robot
model there), so that the pair tests command what an FR3 accepts before that branch lands;
delete it with the merge and call ``experiments.set_ball --robot-model fr3`` instead.
"""

from __future__ import annotations

import sys

import pinocchio as pin

from experiments import set_ball
from experiments.setter import setter as setter_module
from robots.panda_limits import DUAL_PANDA_PREFIXES, PANDA_RATE_MARGIN
from wbc import MotionLimit
from wbc.limits import FR3, PublishedTable
from wbc.limits.published import JointLimit

FR3_ON_PANDA_NAMES = PublishedTable(
    robot="FR3", source=FR3.source, url=FR3.url,
    joints=tuple(
        JointLimit(j.name.replace("fr3_", "panda_"), j.q_min, j.q_max, j.velocity,
                   j.acceleration, j.jerk)
        for j in FR3.joints
    ),
)  # fmt: skip


def fr3_motion_limit(
    model: pin.Model, rate_margin: float = PANDA_RATE_MARGIN, position_margin: float = 1e-6
) -> MotionLimit:
    """The FR3's table as a :class:`~wbc.MotionLimit` on the dual Panda model."""
    return FR3_ON_PANDA_NAMES.motion_limit(
        model, DUAL_PANDA_PREFIXES, rate_margin=rate_margin, position_margin=position_margin
    )


if __name__ == "__main__":
    setter_module.panda_motion_limit = fr3_motion_limit  # type: ignore[assignment]
    sys.exit(set_ball.main())
