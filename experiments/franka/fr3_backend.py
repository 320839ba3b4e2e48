"""An FR3's :class:`~experiments.franka.backend.ArmBackend` on ``pylibfranka`` (libfranka >=
0.18, robot system >= 5.9), used inside its own arm process.

A motion is pylibfranka's ``readOnce``/``writeOnce`` loop under ``ControllerMode.JointImpedance``:
``readOnce`` blocks on this arm's own 1 kHz clock, the arm process's cycle computes the command,
``writeOnce`` sends it. The active control holds the robot's control lock until the motion has
finished or the control object is gone, so the loop drops its control before it returns, whatever
the ending: a later motion (after ``automatic_error_recovery``) can start.

pylibfranka's exceptions are unrelated classes (``ControlException``, ``CommandException``,
``NetworkException``, ``InvalidOperationException`` and ``RealtimeException`` derive from
``RuntimeError``, ``FrankaException`` from ``Exception``): every one of them leaves this backend as
:class:`~experiments.franka.errors.RobotStoppedError`, except ``RealtimeException``, which is
:class:`RealtimeKernelError` (what to install).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import Any, TypeVar

from experiments.setter.errors import ScenarioError

from .arm_state import ArmState
from .backend import ArmConfiguration, CycleFunction, RobotModel
from .errors import RobotStoppedError

#: pylibfranka's exception classes, by name (those a build lacks are skipped).
EXCEPTION_NAMES = (
    "ControlException", "CommandException", "NetworkException", "InvalidOperationException",
    "RealtimeException", "FrankaException", "IncompatibleVersionException", "ProtocolException",
    "ModelException",
)  # fmt: skip
#: What a kernel without real time needs (one line, docs/real-robot.md).
REALTIME_HINT = (
    "this kernel has no real-time capabilities, which libfranka enforces: install a PREEMPT_RT "
    "kernel (Debian: apt install linux-image-rt-amd64) and allow your user real-time priority "
    "(docs/real-robot.md); for the FCI emulators only, pass --realtime ignore"
)

T = TypeVar("T")


class RealtimeKernelError(ScenarioError):
    """libfranka refused to run without a real-time kernel (its ``RealtimeException``)."""


def load_bindings() -> Any:
    """The installed ``pylibfranka``, or a clear error."""
    try:
        import pylibfranka
    except ImportError as error:
        raise ScenarioError(
            "an FR3 needs libfranka's Python bindings: pip install -e '.[franka]' (pylibfranka)"
        ) from error
    return pylibfranka


def exception_types(bindings: Any) -> tuple[type[BaseException], ...]:
    """Every exception class ``bindings`` defines (:data:`EXCEPTION_NAMES`)."""
    return tuple(getattr(bindings, name) for name in EXCEPTION_NAMES if hasattr(bindings, name))


class FR3Backend:
    """One FR3 (module docstring): ``arm`` (``left`` / ``right``, for messages), its
    ``address``, whether real time is enforced (``realtime``), the ``bindings`` (pylibfranka)."""

    model = RobotModel.FR3

    def __init__(self, arm: str, address: str, realtime: bool = True, bindings: Any = None) -> None:
        self.arm = arm
        self.bindings = bindings if bindings is not None else load_bindings()
        self.errors = exception_types(self.bindings)
        config = self.bindings.RealtimeConfig
        mode = config.kEnforce if realtime else config.kIgnore
        self.robot = self._call(lambda: self.bindings.Robot(address, mode))

    def _call(self, call: Callable[[], T]) -> T:
        try:
            return call()
        except self.errors as error:
            raise self._stopped(error) from error

    def _stopped(self, error: BaseException) -> Exception:
        realtime = getattr(self.bindings, "RealtimeException", None)
        if realtime is not None and isinstance(error, realtime):
            return RealtimeKernelError(f"the {self.arm} arm: {REALTIME_HINT} ({error})")
        return RobotStoppedError(self.arm, str(error))

    def configure(self, configuration: ArmConfiguration) -> None:
        """Collision thresholds (lower = upper), joint impedance and the load."""
        c, robot = configuration, self.robot
        joints, cartesian = list(c.joint_thresholds), list(c.cartesian_thresholds)
        self._call(lambda: robot.set_collision_behavior(joints, joints, cartesian, cartesian))
        self._call(lambda: robot.set_joint_impedance(list(c.stiffness)))
        load = c.load
        if load is not None:
            inertia = [float(value) for row in load.inertia for value in row]
            self._call(lambda: robot.set_load(load.mass, list(load.com), inertia))

    def read_once(self) -> ArmState:
        """The arm's state now (outside a motion)."""
        return ArmState.of(self._call(self.robot.read_once))

    def run_velocity_motion(self, cycle: CycleFunction) -> None:
        """One joint velocity motion, ``cycle`` each 1 ms (module docstring)."""
        b = self.bindings
        control = None
        try:
            control = self.robot.start_joint_velocity_control(b.ControllerMode.JointImpedance)
            finished = False
            while not finished:
                state, duration = control.readOnce()
                period = duration.to_sec()
                dq, finished = cycle(state, period)
                command = b.JointVelocities(dq.tolist())
                command.motion_finished = finished
                control.writeOnce(command)
                cycle.record(state, period)  # outside the read-to-write window
        except self.errors as error:
            raise self._stopped(error) from error
        finally:
            del control  # releases the control lock: a new motion can start

    def recover(self) -> None:
        """libfranka's ``automatic_error_recovery``."""
        self._call(self.robot.automatic_error_recovery)

    def stop(self) -> None:
        """Stop any motion (an arm already stopped is left so)."""
        with contextlib.suppress(*self.errors):
            self.robot.stop()
