"""The task library: one task per module, all following :class:`~wbc.tasks.task.Task`."""

from .com import ComTask
from .damping import DampingTask
from .frame import FrameTask
from .normal import NormalTask
from .orientation import OrientationTask
from .position import PositionTask
from .posture import PostureTask
from .relative_pose import RelativePoseTask
from .rows import TaskRows
from .task import Task

__all__ = [
    "ComTask",
    "DampingTask",
    "FrameTask",
    "NormalTask",
    "OrientationTask",
    "PositionTask",
    "PostureTask",
    "RelativePoseTask",
    "Task",
    "TaskRows",
]
