"""Two MuJoCo Pandas that answer libfranka's calls, so that a real pair's arm cycles
(:class:`~experiments.franka.lockstep_world.LockstepWorld`, ``--sim franka``) run on them in
lockstep with the setter (network and time excepted).

:class:`SimulatedPair` holds one :class:`~experiments.mujoco.world.MujocoWorld` (both arms, the
paddle, the ball) and its two :attr:`~SimulatedPair.arms`, left then right, each a libfranka
``Robot`` with ``set_collision_behavior``, ``set_joint_impedance``,
``automatic_error_recovery``, ``start_joint_velocity_control`` and ``stop``, and its active
control with ``readOnce()`` (a ``RobotState``-like object filled from MuJoCo, and a ``Duration``) and
``writeOnce(JointVelocities)``. ``JointVelocities``, ``ControllerMode`` and ``ControlException``
are pylibfranka's own when it is installed.

The world advances one cycle (:data:`~experiments.franka.panda.CYCLE`) once both arms have
written their command. Like a Panda, an arm fails its next ``readOnce`` with a
``ControlException`` whose message names libfranka's error:

- ``joint_reflex`` / ``cartesian_reflex``: the world's collision reflex (the thresholds the arm
  was given by ``set_collision_behavior``);
- ``joint_motion_generator_velocity_limits_violation``, ``..._velocity_discontinuity`` (the
  acceleration limit), ``..._acceleration_discontinuity`` (the jerk limit): a command that
  breaks the Panda's published limits (:data:`robots.panda_limits.PANDA_JOINT_LIMITS`, by finite
  differences of the commands over the cycle);
- ``communication_constraints_violation``: :data:`~experiments.franka.panda.MAX_MISSED_CYCLES`
  cycles lost in a row (:meth:`SimulatedPair.lose_cycles`; the world holds the last command
  through a lost cycle, and the next ``Duration`` counts it).

The arms' servo runs without its own low-pass: the arm cycle applies libfranka's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from experiments.mujoco.options import CollisionThresholds
from experiments.mujoco.world import MujocoWorld
from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState
from experiments.setter.physics.world import WorldStep
from robots.panda_limits import PANDA_JOINT_LIMITS

from .arm_state import ARMS
from .panda import CYCLE, MAX_MISSED_CYCLES

try:  # pylibfranka's own classes when it is installed
    from pylibfranka import ControlException, ControllerMode, JointVelocities
except ImportError:  # pragma: no cover - exercised only without the franka extra

    class ControlException(RuntimeError):  # type: ignore[no-redef]  # noqa: N818 (its name)
        """Stands for ``pylibfranka.ControlException``."""

    class ControllerMode:  # type: ignore[no-redef]
        """Stands for ``pylibfranka.ControllerMode``."""

        JointImpedance = 0
        CartesianImpedance = 1

    class JointVelocities:  # type: ignore[no-redef]
        """Stands for ``pylibfranka.JointVelocities``: ``dq`` (7,) rad/s, ``motion_finished``."""

        def __init__(self, dq: list[float]) -> None:
            if len(dq) != 7:
                raise TypeError("JointVelocities takes 7 joint velocities")
            self.dq = list(dq)
            self.motion_finished = False


#: The published limits per joint (7,): velocity rad/s, acceleration rad/s^2, jerk rad/s^3.
VELOCITY = np.array([limit.velocity for limit in PANDA_JOINT_LIMITS])
ACCELERATION = np.array([limit.acceleration for limit in PANDA_JOINT_LIMITS])
JERK = np.array([limit.jerk for limit in PANDA_JOINT_LIMITS])
#: Commands within this fraction above a limit pass (the round-off of the finite differences).
RULE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class SimulatedDuration:
    """libfranka's ``Duration``: the time since the arm's previous cycle."""

    seconds: float

    def to_sec(self) -> float:
        """The duration in seconds."""
        return self.seconds


@dataclass(frozen=True)
class SimulatedState:
    """The fields of libfranka's ``RobotState`` that a joint velocity motion reports, one arm:
    joint fields (7,), ``O_F_ext_hat_K`` (6,), ``time`` (s), ``control_command_success_rate``."""

    q: list[float]
    dq: list[float]
    q_d: list[float]
    dq_d: list[float]
    tau_J: list[float]  # noqa: N815 (libfranka's name)
    tau_ext_hat_filtered: list[float]
    O_F_ext_hat_K: list[float]
    time: float
    control_command_success_rate: float


def rule_broken(previous: NDArray[np.float64], command: NDArray[np.float64]) -> str | None:
    """libfranka's error name for the joint velocity ``command`` (7,) after ``previous`` (3, 7)
    (the last three commands, newest last) one cycle apart, or None: within the Panda's
    velocity, acceleration and jerk limits."""
    slack = 1.0 + RULE_TOLERANCE
    if np.any(np.abs(command) > VELOCITY * slack):
        return "joint_motion_generator_velocity_limits_violation"
    acceleration = (command - previous[-1]) / CYCLE
    if np.any(np.abs(acceleration) > ACCELERATION * slack):
        return "joint_motion_generator_velocity_discontinuity"
    jerk = (acceleration - (previous[-1] - previous[-2]) / CYCLE) / CYCLE
    if np.any(np.abs(jerk) > JERK * slack):
        return "joint_motion_generator_acceleration_discontinuity"
    return None


class SimulatedArm:
    """One arm's ``Robot`` and, once started, its active control."""

    def __init__(self, pair: SimulatedPair, arm: int) -> None:
        self.pair = pair
        self.arm = arm
        self.started = False
        self.error: str | None = None
        self.commands = np.zeros((3, 7))
        self._last_read = 0.0

    # libfranka's Robot
    def set_collision_behavior(
        self,
        lower_torque_thresholds: Any,
        upper_torque_thresholds: Any,
        lower_force_thresholds: Any,
        upper_force_thresholds: Any,
    ) -> None:
        """The reflex thresholds: the upper ones stop the motion (the lower ones only flag a
        contact on a Panda)."""
        thresholds = CollisionThresholds(
            tuple(upper_torque_thresholds), tuple(upper_force_thresholds)
        )
        self.pair.monitor().set_arm_thresholds(self.arm, thresholds)

    def set_joint_impedance(self, stiffness: Any) -> None:
        """The joint stiffness (7,) N.m/rad (times the world's own stiffness scale)."""
        world = self.pair.world
        scaled = world.options.stiffness_scale * np.asarray(stiffness, dtype=float)
        world.servo.set_arm_stiffness(self.arm, scaled)

    def automatic_error_recovery(self) -> None:
        """Clear the arm's error."""
        self.error = None

    def start_joint_velocity_control(self, mode: Any) -> SimulatedArm:
        """Start a joint velocity motion (joint impedance only, as the arm cycles ask)."""
        if mode != ControllerMode.JointImpedance:
            raise ControlException("the simulated arms run the joint impedance controller only")
        if self.error is not None:
            raise ControlException(f"libfranka: the arm is in error: {self.error}")
        self.started = True
        self.commands[:] = 0.0
        self._last_read = self.pair.time
        return self

    def stop(self) -> None:
        """Stop the motion: the arm holds its setpoint."""
        self.started = False

    # libfranka's ActiveControl
    def readOnce(self) -> tuple[SimulatedState, SimulatedDuration]:  # noqa: N802 (libfranka)
        """This cycle's state and the time since the previous read; raises the arm's error."""
        if self.error is not None:
            self.started = False
            raise ControlException(f'libfranka: Move command aborted: ["{self.error}"]')
        if not self.started:
            raise ControlException("libfranka: no motion is running on this arm")
        pair, now = self.pair, self.pair.time
        duration = SimulatedDuration(round((now - self._last_read) / CYCLE) * CYCLE)
        self._last_read = now
        return pair.state(self.arm), duration

    def writeOnce(self, command: JointVelocities) -> None:  # noqa: N802 (libfranka)
        """This cycle's command; the world advances once both arms have written."""
        if not self.started:
            raise ControlException("libfranka: no motion is running on this arm")
        dq = np.asarray(command.dq, dtype=float)
        broken = rule_broken(self.commands, dq)
        if broken is not None and self.error is None:
            self.error = broken
        self.commands = np.vstack([self.commands[1:], dq])
        if command.motion_finished:
            self.started = False
        self.pair.written(self.arm, dq)


class SimulatedPair:
    """Both simulated arms in one MuJoCo world (module docstring). ``world`` must run at the
    Panda's cycle, without the servo's own low-pass, with a reflex monitor."""

    def __init__(self, world: MujocoWorld) -> None:
        if abs(world.dt - CYCLE) > 1e-12:
            raise ScenarioError(f"the simulated Pandas run at {CYCLE:g} s cycles, got {world.dt}")
        if world.servo_settings.cutoff is not None:
            raise ScenarioError("the simulated Pandas' servo has no low-pass: the arm cycle has it")
        self.world = world
        self.arms = (SimulatedArm(self, 0), SimulatedArm(self, 1))
        self.time = 0.0
        self.last_step = WorldStep()
        self._pending: list[NDArray[np.float64] | None] = [None, None]
        self._lose = 0
        self._lost_in_a_row = 0
        self._estimates = world.external_estimates()

    def monitor(self) -> Any:
        """The world's reflex monitor (the arms' thresholds)."""
        monitor = self.world.reflex_monitor
        if monitor is None:
            raise ScenarioError("the simulated Pandas need a world with collision thresholds")
        return monitor

    def reset(self, q: NDArray[np.float64], ball: BallState) -> None:
        """Before the motion starts: the arms at rest at ``q`` (14,), without errors, and the
        ball ``ball`` (a new simulation)."""
        self.world.reset(q, ball)
        for arm in self.arms:
            arm.error, arm.started = None, False
        self._lose = self._lost_in_a_row = 0
        self.time = 0.0
        self._pending = [None, None]
        self._estimates = self.world.external_estimates()
        self.last_step = WorldStep()

    def lose_cycles(self, count: int) -> None:
        """The next ``count`` cycles' commands do not arrive (a late controller, a lost
        packet): the world holds the last command through them."""
        self._lose += int(count)

    def state(self, arm: int) -> SimulatedState:
        """Arm ``arm``'s ``RobotState`` now."""
        w, joints = self.world, slice(7 * arm, 7 * arm + 7)
        torques, wrenches = self._estimates
        return SimulatedState(
            w.joint_positions()[joints].tolist(), w.joint_velocities()[joints].tolist(),
            w.desired_positions()[joints].tolist(), w.desired_velocities()[joints].tolist(),
            w.joint_torques()[joints].tolist(), torques[joints].tolist(),
            wrenches[arm].tolist(), self.time, 1.0,
        )  # fmt: skip

    def written(self, arm: int, dq: NDArray[np.float64]) -> None:
        """Arm ``arm`` wrote ``dq`` (7,) this cycle: step once both have."""
        self._pending[arm] = dq
        if self._pending[0] is None or self._pending[1] is None:
            return
        command = np.concatenate([self._pending[0], self._pending[1]])
        self._pending = [None, None]
        steps = []
        while self._lose > 0 and self._lost_in_a_row < MAX_MISSED_CYCLES:
            self._lose -= 1  # a lost cycle: the world holds the last command
            self._lost_in_a_row += 1
            steps.append(self._advance(self.world.servo.command))
        if self._lost_in_a_row >= MAX_MISSED_CYCLES:
            for simulated in self.arms:
                simulated.error = simulated.error or "communication_constraints_violation"
        else:
            self._lost_in_a_row = 0
            steps.append(self._advance(command))
        if not steps:
            self.last_step = WorldStep()
            return
        impacts = tuple(impact for step in steps for impact in step.impacts)
        reflexes = [step.reflex for step in steps if step.reflex is not None]
        self.last_step = WorldStep(impacts, steps[-1].signals, reflexes[0] if reflexes else None)

    def _advance(self, command: NDArray[np.float64]) -> WorldStep:
        """One cycle of the world under ``command`` (14,); a reflex becomes its arm's error."""
        step = self.world.step(self.time, command)
        self.time += CYCLE
        self._estimates = self.world.external_estimates()
        reflex = step.reflex
        if reflex is not None:
            arm = self.arms[ARMS.index(reflex.arm)]
            kind = "joint_reflex" if reflex.component.startswith("joint") else "cartesian_reflex"
            arm.error = arm.error or kind
        return step
