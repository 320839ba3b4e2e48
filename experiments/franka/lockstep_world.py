"""``--sim franka``: the setter's :class:`~experiments.setter.physics.world.World` over two simulated
Pandas (:class:`~experiments.franka.sim_arms.SimulatedPair`, MuJoCo behind libfranka's calls),
each driven by the real pair's own arm cycle (:class:`~experiments.franka.arm_cycle.ArmCycle`:
the ramps played :data:`~experiments.franka.arm_cycle.LEAD` behind, the tracker, the envelope,
the brake, libfranka's low-pass), in lockstep with the setter.

Each setter tick writes both arms' setpoints as a pair does (:func:`~.pair_world.ramp_setpoint`,
stamped in the arms' clock), then runs ``dt / CYCLE`` cycles: each arm reads its state
(``readOnce``), its cycle computes the command, it writes it (``writeOnce``), and the world
advances one cycle once both have. What a real pair adds is only time: the setter's compute and
the two processes' phases cost nothing here (the emulators, ``tests/test_franka_pair.py``, are
where that is tested).

A reflex (the world's, from its thresholds) stops both arms and ends the episode as in MuJoCo;
a command the simulated Panda refuses (its published limits) or any other stop stops both arms
and raises :class:`~experiments.franka.errors.RobotStoppedError`. (A real pair brakes the other
arm within its limits; the simulated world moves both arms or neither.)
"""

from __future__ import annotations

import math
import multiprocessing

import numpy as np
from numpy.typing import NDArray

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState
from experiments.setter.physics.world import Impact, Reflex, WorldStep

from .arm_cycle import LEAD, LOG_WIDTH, ArmCycle, Brake, Tracker
from .arm_state import ARMS
from .backend import ArmConfiguration, RobotModel
from .errors import RobotStoppedError, StopReason
from .limits import arm_limits
from .pair_world import InFlight, ramp_setpoint
from .panda import CARTESIAN_THRESHOLDS, CYCLE, FRANKA_STIFFNESS, JOINT_THRESHOLDS
from .shared import FLAG_SIZE, FLAG_STOP, ArmChannels, SetpointRing
from .sim_arms import ControlException, ControllerMode, JointVelocities, SimulatedPair


class LockstepWorld:
    """Two simulated Pandas, each under its own :class:`ArmCycle`, one setter tick of ``dt`` s
    (a whole number of 1 ms cycles) per :meth:`step` (module docstring); ``configuration``:
    the arms' thresholds and stiffness (libfranka's examples' by default)."""

    def __init__(
        self, arms: SimulatedPair, dt: float, configuration: ArmConfiguration | None = None
    ) -> None:
        cycles = dt / CYCLE
        if round(cycles) < 1 or not math.isclose(cycles, round(cycles), rel_tol=1e-9):
            raise ScenarioError(f"--sim franka needs a --dt of whole 1 ms cycles, got {dt:g} s")
        self.arms, self.dt, self.cycles = arms, float(dt), round(cycles)
        self.configuration = configuration or ArmConfiguration(
            JOINT_THRESHOLDS, CARTESIAN_THRESHOLDS, FRANKA_STIFFNESS
        )
        context = multiprocessing.get_context("spawn")  # shared blocks only: no process starts
        flags = context.RawArray("d", FLAG_SIZE)
        channels = [ArmChannels.allocate(context, flags) for _ in ARMS]
        self.flags = channels[0].flag_view()
        self.rings = [SetpointRing(channel.setpoint_block()) for channel in channels]
        self._channels = channels
        self._cycles: list[ArmCycle] = []
        self._states = [self.arms.state(i) for i in range(len(ARMS))]
        self._previous = np.zeros(14)
        #: Each arm's ramps not yet played, and how long after a tick's state its ramp plays.
        self.flights = [InFlight(), InFlight()]
        self.command_lead = LEAD

    def _arm_cycle(self, index: int) -> ArmCycle:
        """Arm ``index``'s cycle for a new motion, under the simulated Panda's limits (no log of
        its own: the episode logs every tick)."""
        limits = arm_limits(RobotModel.PANDA)
        channel = self._channels[index]
        return ArmCycle(
            index, channel.setpoint_block(), channel.state_block(), self.flags,
            Brake(limits.acceleration, limits.jerk),
            Tracker(limits.acceleration, limits.jerk, limits.envelope, limits.velocity),
            np.empty((0, LOG_WIDTH)), 0,
        )  # fmt: skip

    def reset(self, q: NDArray[np.float64], ball: BallState) -> None:
        """The arms at rest at ``q`` (14,) rad and the ball ``ball``; both configured, both
        motions started, their first states read."""
        self.arms.reset(q, ball)
        c = self.configuration
        self.flags[:] = 0.0
        for i, arm in enumerate(self.arms.arms):
            arm.set_collision_behavior(
                c.joint_thresholds, c.joint_thresholds, c.cartesian_thresholds,
                c.cartesian_thresholds,
            )  # fmt: skip
            arm.set_joint_impedance(c.stiffness)
            arm.start_joint_velocity_control(ControllerMode.JointImpedance)
            self.rings[i].clear()
            self.flights[i].clear()
        self._cycles = [self._arm_cycle(i) for i in range(len(ARMS))]
        self._states = [self.arms.state(i) for i in range(len(ARMS))]
        self._previous = np.zeros(14)

    def joint_positions(self) -> NDArray[np.float64]:
        """The arms' measured ``q`` (14,) rad."""
        return np.concatenate([state.q for state in self._states])

    def desired_positions(self) -> NDArray[np.float64]:
        """The arms' own setpoints ``q_d`` (14,) rad."""
        return np.concatenate([state.q_d for state in self._states])

    def in_flight(self) -> NDArray[np.float64]:
        """How far (14,) rad the ramps already sent move the arms before the next tick's ramp
        plays (:class:`~.pair_world.InFlight`)."""
        return InFlight.joined(self.flights, [s.time for s in self._states])

    def ball(self) -> BallState:
        """The simulated ball now."""
        return self.arms.world.ball()

    def step(self, t: float, q_dot: NDArray[np.float64]) -> WorldStep:
        """Write the setpoints of tick ``t`` (the ramp from the last command to ``q_dot``
        (14,) rad/s), run the tick's cycles; the simulator's impacts, signals (plus
        ``cycle_period`` (1,) s) and reflex."""
        q_dot = np.asarray(q_dot, dtype=float)
        for i, state in enumerate(self._states):
            joints = slice(7 * i, 7 * i + 7)
            setpoint = ramp_setpoint(state.time, self._previous[joints], q_dot[joints], self.dt)
            self.rings[i].write(setpoint)
            self.flights[i].add(setpoint)
        self._previous = q_dot.copy()
        impacts: list[Impact] = []
        step = WorldStep()
        for _ in range(self.cycles):
            step = self._cycle()
            impacts.extend(step.impacts)
            if step.reflex is not None:  # the robot stopped itself: both arms stop
                for arm in self.arms.arms:
                    arm.stop()
                break
        signals = {**step.signals, "cycle_period": np.array([CYCLE])}
        return WorldStep(tuple(impacts), signals, step.reflex)

    def _cycle(self) -> WorldStep:
        """One 1 ms cycle of both arms: read, compute, write; the world advances."""
        states = []
        for i, arm in enumerate(self.arms.arms):
            try:
                state, duration = arm.readOnce()
            except ControlException as error:
                for other in self.arms.arms:  # the common stop (the world moves both or none)
                    other.stop()
                stopped = RobotStoppedError(ARMS[i], str(error))
                if stopped.reason is not StopReason.REFLEX:
                    raise stopped from error
                seen = self.arms.last_step
                reflex = seen.reflex or Reflex(
                    self.arms.time, ARMS[i], stopped.message, math.nan, math.nan
                )
                return WorldStep(seen.impacts, seen.signals, reflex)
            states.append((state, duration.to_sec()))
        self._states = [state for state, _ in states]
        answers = [self._cycles[i](state, duration) for i, (state, duration) in enumerate(states)]
        last = all(finished for _, finished in answers)  # both at rest: both motions end
        for arm, (command, _) in zip(self.arms.arms, answers, strict=True):
            velocities = JointVelocities(command.tolist())
            velocities.motion_finished = last
            arm.writeOnce(velocities)
        for cycle, (read, period) in zip(self._cycles, states, strict=True):
            cycle.record(read, period)
        return self.arms.last_step

    def finish(self) -> None:
        """Both arms brake to rest within their limits and finish their motions together (an
        arm at rest first sends exact zeros until the other is)."""
        self.flags[FLAG_STOP] = 1.0
        while all(arm.started for arm in self.arms.arms):
            if self._cycle().reflex is not None:
                return
