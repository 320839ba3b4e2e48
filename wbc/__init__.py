"""wbc: strict-priority whole-body control on Pinocchio.

A :class:`Configuration` runs the kinematics once per tick; tasks read errors and Jacobians from
it; a :class:`Controller` solves an ordered list of :class:`Level` objects either as a
lexicographic sequence of ProxQP problems (:func:`solve_lexicographic`) or with the damped
null-space method (:func:`solve_nullspace`).
"""

from .configuration import Configuration
from .controller import SOLVERS, Controller, Level, TickResult, TickTimings
from .exceptions import (
    InvalidArgumentError,
    SolverError,
    UnknownNameError,
    ViewerError,
    WbcError,
)
from .lexicographic import (
    LevelReport,
    LexicographicResult,
    LexicographicSolver,
    solve_lexicographic,
)
from .limits import (
    CommandHistory,
    KinematicLimits,
    Limit,
    MotionLimit,
    PositionLimit,
    VelocityBounds,
    VelocityLimit,
    check_commands,
    default_limits,
)
from .nullspace import damped_pseudo_inverse, solve_nullspace
from .tasks import NormalTask, PositionTask, PostureTask, RelativePoseTask, Task, TaskRows

__all__ = [
    "SOLVERS",
    "CommandHistory",
    "Configuration",
    "Controller",
    "InvalidArgumentError",
    "KinematicLimits",
    "Level",
    "LevelReport",
    "LexicographicResult",
    "LexicographicSolver",
    "Limit",
    "MotionLimit",
    "NormalTask",
    "PositionLimit",
    "PositionTask",
    "PostureTask",
    "RelativePoseTask",
    "SolverError",
    "Task",
    "TaskRows",
    "TickResult",
    "TickTimings",
    "UnknownNameError",
    "VelocityBounds",
    "VelocityLimit",
    "ViewerError",
    "WbcError",
    "check_commands",
    "damped_pseudo_inverse",
    "default_limits",
    "solve_lexicographic",
    "solve_nullspace",
]
