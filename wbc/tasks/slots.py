"""A stack's tasks as a slot table, assembled into the stacked rows by one compiled kernel.

:class:`SlotTable` holds, built once per controller:

* the **table** (tasks, :data:`TABLE_COLUMNS`) int64, one row per distinct task: its
  :class:`SlotOp`, its first row and row count in the scratch rows, the offset of its parameter
  block in :attr:`SlotTable.parameters`, its frames and their parent joints;
* the **row map** (m, 2) int64, one row per stacked row (the *rows-of* op: a
  :class:`~wbc.tasks.rows.TaskRows` keeps some rows of its parent, a task in two levels gives
  its rows twice): the scratch row it copies and the index of its weight in the parameters;
* the **parameters**: every task's block (:class:`~wbc.tasks.task.BuiltInTask`), copied
  into it each tick (:meth:`SlotTable.gather`), so a task shared by two
  controllers keeps one block; a user's task has a block of its gain and weights here.

:func:`assemble_rows` evaluates every built-in task's rows from its block (the formulas of
:mod:`wbc.tasks.formulas`, the very functions the tasks' own methods call) into the scratch
rows, then writes each stacked row, weighted. A *prepared* task (a user's task, a subclass of a
built-in one, the centre of mass, a posture on a model with non-vector joints) is Python's: the
stack's pre-pass writes its rows into the scratch rows before the kernel runs.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import IntEnum
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..configuration import Configuration
from .damping import DampingTask
from .formulas import (
    frame_terms,
    normal_terms,
    orientation_terms,
    position_terms,
    posture_error,
    posture_velocity,
    relative_pose_terms,
)
from .frame import FrameTask
from .normal import NormalTask
from .orientation import OrientationTask
from .position import PositionTask
from .posture import PostureTask
from .relative_pose import RelativePoseTask
from .task import BuiltInTask, Task


class SlotOp(IntEnum):
    """How :func:`assemble_rows` computes a task's rows."""

    #: Python's: the pre-pass writes the rows (``compute_rows``).
    PREPARED = 0
    POSITION = 1
    ORIENTATION = 2
    FRAME = 3
    RELATIVE_POSE = 4
    NORMAL = 5
    #: ``J = I``, ``q_d - q`` (a model whose joints are all vector spaces).
    POSTURE = 6
    DAMPING = 7


#: Columns of the slot table.
OP, FIRST, ROWS, OFFSET, FRAME_A, FRAME_B, JOINT_A, JOINT_B = range(8)
TABLE_COLUMNS = 8

#: The op of each built-in class (exactly that class: a subclass is prepared).
OPS: dict[type, SlotOp] = {
    PositionTask: SlotOp.POSITION,
    OrientationTask: SlotOp.ORIENTATION,
    FrameTask: SlotOp.FRAME,
    RelativePoseTask: SlotOp.RELATIVE_POSE,
    NormalTask: SlotOp.NORMAL,
    PostureTask: SlotOp.POSTURE,
    DampingTask: SlotOp.DAMPING,
}


def op_of(task: Task) -> SlotOp:
    """The op that computes ``task``'s rows: its class's, or :attr:`SlotOp.PREPARED` (a user's
    task, a subclass of a built-in one, a posture over non-vector joints)."""
    op = OPS.get(type(task), SlotOp.PREPARED)
    if op is SlotOp.POSTURE and not task.vector_joints:  # type: ignore[attr-defined]
        return SlotOp.PREPARED
    return op


class SlotTable:
    """The slot table of stack items ``(task, rows)`` (rows None: all), in the order of the
    stacked rows (module docstring). Attributes ``table``, ``row_map``, ``parameters``, and
    the scratch rows ``jacobians`` (s, nv) and ``velocities`` (s,); ``prepared``: each prepared
    task with its first scratch row."""

    def __init__(
        self, items: Sequence[tuple[Task, NDArray[np.intp] | None]], config: Configuration
    ) -> None:
        tasks = list({id(task): task for task, _ in items}.values())
        blocks: list[NDArray[np.float64]] = []
        rows: list[list[int]] = []
        first: dict[int, tuple[int, int]] = {}  # task id: (scratch row, weight index)
        self.prepared: list[tuple[Task, int]] = []
        #: A user's tasks and their blocks here: the gain (unused) and the weights.
        self._user_blocks: list[tuple[Task, NDArray[np.float64]]] = []
        scratch = offset = 0
        for task in tasks:
            op = op_of(task)
            if isinstance(task, BuiltInTask):
                block = task.parameters
            else:
                block = np.zeros(1 + task.dimension)
                self._user_blocks.append((task, block))
            frames = [getattr(task, "frame_id", 0), getattr(task, "reference_frame_id", 0)]
            joints = [config.model.frames[frame].parentJoint for frame in frames]
            rows.append([int(op), scratch, task.dimension, offset, *frames, *joints])
            if op is SlotOp.PREPARED:
                self.prepared.append((task, scratch))
            first[id(task)] = (scratch, offset + BuiltInTask.WEIGHTS)
            blocks.append(block)
            scratch += task.dimension
            offset += block.shape[0]
        self.table = np.array(rows, dtype=np.int64).reshape(len(rows), TABLE_COLUMNS)
        mapped = []
        for task, kept in items:
            row, weight = first[id(task)]
            for i in range(task.dimension) if kept is None else kept.tolist():
                mapped.append((row + i, weight + i))
        self.row_map = np.array(mapped, dtype=np.int64).reshape(len(mapped), 2)
        self.parameters = np.zeros(offset)
        #: Each block and where it goes in :attr:`parameters` (first, end).
        self._spans: list[tuple[int, int, NDArray[np.float64]]] = []
        start = 0
        for block in blocks:
            self._spans.append((start, start + block.shape[0], block))
            start += block.shape[0]
        self._places = self._views()
        self.jacobians = np.zeros((scratch, config.nv))
        self.velocities = np.zeros(scratch)

    def _views(self) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Each block with its place in :attr:`parameters` (a view): what :meth:`gather`
        copies."""
        return [(self.parameters[first:end], block) for first, end, block in self._spans]

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without the views of :attr:`parameters` (a view would load as a copy that
        no longer writes into it; rebuilt on load)."""
        state = self.__dict__.copy()
        del state["_places"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._places = self._views()

    def gather(self) -> None:
        """Every block into :attr:`parameters` (a user's task's weights written first)."""
        for task, block in self._user_blocks:
            block[BuiltInTask.WEIGHTS :] = task.weight
        for place, block in self._places:  # slice copies: half np.concatenate(out=)'s cost
            place[...] = block


@njit(cache=True)
def assemble_rows(
    table: NDArray[np.int64], row_map: NDArray[np.int64], parameters: NDArray[np.float64],
    placements: NDArray[np.float64], joint_jacobians: NDArray[np.float64],
    supports: NDArray[np.bool_], q: NDArray[np.float64], jacobians: NDArray[np.float64],
    velocities: NDArray[np.float64], A: NDArray[np.float64], b: NDArray[np.float64],
) -> bool:  # fmt: skip
    """Every built-in task's Jacobian and desired velocity into the scratch rows
    ``jacobians`` (s, nv) and ``velocities`` (s,) (a prepared task's are there already), then
    each stacked row ``r`` of ``A`` (m, nv) and ``b`` (m,): its scratch row times its weight
    (``row_map``). ``placements`` (nframes, 12), ``joint_jacobians`` (6, nv), ``supports``
    (njoints, nv) and ``q`` (nq,) are the configuration's. Returns whether ``A`` and ``b`` are
    finite."""
    nv = jacobians.shape[1]
    for t in range(table.shape[0]):
        op, first, rows, offset = table[t, OP], table[t, FIRST], table[t, ROWS], table[t, OFFSET]
        if op == SlotOp.PREPARED:
            continue
        if op == SlotOp.POSTURE or op == SlotOp.DAMPING:
            jacobians[first : first + rows] = 0.0
            for i in range(rows):
                jacobians[first + i, i] = 1.0
            if op == SlotOp.POSTURE:
                error = posture_error(q, parameters, offset)
                velocities[first : first + rows] = posture_velocity(
                    error, parameters, offset, q.shape[0]
                )
            else:
                velocities[first : first + rows] = 0.0
            continue
        placement = placements[table[t, FRAME_A]]
        support = supports[table[t, JOINT_A]]
        if op == SlotOp.POSITION:
            jacobian, terms = position_terms(
                placement, joint_jacobians, support, parameters, offset
            )
        elif op == SlotOp.ORIENTATION:
            jacobian, terms = orientation_terms(
                placement, joint_jacobians, support, parameters, offset
            )
        elif op == SlotOp.FRAME:
            jacobian, terms = frame_terms(placement, joint_jacobians, support, parameters, offset)
        elif op == SlotOp.NORMAL:
            jacobian, terms = normal_terms(placement, joint_jacobians, support, parameters, offset)
        else:
            jacobian, terms = relative_pose_terms(
                placement, placements[table[t, FRAME_B]], joint_jacobians, support,
                supports[table[t, JOINT_B]], parameters, offset,
            )  # fmt: skip
        for i in range(rows):
            for c in range(nv):
                jacobians[first + i, c] = jacobian[i, c]
            velocities[first + i] = terms[2, i]
    finite = True
    for r in range(row_map.shape[0]):
        source = row_map[r, 0]
        weight = parameters[row_map[r, 1]]
        for c in range(nv):
            value = jacobians[source, c] * weight
            A[r, c] = value
            finite &= np.isfinite(value)
        b[r] = velocities[source] * weight
        finite &= np.isfinite(b[r])
    return finite
