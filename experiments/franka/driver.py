"""Two Pandas as one robot driver, through libfranka's Python bindings (``pylibfranka``).

:class:`FrankaPair` holds one libfranka ``Robot`` per arm. :meth:`~FrankaPair.start` sets each
arm's collision behaviour (the reflex thresholds) and joint impedance, then starts a joint
velocity motion in ``ControllerMode.JointImpedance``; every cycle :meth:`~FrankaPair.read`
calls ``readOnce()`` on both arms (each gives its ``RobotState`` and the ``Duration`` since its
last cycle) and :meth:`~FrankaPair.write` sends each its ``JointVelocities``, after libfranka's
100 Hz low-pass (the callback interface ``Robot.control`` applies it; ``writeOnce`` does not,
so the driver does). If either arm raises libfranka's ``ControlException`` (a reflex, a command
that breaks Franka's rules, lost cycles), the driver stops both arms, the common stop, and
raises :class:`~experiments.franka.errors.RobotStoppedError`. Automatic error recovery runs only
when the settings ask for it.

The bindings are a parameter: ``pylibfranka`` for real arms, :mod:`experiments.franka.sim_arms`
for MuJoCo arms that answer the same calls, so the tests run this whole code path.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NoReturn, Protocol

import numpy as np
from numpy.typing import NDArray

from experiments.setter.errors import ScenarioError

from .arm_state import ARMS, ArmState, PairCycle, RobotStateLike
from .errors import RobotStoppedError
from .panda import CARTESIAN_THRESHOLDS, CUTOFF, FRANKA_STIFFNESS, JOINT_THRESHOLDS, lowpass_gain


class DurationLike(Protocol):
    """libfranka's ``Duration``."""

    def to_sec(self) -> float: ...


class ActiveControlLike(Protocol):
    """libfranka's ``ActiveControlBase`` for a joint velocity motion."""

    def readOnce(self) -> tuple[RobotStateLike, DurationLike]: ...  # noqa: N802 (libfranka's name)

    def writeOnce(self, command: Any) -> None: ...  # noqa: N802 (libfranka's name)


class RobotLike(Protocol):
    """The calls of libfranka's ``Robot`` the driver makes."""

    def set_collision_behavior(
        self,
        lower_torque_thresholds: Sequence[float],
        upper_torque_thresholds: Sequence[float],
        lower_force_thresholds: Sequence[float],
        upper_force_thresholds: Sequence[float],
    ) -> None: ...

    def set_joint_impedance(self, stiffness: Sequence[float]) -> None: ...

    def automatic_error_recovery(self) -> None: ...

    def start_joint_velocity_control(self, mode: Any) -> ActiveControlLike: ...

    def stop(self) -> None: ...


class FrankaBindings(Protocol):
    """What the driver takes from ``pylibfranka``: its ``Robot`` (made from an address),
    ``JointVelocities``, ``ControllerMode`` and ``ControlException``."""

    @property
    def Robot(self) -> Callable[[str], RobotLike]: ...  # noqa: N802 (pylibfranka's name)

    @property
    def JointVelocities(self) -> Callable[[Sequence[float]], Any]: ...  # noqa: N802

    @property
    def ControllerMode(self) -> Any: ...  # noqa: N802

    @property
    def ControlException(self) -> type[Exception]: ...  # noqa: N802


def _numbers(values: Sequence[float], size: int, name: str) -> tuple[float, ...]:
    array = np.asarray(values, dtype=float)
    if array.shape != (size,) or not np.all(np.isfinite(array)) or np.any(array <= 0):
        raise ScenarioError(f"{name} must be {size} finite numbers > 0, got {values!r}")
    return tuple(float(v) for v in array)


@dataclass(frozen=True)
class DriverSettings:
    """Per-arm settings (both arms alike): the collision thresholds, joints (7,) N.m and
    Cartesian (6,) N, N.m (libfranka's examples by default; contact and collision alike), the
    joint impedance (7,) N.m/rad, the command's low-pass cutoff (Hz; None: off) and whether
    :meth:`FrankaPair.start` first runs libfranka's automatic error recovery."""

    joint_thresholds: tuple[float, ...] = JOINT_THRESHOLDS
    cartesian_thresholds: tuple[float, ...] = CARTESIAN_THRESHOLDS
    stiffness: tuple[float, ...] = FRANKA_STIFFNESS
    cutoff: float | None = CUTOFF
    recover: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "joint_thresholds", _numbers(self.joint_thresholds, 7, "joint_thresholds")
        )
        object.__setattr__(
            self,
            "cartesian_thresholds",
            _numbers(self.cartesian_thresholds, 6, "cartesian_thresholds"),
        )
        object.__setattr__(self, "stiffness", _numbers(self.stiffness, 7, "stiffness"))
        if self.cutoff is not None and not (math.isfinite(self.cutoff) and self.cutoff > 0):
            raise ScenarioError(f"the low-pass cutoff must be > 0 Hz or None, got {self.cutoff!r}")


def load_pylibfranka() -> FrankaBindings:
    """The installed ``pylibfranka`` (the ``franka`` extra), or a clear error."""
    try:
        import pylibfranka
    except ImportError as error:
        raise ScenarioError(
            "real Pandas need libfranka's Python bindings: pip install -e '.[franka]' (pylibfranka)"
        ) from error
    bindings: FrankaBindings = pylibfranka
    return bindings


class FrankaPair:
    """Two Pandas, left and right, driven as one robot (module docstring).

    ``robots``: the two connected libfranka ``Robot`` objects, left first; ``bindings``: the
    module they come from. Use :meth:`connect` to make them from two addresses.
    """

    def __init__(
        self,
        robots: Sequence[RobotLike],
        bindings: FrankaBindings,
        settings: DriverSettings | None = None,
    ) -> None:
        if len(robots) != 2:
            raise ScenarioError(f"a pair is two robots (left, right), got {len(robots)}")
        self.robots = tuple(robots)
        self.bindings = bindings
        self.settings = settings or DriverSettings()
        self._controls: tuple[ActiveControlLike, ...] = ()
        self._filtered = np.zeros(14)
        self._period = 0.001
        #: Whether the motion is running (between :meth:`start` and a stop or the last write).
        self.running = False

    @classmethod
    def connect(
        cls,
        addresses: Sequence[str],
        bindings: FrankaBindings | None = None,
        settings: DriverSettings | None = None,
    ) -> FrankaPair:
        """Connect to the two robots at ``addresses`` (left, right)."""
        if len(addresses) != 2:
            raise ScenarioError(f"a pair needs two addresses (left, right), got {len(addresses)}")
        bindings = bindings or load_pylibfranka()
        return cls([bindings.Robot(address) for address in addresses], bindings, settings)

    def start(self) -> PairCycle:
        """Configure both arms, start their joint velocity motions, read the first cycle."""
        s = self.settings
        mode = self.bindings.ControllerMode.JointImpedance
        controls = []
        for arm, robot in zip(ARMS, self.robots, strict=True):
            try:
                if s.recover:
                    robot.automatic_error_recovery()
                robot.set_collision_behavior(
                    s.joint_thresholds, s.joint_thresholds,
                    s.cartesian_thresholds, s.cartesian_thresholds,
                )  # fmt: skip
                robot.set_joint_impedance(s.stiffness)
                controls.append(robot.start_joint_velocity_control(mode))
            except self.bindings.ControlException as error:
                self._fail(arm, error)
        self._controls = tuple(controls)
        self._filtered = np.zeros(14)
        self.running = True
        return self.read()

    def read(self) -> PairCycle:
        """Both arms' states of this cycle (``readOnce`` on each)."""
        states, periods = [], []
        for arm, control in zip(ARMS, self._controls, strict=True):
            try:
                state, duration = control.readOnce()
            except self.bindings.ControlException as error:
                self._fail(arm, error)
            states.append(ArmState.of(state))
            periods.append(float(duration.to_sec()))
        self._period = max(periods)
        return PairCycle(states[0], states[1], (periods[0], periods[1]))

    def write(self, q_dot: NDArray[np.float64], finished: bool = False) -> NDArray[np.float64]:
        """Send the joint velocities ``q_dot`` (14,) rad/s, left arm first, after the low-pass;
        ``finished`` marks the motion's last command. Returns the filtered command (14,)."""
        gain = lowpass_gain(self._period, self.settings.cutoff)
        self._filtered += gain * (np.asarray(q_dot, dtype=float) - self._filtered)
        for i, (arm, control) in enumerate(zip(ARMS, self._controls, strict=True)):
            command = self.bindings.JointVelocities(self._filtered[7 * i : 7 * i + 7].tolist())
            command.motion_finished = finished
            try:
                control.writeOnce(command)
            except self.bindings.ControlException as error:
                self._fail(arm, error)
        if finished:
            self.running = False
        return self._filtered.copy()

    def stop(self) -> None:
        """Stop both arms' motions (the common stop); an arm already stopped is left so."""
        self.running = False
        for robot in self.robots:
            with contextlib.suppress(self.bindings.ControlException, RuntimeError):
                robot.stop()  # an arm already stopped raises: nothing left to stop

    def _fail(self, arm: str, error: Exception) -> NoReturn:
        self.stop()
        raise RobotStoppedError(arm, str(error)) from error
