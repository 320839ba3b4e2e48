"""Robot models built for the demos: the dual-arm Panda with its paddle, its collision model,
the Panda's limits, and RobCo's published drive limits."""

from .collision import (
    FR3_GEOMETRY_ALLOWANCE,
    FR3_SELF_COLLISION_MARGIN,
    add_obstacle,
    fr3_self_pairs,
    setter_collision_avoidance,
    setter_collision_model,
)
from .dual_panda import DualPanda, converge_home, load_dual_panda
from .panda_limits import (
    FRANKA_TABLES,
    PANDA_JOINT_LIMITS,
    PANDA_RATE_MARGIN,
    JointLimit,
    franka_motion_limit,
    panda_joint_limits,
    panda_motion_limit,
)
from .robco_limits import robco_joint_table, robco_motion_limit

__all__ = [
    "FR3_GEOMETRY_ALLOWANCE",
    "FR3_SELF_COLLISION_MARGIN",
    "FRANKA_TABLES",
    "PANDA_JOINT_LIMITS",
    "PANDA_RATE_MARGIN",
    "DualPanda",
    "JointLimit",
    "add_obstacle",
    "converge_home",
    "fr3_self_pairs",
    "franka_motion_limit",
    "load_dual_panda",
    "panda_joint_limits",
    "panda_motion_limit",
    "robco_joint_table",
    "robco_motion_limit",
    "setter_collision_avoidance",
    "setter_collision_model",
]
