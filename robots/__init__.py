"""Robot models built for the demos: the dual-arm Panda with its paddle, and the Panda's limits."""

from .dual_panda import DualPanda, converge_home, load_dual_panda
from .panda_limits import (
    PANDA_JOINT_LIMITS,
    JointLimit,
    panda_joint_limits,
    panda_motion_limit,
)

__all__ = [
    "PANDA_JOINT_LIMITS",
    "DualPanda",
    "JointLimit",
    "converge_home",
    "load_dual_panda",
    "panda_joint_limits",
    "panda_motion_limit",
]
