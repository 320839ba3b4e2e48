"""The task library: one task per module, all following :class:`~wbc.tasks.task.Task`."""

from .normal import NormalTask
from .position import PositionTask
from .posture import PostureTask
from .relative_pose import RelativePoseTask
from .rows import TaskRows
from .task import Task

__all__ = ["NormalTask", "PositionTask", "PostureTask", "RelativePoseTask", "Task", "TaskRows"]
