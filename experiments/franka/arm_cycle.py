"""One arm's 1 kHz cycle: the :data:`~experiments.franka.backend.CycleFunction` its arm process
hands to its :class:`~experiments.franka.backend.ArmBackend`.

Each cycle (:meth:`ArmCycle.__call__`), and nothing else:

1. follow the setter's ramps :data:`LEAD` behind: at the arm's time ``t`` the reference is the
   ramp of the ring's setpoint (:class:`~.shared.Setpoint`, stamped in this arm's clock) that
   ``t - LEAD`` falls in; past the newest ramp it goes on at constant acceleration for
   :data:`HORIZON`, then at constant velocity, as the robot itself extrapolates a lost command.
   The arm's velocity follows the reference through :class:`Tracker`, whose acceleration and
   jerk never pass :data:`TRACK_SHARE` and :data:`TRACK_JERK_SHARE` of the arm's limits: on time (a setter late by less than
   the lead) it plays the setter's ramps within a few cycles' lag; late (a stall, a long replan)
   it joins the late ramp within the limits, never with a step;
2. brake instead when the main process asks a stop, when the other arm has stopped (the pair's
   fault flags) or when the newest setpoint is older than :data:`WATCHDOG` (the watchdog, which
   also raises this arm's fault flag; before the motion's first setpoint the arm holds still): :class:`Brake` ramps the velocity to zero within the arm's
   acceleration and jerk limits;
3. apply libfranka's low-pass with its fixed 1 ms step
   (:func:`~experiments.franka.panda.lowpass_gain`, as libfranka's ``control_loop.cpp``), against
   the arm's own last command, which is the robot's ``dq_d`` whenever the robot applied it (the
   motion's first cycle starts from ``dq_d``). libfranka filters against ``dq_d``; after a late
   command ``dq_d`` is the robot's extrapolation, and a command filtered against it steps away
   from the late command the robot then receives (franka-sim puts late commands back into its
   history and reported 6000-12000 rad/s^3 jerks of exactly that kind here); filtered against
   the arm's own stream, the commands keep the tracker's limits whichever the robot applied;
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
from .shared import (
    FLAG_STOP,
    JOINTS,
    RING,
    STATE_FIELDS,
    STATE_SIZE,
    Phase,
    SeqBlock,
    Setpoint,
    ramp_at,
)

#: A setpoint older than this (s, the arm's clock, past the lead) brakes the pair: by then a
#: stalled setter's ramp has decayed to 1% (:data:`DECAY`), so the brake ends what the decay
#: began; far longer than a setter period, a 5 ms stall or a replan on a loaded machine.
WATCHDOG = 0.5
#: A ramp goes on at constant acceleration for this long (s) past its stamp, as the robot
#: extrapolates a lost command: a late setter moves the arm at most ``a * HORIZON`` rad/s away.
HORIZON = 0.02
#: Then it decays to rest with this time constant (s): 1 rad/s asks 10 rad/s^2 at first.
DECAY = 0.1
#: How far behind the setter's clock the arm follows its ramps (s): 5 cycles, longer than a
#: setter period (2 ms) plus a typical tick's compute, so that an on-time setter is never
#: extrapolated. It adds as much latency to the setter's loop (docs/real-robot.md).
LEAD = 0.005
#: The shares of the arm's acceleration and jerk limits the tracker may use: the setter keeps
#: 0.95 of them; the jerk keeps more headroom for what the low-pass against ``dq_d`` adds when a
#: command arrived late (``dq_d`` is then not the arm's last command).
TRACK_SHARE = 0.97
TRACK_JERK_SHARE = 0.75
#: The tracker's velocity gain (1/s): a velocity error decays at this rate.
TRACK_GAIN = 50.0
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


def reference(ramp: Setpoint, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The velocity and acceleration (7,) that ``ramp`` asks at ``t``: its own up to
    :data:`HORIZON` past its stamp (the next ramp normally takes over one setter period after
    it), then a decay to rest with the time constant :data:`DECAY`, the same for every joint of
    both arms: a stalled setter slows the pair down along its path (a common time scaling keeps
    the closed chain's velocity constraint)."""
    age = t - ramp.t0
    if age <= HORIZON:
        return ramp.v + ramp.a * age, ramp.a
    decayed = (ramp.v + ramp.a * HORIZON) * math.exp(-(age - HORIZON) / DECAY)
    return decayed, -decayed / DECAY


class Tracker:
    """A joint velocity that follows a reference ``(v_r, a_r)`` (7,) within ``acceleration``
    and ``jerk`` (7,) (times :data:`TRACK_SHARE` and :data:`TRACK_JERK_SHARE`): the acceleration wanted is
    ``a_r + TRACK_GAIN (v_r - v)``, clipped to the acceleration limit, and the acceleration moves
    towards it by at most the jerk limit per cycle."""

    def __init__(self, acceleration: NDArray[np.float64], jerk: NDArray[np.float64]) -> None:
        self.acceleration = TRACK_SHARE * np.asarray(acceleration, dtype=float)
        self.jerk_step = TRACK_JERK_SHARE * np.asarray(jerk, dtype=float) * CYCLE

    def step(
        self,
        v: NDArray[np.float64],
        a: NDArray[np.float64],
        v_r: NDArray[np.float64],
        a_r: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The next cycle's velocity and acceleration (7,) from ``v`` and ``a``."""
        limit = self.acceleration
        wanted = np.clip(a_r + TRACK_GAIN * (v_r - v), -limit, limit)
        a_next = a + np.clip(wanted - a, -self.jerk_step, self.jerk_step)
        return v + a_next * CYCLE, a_next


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
        tracker: Tracker,
        log: NDArray[np.float64],
        motion: int,
        row: int = 0,
    ) -> None:
        self.index = index
        self.setpoints, self.states, self.flags = setpoints, states, flags
        self.brake, self.tracker = brake, tracker
        #: The last command sent (7,): the low-pass's previous output.
        self.last_command: NDArray[np.float64] | None = None
        self.log, self.row, self.motion = log, row, motion
        self.sequence = -1.0
        self.slots = np.full((RING, Setpoint.SIZE), np.nan)
        self.velocity = np.zeros(JOINTS)  # before the low-pass
        self.acceleration = np.zeros(JOINTS)
        self.braking: str | None = None
        self._values = np.zeros(STATE_SIZE)

    def __call__(self, state: ArmState, duration: float) -> tuple[NDArray[np.float64], bool]:
        """One cycle: the command (7,) rad/s and whether it is the motion's last."""
        start = time.perf_counter()
        t = state.time
        if self.braking is None:
            self._follow(t)
        if self.braking is not None:
            self.velocity, self.acceleration = self.brake.step(self.velocity, self.acceleration)
        dq_d = state.dq_d
        previous = dq_d if self.last_command is None else self.last_command
        command = previous + GAIN * (self.velocity - previous)
        finished = (
            self.braking is not None
            and not np.any(self.velocity)
            and bool(np.all(np.abs(command) < REST))
        )
        if finished:
            command = np.zeros(JOINTS)
        self.last_command = command
        self._publish(state, duration, command, time.perf_counter() - start)
        return command, finished

    def _follow(self, t: float) -> None:
        """Steps 1 and 2 of the module docstring: the setter's ramp, or a brake."""
        got = self.setpoints.read()
        if got is not None and got[0] != self.sequence:
            self.sequence, self.slots = got[0], got[1].reshape(RING, Setpoint.SIZE)
        played = t - LEAD
        starts = self.slots[:, 0]
        newest = None if np.all(np.isnan(starts)) else float(np.nanmax(starts))
        other = 2 - self.index  # the other arm's flag slot (1 + other index)
        if self.flags[FLAG_STOP]:
            self.braking = "stop requested"
        elif self.flags[other]:
            self.braking = "the other arm stopped"
        elif newest is not None and played - newest > WATCHDOG:
            self.braking = f"watchdog: the newest setpoint is {played - newest:.3f} s old"
            self.flags[1 + self.index] = 1.0
        if self.braking is not None:
            return
        v_r, a_r = np.zeros(JOINTS), np.zeros(JOINTS)  # no ramp yet: hold still
        slot = ramp_at(self.slots, played)
        if slot >= 0:
            v_r, a_r = reference(Setpoint.unpack(self.slots[slot]), played)
        self.velocity, self.acceleration = self.tracker.step(
            self.velocity, self.acceleration, v_r, a_r
        )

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
