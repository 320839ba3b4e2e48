"""wbc: strict-priority whole-body control on Pinocchio.

A :class:`Configuration` runs the kinematics once per tick; tasks read errors and Jacobians from
it; :class:`Limit` objects bound the next joint-velocity command; a :class:`Controller` solves an
ordered list of :class:`Level` objects either as a lexicographic sequence of ProxQP problems
(:func:`solve_lexicographic`) or with the damped null-space method (:func:`solve_nullspace`).
"""

from . import first_run
from .checks import check_commands
from .configuration import Configuration
from .constraints import CollisionAvoidance, InequalityConstraint
from .controller import SOLVERS, Controller
from .exceptions import (
    ArgumentError,
    IgnoredOverrideError,
    InvalidArgumentError,
    ModelMismatchError,
    NonFiniteTaskError,
    OutputPathError,
    SolverError,
    TaskShapeError,
    UnknownNameError,
    ViewerError,
    WbcError,
)
from .limits import (
    Box,
    CommandHistory,
    KinematicLimits,
    Limit,
    MotionLimit,
    PositionLimit,
    VelocityBounds,
    VelocityLimit,
    default_limits,
)
from .solver import (
    LevelReport,
    LevelStatus,
    LexicographicResult,
    LexicographicSolver,
    StackedLevels,
    damped_pseudo_inverse,
    solve_lexicographic,
    solve_nullspace,
)
from .stack import Level
from .tasks import (
    ComTask,
    DampingTask,
    FrameTask,
    NormalTask,
    OrientationTask,
    PositionTask,
    PostureTask,
    RelativePoseTask,
    Task,
    TaskRows,
)
from .tick_results import Fallback, TickResult, TickTimings, VelocityController

first_run.install()  # one line on stderr while numba compiles the kernels (a cold cache)

__all__ = [
    "SOLVERS",
    "ArgumentError",
    "Box",
    "CollisionAvoidance",
    "ComTask",
    "CommandHistory",
    "Configuration",
    "Controller",
    "DampingTask",
    "Fallback",
    "FrameTask",
    "IgnoredOverrideError",
    "InequalityConstraint",
    "InvalidArgumentError",
    "KinematicLimits",
    "Level",
    "LevelReport",
    "LevelStatus",
    "LexicographicResult",
    "LexicographicSolver",
    "Limit",
    "ModelMismatchError",
    "MotionLimit",
    "NonFiniteTaskError",
    "NormalTask",
    "OrientationTask",
    "OutputPathError",
    "PositionLimit",
    "PositionTask",
    "PostureTask",
    "RelativePoseTask",
    "SolverError",
    "StackedLevels",
    "Task",
    "TaskRows",
    "TaskShapeError",
    "TickResult",
    "TickTimings",
    "UnknownNameError",
    "VelocityBounds",
    "VelocityController",
    "VelocityLimit",
    "ViewerError",
    "WbcError",
    "check_commands",
    "damped_pseudo_inverse",
    "default_limits",
    "solve_lexicographic",
    "solve_nullspace",
]
