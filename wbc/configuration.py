"""The kinematics cache: one Pinocchio pass per control tick, read by every task.

A :class:`Configuration` owns a Pinocchio ``Data``. :meth:`Configuration.update` runs forward
kinematics, the joint Jacobians and the frame placements once; tasks then only *read* frame
placements and the joints' world Jacobian from it (no Pinocchio call in a control tick): a frame
Jacobian is :func:`~wbc.kinematics.frame_jacobian` of the joints' Jacobian, in the tasks'
compiled rows, or once per update and frame through :meth:`Configuration.get_frame_jacobian`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .arguments import checked_arguments
from .exceptions import InvalidArgumentError, UnknownNameError
from .kinematics import frame_jacobian, joint_supports
from .placements import placement_copy, placement_view, rotation_of
from .validation import as_finite_vector, finite_vector


class Configuration:
    """Kinematic quantities of one robot model at one configuration.

    Parameters
    ----------
    model:
        The Pinocchio model (any robot). Its ``nq``/``nv`` set the sizes below.
    q:
        Initial configuration, shape ``(nq,)``; ``pinocchio.neutral(model)`` when omitted.

    Notes
    -----
    Jacobians are expressed in ``LOCAL_WORLD_ALIGNED``: the frame's origin, the world's axes.
    Linear rows are in m/s per unit joint velocity, angular rows in rad/s.
    """

    @checked_arguments
    def __init__(self, model: pin.Model, q: ArrayLike | None = None) -> None:
        if not isinstance(model, pin.Model):
            raise InvalidArgumentError(
                f"model must be a pinocchio.Model, got {type(model).__name__}"
            )
        self.model = model
        self._data = model.createData()
        #: Zero-copy view of ``data.oMf`` (None: copied after each update instead).
        self._view = placement_view(self._data.oMf)
        self._frame_rows = self._view
        #: Zero-copy view of ``data.oMi`` (None: copied after each update instead).
        self._joint_view = placement_view(self._data.oMi)
        self._joint_rows = self._joint_view
        self._frame_ids = {frame.name: index for index, frame in enumerate(model.frames)}
        self._jacobians: dict[int, NDArray[np.float64]] = {}
        #: (6, nv) view of ``data.J`` (Pinocchio gives (6,) for nv = 1), read-only.
        self._joint_jacobians = self._data.J.reshape(6, model.nv)
        self._joint_jacobians.setflags(write=False)
        self._supports = joint_supports(model)
        self._supports.setflags(write=False)
        self._parent_joints = [frame.parentJoint for frame in model.frames]
        self._q = np.zeros(model.nq)
        self._q_shape = (int(model.nq),)  # checked each update: read once here
        self._revision = 0
        self.update(pin.neutral(model) if q is None else q)

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without the zero-copy views of the data's placements and joint Jacobians: a
        view of Pinocchio's storage would be pickled as a copy that no longer follows it
        (rebuilt on load)."""
        state = self.__dict__.copy()
        state["_frame_rows_are_view"] = self._view is not None and self._frame_rows is self._view
        state["_view"] = None
        state["_joint_view"] = state["_joint_rows"] = None
        state["_joint_jacobians"] = None
        if state["_frame_rows_are_view"]:
            state["_frame_rows"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """The pickled state, with the placements' view rebuilt on the loaded data."""
        rows_are_view = state.pop("_frame_rows_are_view")
        self.__dict__.update(state)
        self._q_shape = (int(self.model.nq),)  # absent from a configuration pickled before it
        self._view = placement_view(self._data.oMf)
        self._joint_view = self._joint_rows = placement_view(self._data.oMi)
        self._joint_jacobians = self._data.J.reshape(6, self.model.nv)
        self._joint_jacobians.setflags(write=False)
        if rows_are_view:
            self._frame_rows = self._view

    @property
    def data(self) -> pin.Data:
        """The Pinocchio data of the current configuration (read it; :meth:`update` writes it)."""
        return self._data

    @property
    def frame_placements(self) -> NDArray[np.float64]:
        """Every frame's placement in the world, shape ``(nframes, 12)``, read-only and shared:
        the rotation column-major (``R[i, j]`` at ``3 j + i``), then the translation (m); see
        :mod:`wbc.placements`. Valid until the next :meth:`update` (do not keep it longer)."""
        rows = self._frame_rows
        if rows is None:  # Pinocchio's storage could not be viewed: copied once per update
            rows = self._frame_rows = placement_copy(self._data.oMf)
            rows.setflags(write=False)
        return rows

    @property
    def joint_placements(self) -> NDArray[np.float64]:
        """Every joint's placement in the world (``data.oMi``), shape ``(njoints, 12)``,
        read-only and shared, in the rows of :mod:`wbc.placements`; valid until the next
        :meth:`update`."""
        rows = self._joint_rows
        if rows is None:  # Pinocchio's storage could not be viewed: copied once per update
            rows = self._joint_rows = placement_copy(self._data.oMi)
            rows.setflags(write=False)
        return rows

    @property
    def joint_jacobians(self) -> NDArray[np.float64]:
        """Every joint's motion axis in the WORLD frame, ``data.J`` (6, nv) with rows
        ``[v; w]`` (the linear part at the world's origin): a read-only view that follows every
        :meth:`update` (:mod:`wbc.kinematics`)."""
        return self._joint_jacobians

    @property
    def joint_supports(self) -> NDArray[np.bool_]:
        """Each joint's velocity columns (njoints, nv) bool, read-only
        (:func:`~wbc.kinematics.joint_supports`)."""
        return self._supports

    def frame_support(self, frame: str | int) -> NDArray[np.bool_]:
        """The velocity columns (nv,) bool on which ``frame``'s Jacobian may be nonzero (its
        parent joint's supporting joints'), read-only."""
        frame_id = frame if isinstance(frame, int) else self.get_frame_id(frame)
        return self._supports[self._parent_joints[frame_id]]

    def get_frame_position(self, frame: str | int) -> NDArray[np.float64]:
        """Origin of ``frame`` in the world, shape ``(3,)`` (m): a read-only view, valid until
        the next :meth:`update`."""
        frame_id = frame if isinstance(frame, int) else self.get_frame_id(frame)
        return self.frame_placements[frame_id, 9:]

    def get_frame_rotation(self, frame: str | int) -> NDArray[np.float64]:
        """Rotation of ``frame`` in the world, shape ``(3, 3)``: a read-only view, valid until
        the next :meth:`update`."""
        frame_id = frame if isinstance(frame, int) else self.get_frame_id(frame)
        return rotation_of(self.frame_placements[frame_id])

    @property
    def nq(self) -> int:
        """Size of the configuration vector."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of the velocity vector (the number of task-Jacobian columns)."""
        return int(self.model.nv)

    @property
    def revision(self) -> int:
        """Counts the calls of :meth:`update`: a value computed from this configuration stays
        valid while ``revision`` is unchanged (tasks key their per-tick caches on it)."""
        return self._revision

    @property
    def q(self) -> NDArray[np.float64]:
        """The current configuration, shape ``(nq,)``, read-only."""
        return self._q

    def update(self, q: ArrayLike) -> None:
        """Move to configuration ``q`` (shape ``(nq,)``) and run the kinematics once."""
        q_checked = np.array(q, dtype=np.float64)  # a copy, made read-only below
        if q_checked.shape != self._q_shape or not finite_vector(q_checked):
            as_finite_vector(q_checked, self.nq, "q")  # raises, naming the problem
        q_checked.setflags(write=False)
        self._q = q_checked
        pin.computeJointJacobians(self.model, self._data, q_checked)
        pin.updateFramePlacements(self.model, self._data)
        self._jacobians.clear()
        self._frame_rows = self._view
        self._joint_rows = self._joint_view
        self._revision += 1

    def get_frame_id(self, frame_name: str) -> int:
        """Index of the frame called ``frame_name``.

        An unknown name raises :class:`~wbc.exceptions.UnknownNameError`: its message lists the
        model's frames, or for a large model (over 64 frames) the closest names and the count.
        """
        try:
            return self._frame_ids[frame_name]
        except KeyError:
            raise UnknownNameError("frame", frame_name, self._frame_ids) from None

    def get_transform_frame_to_world(self, frame: str | int) -> pin.SE3:
        """Placement of ``frame`` in the world (a copy): ``p_world = T @ p_frame``."""
        frame_id = frame if isinstance(frame, int) else self.get_frame_id(frame)
        return pin.SE3(self._data.oMf[frame_id])

    def get_frame_jacobian(self, frame: str | int) -> NDArray[np.float64]:
        """Frame Jacobian, shape ``(6, nv)``: rows ``[linear; angular]``, world-aligned axes.

        The returned array is shared by every caller in this tick: do not modify it.
        """
        frame_id = frame if isinstance(frame, int) else self.get_frame_id(frame)
        jacobian = self._jacobians.get(frame_id)
        if jacobian is None:
            jacobian = frame_jacobian(
                self._joint_jacobians, self.frame_placements[frame_id],
                self._supports[self._parent_joints[frame_id]],
            )  # fmt: skip
            jacobian.setflags(write=False)
            self._jacobians[frame_id] = jacobian
        return jacobian

    def integrate(self, velocity: ArrayLike, dt: float) -> NDArray[np.float64]:
        """Configuration reached from ``q`` by velocity ``velocity`` (nv,) over ``dt`` seconds."""
        v = as_finite_vector(velocity, self.nv, "velocity")
        return np.asarray(pin.integrate(self.model, self._q, v * dt))
