"""One arm's 1 kHz cycle: the :data:`~experiments.franka.backend.CycleFunction` its arm process
hands to its :class:`~experiments.franka.backend.ArmBackend`.

Each cycle (:meth:`ArmCycle.__call__`), and nothing else:

1. take the newest consistent setpoint from shared memory (:class:`~.shared.Setpoint`: a
   velocity ramp stamped in this arm's clock); a new one joins the running velocity through an
   exponential blend of the gap (:data:`BLEND_TIME`), so a late setpoint is never a step;
2. brake instead when the main process asks a stop, when the other arm has stopped (the pair's
   fault flags) or when the setpoint is older than :data:`WATCHDOG` (the watchdog, which also
   raises this arm's fault flag; it runs from the motion's first setpoint on, the arm holding
   still until then): :class:`Brake` ramps the velocity to zero within the arm's
   acceleration and jerk limits;
3. apply libfranka's low-pass against the robot's ``dq_d`` with its fixed 1 ms step
   (:func:`~experiments.franka.panda.lowpass_gain`, as libfranka's ``control_loop.cpp``);
4. log the cycle into the preallocated buffer and publish the state; once braked to rest the
   command is an exact zero with ``motion_finished``.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from .arm_state import ArmState
from .panda import CUTOFF, CYCLE, lowpass_gain
from .shared import FLAG_STOP, JOINTS, STATE_FIELDS, STATE_SIZE, Phase, SeqBlock, Setpoint

#: A setpoint older than this (s, the arm's clock) brakes the pair: 100 cycles, far longer than
#: a setter period plus a 5 ms stall plus a loaded machine's scheduling delays.
WATCHDOG = 0.1
#: A setpoint's ramp goes on at constant acceleration for this long (s) past its stamp, then at
#: constant velocity (the low-pass turns that corner within the jerk limit): a late setter
#: moves the arm at most ``a * HORIZON`` rad/s away from its last velocity.
HORIZON = 0.02
#: The time constant (s) of the blend that joins a new setpoint to the running velocity.
BLEND_TIME = 0.01
#: The share of the arm's acceleration and jerk limits a brake uses.
BRAKE_SHARE = 0.5
#: Below this filtered velocity (rad/s, every joint) a braked arm's last command is an exact
#: zero: a step of at most 1e-4 rad/s in 1 ms (0.1 rad/s^2).
REST = 1e-4
#: libfranka's low-pass weight of the new command at its fixed 1 ms step.
GAIN = lowpass_gain(CYCLE, CUTOFF)
#: The log's columns: the published state, the velocity before the low-pass (7,), the motion.
LOG_WIDTH = STATE_SIZE + JOINTS + 1


class Brake:
    """Joint velocities to zero within ``acceleration`` and ``jerk`` (7,) (rad/s^2, rad/s^3,
    times :data:`BRAKE_SHARE`): per joint the acceleration moves, at most by the jerk limit per
    cycle, towards ``-sign(v) min(A, sqrt(2 J |v|))`` (the deceleration that still lands at rest
    without a jerk step); a joint that would cross zero stops at zero."""

    def __init__(self, acceleration: NDArray[np.float64], jerk: NDArray[np.float64]) -> None:
        self.acceleration = BRAKE_SHARE * np.asarray(acceleration, dtype=float)
        self.jerk = BRAKE_SHARE * np.asarray(jerk, dtype=float)

    def step(
        self, v: NDArray[np.float64], a: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The next cycle's velocity and acceleration (7,) from ``v`` and ``a``."""
        wanted = -np.sign(v) * np.minimum(self.acceleration, np.sqrt(2.0 * self.jerk * np.abs(v)))
        step = self.jerk * CYCLE
        a_next = np.clip(
            a + np.clip(wanted - a, -step, step), -self.acceleration, self.acceleration
        )
        v_next = v + a_next * CYCLE
        stopped = (np.sign(v_next) != np.sign(v)) | (v == 0.0)
        v_next[stopped] = 0.0
        a_next[stopped] = 0.0
        return v_next, a_next


class ArmCycle:
    """The cycle of one arm (module docstring). ``index``: 0 left, 1 right; ``setpoints`` and
    ``states``: its shared blocks; ``flags``: the pair's (view); ``brake``: its limits;
    ``log``: the preallocated buffer (rows, :data:`LOG_WIDTH`), filled from row ``row``."""

    def __init__(
        self,
        index: int,
        setpoints: SeqBlock,
        states: SeqBlock,
        flags: NDArray[np.float64],
        brake: Brake,
        log: NDArray[np.float64],
        motion: int,
        row: int = 0,
    ) -> None:
        self.index = index
        self.setpoints, self.states, self.flags, self.brake = setpoints, states, flags, brake
        self.log, self.row, self.motion = log, row, motion
        self.sequence = -1.0
        self.setpoint: Setpoint | None = None
        self.gap = np.zeros(JOINTS)
        self.gap_time = 0.0
        self.velocity = np.zeros(JOINTS)  # before the low-pass
        self.acceleration = np.zeros(JOINTS)
        self.braking: str | None = None
        #: The watchdog runs from the motion's first setpoint on (before it the arm holds still).
        self.armed = False
        self._values = np.zeros(STATE_SIZE)
        got = setpoints.read()  # only setpoints written after the motion's start count
        if got is not None:
            self.sequence = got[0]

    def __call__(self, state: ArmState, duration: float) -> tuple[NDArray[np.float64], bool]:
        """One cycle: the command (7,) rad/s and whether it is the motion's last."""
        start = time.perf_counter()
        t = state.time
        if self.setpoint is None:  # the motion's first cycle: a zero setpoint now
            self.setpoint = Setpoint(t, np.zeros(JOINTS), np.zeros(JOINTS))
        if self.braking is None:
            self._follow(t)
        if self.braking is not None:
            self.velocity, self.acceleration = self.brake.step(self.velocity, self.acceleration)
        dq_d = state.dq_d
        command = dq_d + GAIN * (self.velocity - dq_d)
        finished = (
            self.braking is not None
            and not np.any(self.velocity)
            and bool(np.all(np.abs(command) < REST))
        )
        if finished:
            command = np.zeros(JOINTS)
        self._publish(state, duration, command, time.perf_counter() - start)
        return command, finished

    def _follow(self, t: float) -> None:
        """Step 1 and 2 of the module docstring: the setpoint's velocity, or a brake."""
        got = self.setpoints.read()
        assert self.setpoint is not None
        if got is not None and got[0] != self.sequence:
            new = Setpoint.unpack(got[1])
            self.gap = self.velocity - new.at(t, HORIZON)
            self.gap_time, self.sequence, self.setpoint = t, got[0], new
            self.armed = True
        other = 2 - self.index  # the other arm's flag slot (1 + other index)
        if self.flags[FLAG_STOP]:
            self.braking = "stop requested"
        elif self.flags[other]:
            self.braking = "the other arm stopped"
        elif self.armed and t - self.setpoint.t0 > WATCHDOG:
            self.braking = f"watchdog: the newest setpoint is {t - self.setpoint.t0:.3f} s old"
            self.flags[1 + self.index] = 1.0
        if self.braking is not None:
            return
        blend = math.exp(-(t - self.gap_time) / BLEND_TIME)
        velocity = self.setpoint.at(t, HORIZON) + self.gap * blend
        self.acceleration = (velocity - self.velocity) / CYCLE
        self.velocity = velocity

    def _publish(
        self, state: ArmState, duration: float, command: NDArray[np.float64], compute: float
    ) -> None:
        values = self._values
        phase = Phase.MOVING if self.braking is None else Phase.BRAKING
        scalars = (state.time, duration, state.success_rate, compute, phase)
        values[:5] = scalars
        for name in ("q", "dq", "q_d", "dq_d", "tau_J", "tau_ext", "wrench_ext"):
            offset, length = STATE_FIELDS[name]
            values[offset : offset + length] = getattr(state, name)
        offset, _ = STATE_FIELDS["command"]
        values[offset : offset + JOINTS] = command
        self.states.write(values)
        if self.row < len(self.log):
            row = self.log[self.row]
            row[:STATE_SIZE] = values
            row[STATE_SIZE : STATE_SIZE + JOINTS] = self.velocity
            row[-1] = self.motion
            self.row += 1
