"""One arm's 1 kHz cycle: the :data:`~experiments.franka.backend.CycleFunction` its arm process
hands to its :class:`~experiments.franka.backend.ArmBackend`.

Each cycle (:meth:`ArmCycle.__call__`), and nothing else:

1. follow the setter's ramps :data:`LEAD` behind: at the arm's time ``t`` the reference is the
   ramp of the ring's setpoint (:class:`~.shared.Setpoint`, stamped in this arm's clock) that
   ``t - LEAD`` falls in (:func:`ramp_velocity`); a ramp ends after its duration (the setter's
   period), and past the newest one's end the reference holds that ramp's end velocity for
   :data:`HOLD`, then decays (:data:`DECAY`): a late setter's arms move at the velocity it
   asked. (Going on at the ramp's acceleration instead, for 20 ms, made each tick of a setter
   running at 3 ms instead of 2 ms play 1.5 times its acceleration.)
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
4. once braked to rest the command is an exact zero with ``motion_finished``; after the
   command is written (:meth:`ArmCycle.record`), the rest of the state is copied, the cycle
   logged into the preallocated buffer and the state published: the time from the read to the
   write (the log's ``compute``) holds steps 1-3 only.

The tracker's reference also stays inside the arm's position-based velocity envelope at the
robot's ``q_d`` and at its measured ``q``, each :data:`LOOKAHEAD` ahead (the FR3's; none for a
Panda), and so does the tracked velocity itself: its acceleration is held where, ramped back to
zero at the jerk limit, it leaves the velocity inside that band, whatever the reference's own
acceleration asks (an emulated FR3 aborted on joint 2's envelope when a reference inside the
band kept accelerating a velocity that had overrun it). Steps 1-3 are one
compiled kernel on preallocated vectors (:func:`~.cycle_kernels.cycle_command`); nothing is
allocated per cycle.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from experiments.setter.errors import ScenarioError
from wbc.limits import VelocityEnvelope

from .arm_state import RobotStateLike, seconds
from .cycle_kernels import AGE as WATCHDOG_AGE
from .cycle_kernels import (
    BRAKING,
    FOLLOWING,
    MEMORY_SIZE,
    OTHER_STOPPED,
    STOP_REQUESTED,
    VELOCITY,
    WATCHDOG_FIRED,
    brake_step,
    cycle_command,
    ramp_travel,
    reference_into,
    tracker_step,
)
from .panda import CUTOFF, CYCLE, lowpass_gain
from .shared import (
    JOINTS,
    RING,
    STATE_FIELDS,
    STATE_SIZE,
    Phase,
    SeqBlock,
    Setpoint,
    state_field,
)

#: A setpoint older than this (s, the arm's clock, past the lead) brakes the pair: by then a
#: stalled setter's ramp has decayed to 1% (:data:`DECAY`), so the brake ends what the decay
#: began; far longer than a setter period, a 5 ms stall or a replan on a loaded machine.
WATCHDOG = 0.5
#: A ramp accelerates at most this long (s) past its stamp (its own duration, the setter's
#: period, is shorter; a ramp without one ends here).
HORIZON = 0.02
#: Past its end a ramp holds its end velocity this long (s): a setter late by less moves the
#: arms at the velocity it asked ...
HOLD = 0.02
#: ... then decays to rest with this time constant (s): 1 rad/s asks 10 rad/s^2 at first.
DECAY = 0.1
#: How far behind the setter's clock the arm follows its ramps (s): 5 cycles, longer than a
#: setter period (2 ms) plus a typical tick's compute, so that an on-time setter is never
#: extrapolated. The setter works that far ahead (the pair worlds' ``command_lead`` and
#: ``in_flight``), so the lead adds no lag to its loop (docs/real-robot.md).
LEAD = 0.005
#: The shares of the arm's acceleration and jerk limits the tracker may use: the setter keeps
#: 0.95 of them; the jerk keeps more headroom for what the low-pass against ``dq_d`` adds when a
#: command arrived late (``dq_d`` is then not the arm's last command).
TRACK_SHARE = 0.97
TRACK_JERK_SHARE = 0.75
#: The tracker's velocity gain (1/s): a velocity error decays at this rate.
TRACK_GAIN = 50.0
#: The share of the tracker's acceleration the envelope's deceleration may ask (the rest: the
#: jerk-limited turn onto the curve).
ENVELOPE_SHARE = 0.8
#: How far ahead (s) of the robot's ``q_d``, at the tracked velocity, the cycle takes the
#: envelope: the command is judged where the arm is when it arrives (franka-sim: at ``q``).
LOOKAHEAD = 0.005
#: The share of the arm's acceleration limits a brake uses (its jerk: the tracker's share,
#: :data:`TRACK_JERK_SHARE`): from 2.62 rad/s on any joint the arm is at rest within 0.3 s (the
#: FR3's 10 rad/s^2), inside the 0.5 s a stop may take (at 0.5 it took 0.53 s after a Ctrl-C).
BRAKE_SHARE = 0.9
#: Below this filtered velocity (rad/s, every joint) a braked arm's last command is an exact
#: zero: a step of at most 1e-4 rad/s in 1 ms (0.1 rad/s^2).
REST = 1e-4
#: libfranka's low-pass weight of the new command at its fixed 1 ms step.
GAIN = lowpass_gain(CYCLE, CUTOFF)
#: The log's columns: the published state, the velocity before the low-pass (7,), the motion.
LOG_WIDTH = STATE_SIZE + JOINTS + 1


def ramp_velocity(setpoint: Setpoint, t: float) -> NDArray[np.float64]:
    """The velocity (7,) rad/s the arm's reference asks at its time ``t`` (s) from
    ``setpoint`` (:func:`~.cycle_kernels.reference_into`: the ramp, its hold, its decay)."""
    v_r, a_r = np.zeros(JOINTS), np.zeros(JOINTS)
    reference_into(setpoint.pack(), float(t), HORIZON, HOLD, DECAY, v_r, a_r)
    return v_r


def ramp_displacement(setpoint: Setpoint, start: float, stop: float) -> NDArray[np.float64]:
    """How far (7,) rad :func:`ramp_velocity` moves the arm from its time ``start`` to ``stop``
    (s, both at or after the stamp): :func:`~.cycle_kernels.ramp_travel`."""
    moved = np.zeros(JOINTS)
    ramp_travel(
        setpoint.pack(), start - setpoint.t0, stop - setpoint.t0, HORIZON, HOLD, DECAY, moved
    )
    return moved


class Brake:
    """Joint velocities to zero within ``acceleration`` and ``jerk`` (7,) (rad/s^2, rad/s^3,
    times :data:`BRAKE_SHARE` and :data:`TRACK_JERK_SHARE`): :func:`~.cycle_kernels.brake_step`."""

    def __init__(self, acceleration: NDArray[np.float64], jerk: NDArray[np.float64]) -> None:
        self.acceleration = BRAKE_SHARE * np.asarray(acceleration, dtype=float)
        self.jerk = TRACK_JERK_SHARE * np.asarray(jerk, dtype=float)

    def step(
        self, v: NDArray[np.float64], a: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The next cycle's velocity and acceleration (7,) from ``v`` and ``a`` (copies)."""
        v, a = np.array(v, dtype=float), np.array(a, dtype=float)
        brake_step(v, a, self.acceleration, self.jerk, CYCLE)
        return v, a


class Tracker:
    """A joint velocity that follows a reference ``(v_r, a_r)`` (7,) within ``acceleration``
    and ``jerk`` (7,) (times :data:`TRACK_SHARE` and :data:`TRACK_JERK_SHARE`), with the gain
    :data:`TRACK_GAIN`: :func:`~.cycle_kernels.tracker_step`. In the cycle its reference is
    kept within ``velocity`` (7,) rad/s (the arm's velocity limits, times :data:`TRACK_SHARE`;
    None: no cap) and inside ``envelope`` (the arm's position-based velocity envelope, times
    :data:`TRACK_SHARE`; None: none) at the robot's ``q_d`` and ``q``, :data:`LOOKAHEAD` ahead."""

    def __init__(
        self,
        acceleration: NDArray[np.float64],
        jerk: NDArray[np.float64],
        envelope: VelocityEnvelope | None = None,
        velocity: NDArray[np.float64] | None = None,
    ) -> None:
        cap = np.full(JOINTS, np.inf) if velocity is None else np.asarray(velocity, dtype=float)
        if cap.shape != (JOINTS,) or np.any(np.isnan(cap)) or np.any(cap <= 0.0):
            raise ScenarioError(f"the velocity limits must be {JOINTS} numbers > 0, got {cap}")
        #: The reference's velocity cap (7,) rad/s.
        self.velocity = TRACK_SHARE * cap
        self.acceleration = TRACK_SHARE * np.asarray(acceleration, dtype=float)
        self.jerk_step = TRACK_JERK_SHARE * np.asarray(jerk, dtype=float) * CYCLE
        whole = VelocityEnvelope.none(JOINTS) if envelope is None else envelope
        shrunk = whole.shrunk(1.0 - TRACK_SHARE, 0.0)
        #: The envelope the reference keeps: its deceleration at most ENVELOPE_SHARE of the
        #: tracker's acceleration (the FR3's joints 5 and 7 publish 17 rad/s^2, above their 10:
        #: a joint on that curve could not brake as fast as it shrinks).
        self.envelope = VelocityEnvelope.of(
            shrunk.q_lower, shrunk.q_upper, shrunk.offset,
            np.minimum(shrunk.deceleration, ENVELOPE_SHARE * self.acceleration),
        )  # fmt: skip

    def step(
        self,
        v: NDArray[np.float64],
        a: NDArray[np.float64],
        v_r: NDArray[np.float64],
        a_r: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The next cycle's velocity and acceleration (7,) from ``v`` and ``a`` (copies)."""
        v, a = np.array(v, dtype=float), np.array(a, dtype=float)
        unbounded = np.full(JOINTS, np.inf)
        tracker_step(
            v, a, np.asarray(v_r, dtype=float), np.asarray(a_r, dtype=float),
            self.acceleration, self.jerk_step, TRACK_GAIN, CYCLE, -unbounded, unbounded,
        )  # fmt: skip
        return v, a


#: Why an arm brakes, by :mod:`~.cycle_kernels` code (the watchdog's adds the age).
BRAKING_REASONS = {STOP_REQUESTED: "stop requested", OTHER_STOPPED: "the other arm stopped"}


class ArmCycle:
    """The cycle of one arm (module docstring). ``index``: 0 left, 1 right; ``setpoints`` and
    ``states``: its shared blocks; ``flags``: the pair's (view); ``brake``, ``tracker``: its
    limits; ``log``: the preallocated buffer (rows, :data:`LOG_WIDTH`), filled from row ``row``.
    Everything a cycle touches is allocated here: a cycle (:meth:`__call__`) copies the fields
    its command needs into its state vector and runs :func:`~.cycle_kernels.cycle_command`;
    once the command is sent, :meth:`record` copies the rest, publishes and logs."""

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
        self.log, self.row, self.motion = log, row, motion
        self.sequence = -1.0
        self.slots = np.full((RING, Setpoint.SIZE), np.nan)
        self._incoming = np.empty(RING * Setpoint.SIZE)
        self.memory = np.zeros(MEMORY_SIZE)
        envelope = tracker.envelope
        self.limits = np.concatenate([
            tracker.acceleration, tracker.jerk_step, brake.acceleration, brake.jerk,
            envelope.q_lower, envelope.q_upper, envelope.offset, envelope.deceleration,
            tracker.velocity,
        ])  # fmt: skip
        self.constants = np.array(
            [LEAD, WATCHDOG, HORIZON, DECAY, TRACK_GAIN, GAIN, REST, CYCLE, LOOKAHEAD, HOLD]
        )
        self._scratch = np.zeros(5 * JOINTS)
        #: The command (7,) rad/s, rewritten every cycle (the backend sends it at once).
        self.command = np.zeros(JOINTS)
        self._values = np.zeros(STATE_SIZE)
        first, _ = STATE_FIELDS["tau_J"]
        last, length = STATE_FIELDS["wrench_ext"]
        #: The state vector's span tau_J, tau_ext and wrench_ext are copied into, in that order.
        self._rest = self._values[first : last + length]
        self._dq = state_field(self._values, "dq")
        self._t, self._compute, self._finished = 0.0, 0.0, False
        self._dq_d = state_field(self._values, "dq_d")
        self._q_d = state_field(self._values, "q_d")
        self._q = state_field(self._values, "q")
        self._command_field = state_field(self._values, "command")
        self._load_kernel()

    def _load_kernel(self) -> None:
        """Run the kernel once on scratch copies, so that numba loads (or compiles) it now, not
        in the motion's first cycle (0.1-0.3 s: the main process would take the arm for gone)."""
        cycle_command(
            0.0, self.slots.copy(), np.zeros_like(self.flags), self.index, self._dq_d.copy(),
            self._q_d.copy(), self._q.copy(),
            self.memory.copy(), self.limits, self.constants, self._scratch.copy(),
            self.command.copy(),
        )  # fmt: skip

    @property
    def velocity(self) -> NDArray[np.float64]:
        """The tracked velocity before the low-pass (7,) rad/s (a view)."""
        return self.memory[VELOCITY : VELOCITY + JOINTS]

    @property
    def braking(self) -> str | None:
        """Why the arm brakes (None: it follows the setter)."""
        code = int(self.memory[BRAKING])
        if code == FOLLOWING:
            return None
        if code == WATCHDOG_FIRED:
            return f"watchdog: the newest setpoint is {self.memory[WATCHDOG_AGE]:.3f} s old"
        return BRAKING_REASONS[code]

    def __call__(self, state: RobotStateLike, duration: float) -> tuple[NDArray[np.float64], bool]:
        """One cycle on libfranka's ``state``: the command (7,) rad/s (:attr:`command`, valid
        until the next cycle) and whether it is the motion's last. Only what the command needs
        is read here (``q``, ``q_d``, ``dq_d``, the time); :meth:`record` does the rest once the
        command is sent."""
        start = time.perf_counter()
        self._q[:] = state.q
        self._q_d[:] = state.q_d
        self._dq_d[:] = state.dq_d
        self._t = t = seconds(state.time)
        got = self.setpoints.read_into(self._incoming, self.sequence)
        if got is not None:
            self.sequence = got
            self.slots.reshape(-1)[:] = self._incoming
        self._finished = bool(cycle_command(
            t, self.slots, self.flags, self.index, self._dq_d, self._q_d, self._q, self.memory,
            self.limits, self.constants, self._scratch, self.command,
        ))  # fmt: skip
        self._compute = time.perf_counter() - start
        return self.command, self._finished

    def record(self, state: RobotStateLike, duration: float) -> None:
        """After the cycle's command is sent: the rest of ``state`` (``dq``, ``tau_J``, the
        external torques and wrench, the success rate) and the command into the published
        state and the log's row; ``compute`` is the time :meth:`__call__` took."""
        values = self._values
        self._rest[:] = [  # one conversion: these fields lie side by side (shared.STATE_FIELDS)
            *state.tau_J, *state.tau_ext_hat_filtered, *state.O_F_ext_hat_K,
        ]  # fmt: skip
        self._dq[:] = state.dq
        self._command_field[:] = self.command
        phase = Phase.MOVING if self.memory[BRAKING] == FOLLOWING else Phase.BRAKING
        rate = float(state.control_command_success_rate)
        values[:5] = (self._t, duration, rate, self._compute, phase)
        self.states.write(values)
        if self.row < len(self.log):
            row = self.log[self.row]
            row[:STATE_SIZE] = values
            row[STATE_SIZE : STATE_SIZE + JOINTS] = self.memory[VELOCITY : VELOCITY + JOINTS]
            row[-1] = self.motion
            self.row += 1
