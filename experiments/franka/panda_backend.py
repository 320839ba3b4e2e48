"""The Panda (FER) backend: :class:`~experiments.franka.backend.ArmBackend` on panda-py's bundled
libfranka 0.9.2 (PyPI ``panda-python`` 1.1.1; the FER takes libfranka < 0.10 only).

libfranka 0.9 drives the loop itself: ``Robot.control_joint_velocity(callback, ...)`` calls the
callback once per 1 kHz cycle with the ``RobotState`` and the ``Duration`` since the previous
cycle, and sends what it returns. The callback here is the arm process's cycle function and
nothing else. Two of libfranka's own steps are turned off, because the arm process does them:

- the rate limiter: ``limit_rate=False`` (0.9.2 defaults it to True);
- the low-pass: ``cutoff_frequency=1000`` (``kMaxCutoffFrequency``: libfranka 0.9.2
  ``control_loop.cpp`` filters only ``if (cutoff_frequency_ < kMaxCutoffFrequency)``).

Every libfranka failure reaches Python as a plain ``RuntimeError`` (panda-py registers no
exception types of libfranka's but ``IncompatibleVersionError``, itself a ``RuntimeError``) and
leaves here as :class:`~experiments.franka.errors.RobotStoppedError` with libfranka's message.
An exception raised by the cycle function itself goes through libfranka (which cancels the
motion) and leaves unchanged.

What is tested how (docs/franka-generations.md): no emulator speaks the FER's protocol (server
version 5), so ``tests/test_franka_panda_backend.py`` runs this code against panda-py's installed
classes (real ``RobotState``, ``Duration``, ``JointVelocities``, ``motion_finished``; every
robot call checked against the installed signature) with a stand-in robot where a call needs a
network; the connection itself is tried against a closed loopback port.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from experiments.setter.errors import ScenarioError

from .arm_state import ArmState
from .backend import ArmConfiguration, CycleFunction, RobotModel
from .errors import RobotStoppedError
from .panda import MAX_CUTOFF

#: Makes the libfranka ``Robot`` (``panda_py.libfranka.Robot`` by default; a stand-in in tests).
RobotFactory = Callable[..., Any]


def libfranka() -> Any:
    """panda-py's libfranka module, or a :class:`ScenarioError` naming what to install."""
    try:
        from panda_py import libfranka as module
    except ImportError as error:
        raise ScenarioError(
            f"a Panda (FER) needs panda-py's libfranka 0.9.2: pip install "
            f"'wbc-pinocchio[panda]' (panda-python==1.1.1); {error}"
        ) from error
    return module


class PandaBackend:
    """One Panda's libfranka 0.9.2 connection (the module docstring), used inside its arm
    process. ``arm`` names it in errors (``left`` / ``right``); ``realtime``: libfranka's
    ``RealtimeConfig.kEnforce`` (True) or ``kIgnore``; ``robot_factory`` stands in for
    ``libfranka.Robot`` in tests."""

    model = RobotModel.PANDA

    def __init__(
        self,
        address: str,
        arm: str,
        realtime: bool = True,
        robot_factory: RobotFactory | None = None,
    ) -> None:
        self.arm = arm
        self._franka = libfranka()
        config = self._franka.RealtimeConfig
        factory = self._franka.Robot if robot_factory is None else robot_factory
        self._robot = self._call(
            factory, address, realtime_config=config.kEnforce if realtime else config.kIgnore
        )

    def _call(self, function: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        """``function(*args, **kwargs)``, libfranka's failures as :class:`RobotStoppedError`."""
        try:
            return function(*args, **kwargs)
        except RuntimeError as error:
            raise RobotStoppedError(self.arm, str(error)) from error

    def configure(self, configuration: ArmConfiguration) -> None:
        """Collision thresholds (lower = upper), joint impedance, and the load when given."""
        joints = list(configuration.joint_thresholds)
        cartesian = list(configuration.cartesian_thresholds)
        self._call(self._robot.set_collision_behavior, joints, joints, cartesian, cartesian)
        self._call(self._robot.set_joint_impedance, list(configuration.stiffness))
        load = configuration.load
        if load is not None:
            inertia = [float(value) for row in load.inertia for value in row]
            self._call(self._robot.set_load, load.mass, list(load.com), inertia)

    def read_once(self) -> ArmState:
        """The arm's state now (outside a motion)."""
        return ArmState.of(self._call(self._robot.read_once))

    def run_velocity_motion(self, cycle: CycleFunction) -> None:
        """One joint velocity motion under the joint impedance controller, libfranka's rate
        limiter and low-pass off; returns when ``cycle`` has said ``finished`` and libfranka has
        ended the motion (the control is released then: libfranka 0.9 holds it only inside
        ``control_joint_velocity``)."""
        franka = self._franka
        raised: list[BaseException] = []

        def callback(state: Any, duration: Any) -> Any:
            try:
                period = duration.to_sec()
                dq, finished = cycle(state, period)
                cycle.record(state, period)  # libfranka 0.9 writes when the callback returns
            except BaseException as error:  # kept: libfranka rethrows it as it came
                raised.append(error)
                raise
            command = franka.JointVelocities([float(v) for v in np.asarray(dq, dtype=float)])
            return franka.motion_finished(command) if finished else command

        try:
            self._robot.control_joint_velocity(
                callback, franka.ControllerMode.kJointImpedance,
                limit_rate=False, cutoff_frequency=MAX_CUTOFF,
            )  # fmt: skip
        except RuntimeError as error:
            if raised and error is raised[0]:
                raise
            raise RobotStoppedError(self.arm, str(error)) from error

    def recover(self) -> None:
        """libfranka's ``automatic_error_recovery``."""
        self._call(self._robot.automatic_error_recovery)

    def stop(self) -> None:
        """libfranka's ``stop``: ends a running motion (none running: nothing happens)."""
        self._call(self._robot.stop)
