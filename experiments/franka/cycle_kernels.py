"""The arithmetic of one arm's 1 kHz cycle, compiled (numba): the setter's ramp at an instant,
the tracker, the brake and libfranka's low-pass, on preallocated 7-vectors, so that a cycle
allocates nothing and costs microseconds (docs/real-robot.md, "One arm's cycle").

Every formula here has this one implementation: :mod:`experiments.franka.arm_cycle` calls
:func:`cycle_command` once per cycle, and its ``Brake`` and ``Tracker`` (the tests' handles) call
:func:`brake_step` and :func:`tracker_step`.

The cycle's memory is one float64 vector (:data:`MEMORY_SIZE`, offsets below): the tracked
velocity and acceleration (before the low-pass), the last command sent, whether there is one,
why the arm brakes (a :data:`FOLLOWING` ... :data:`WATCHDOG_FIRED` code) and, when the watchdog
fired, the newest setpoint's age. Its limits are another (:data:`LIMITS_SIZE`): the tracker's
acceleration and jerk step per cycle, the brake's acceleration and jerk.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from wbc.limits.envelope_bounds import envelope_upper
from wbc.limits.viability import settle_velocity

Vector = NDArray[np.float64]

#: Joints per arm, values per setpoint ramp (``t0``, ``v`` (7,), ``a`` (7,), its duration).
JOINTS = 7
RAMP = 2 + 2 * JOINTS
#: The ramp's duration's place in its values.
RAMP_DURATION = 1 + 2 * JOINTS

#: The memory's offsets: tracked velocity, tracked acceleration, last command (7 each), then
#: one value each: a last command exists (1.0), the braking code, the watchdog's age (s).
VELOCITY, ACCELERATION, LAST = 0, 7, 14
HAS_LAST, BRAKING, AGE = 21, 22, 23
MEMORY_SIZE = 24
#: The limits' offsets (7 each): tracker acceleration, tracker jerk step (rad/s^2 per cycle),
#: brake acceleration, brake jerk, then the position-based velocity envelope the tracker's
#: reference keeps (:mod:`wbc.limits.envelope`): reference positions lower and upper (rad;
#: -inf / inf: none), velocity offset (rad/s), deceleration (rad/s^2), then the flat velocity
#: cap of the reference (rad/s; inf: none).
TRACK_ACCELERATION, TRACK_JERK_STEP, BRAKE_ACCELERATION, BRAKE_JERK = 0, 7, 14, 21
ENVELOPE_LOWER, ENVELOPE_UPPER, ENVELOPE_OFFSET, ENVELOPE_DECELERATION = 28, 35, 42, 49
VELOCITY_CAP = 56
LIMITS_SIZE = 63

#: The braking codes: following the setter, a stop requested by the main process, the other
#: arm stopped, the watchdog fired (the newest setpoint too old).
FOLLOWING, STOP_REQUESTED, OTHER_STOPPED, WATCHDOG_FIRED = 0, 1, 2, 3
#: The pair's flag slots: the main process's stop request, then one fault flag per arm.
FLAG_STOP = 0


@njit(cache=True)
def ramp_at(slots: Vector, t: float) -> int:
    """The slot of the ring ``slots`` (RING, RAMP) whose ramp ``t`` falls in: the largest
    ``t0 <= t`` (an empty slot's ``t0`` is NaN); -1 when none."""
    best, best_t0 = -1, -math.inf
    for slot in range(slots.shape[0]):
        t0 = slots[slot, 0]
        if t0 <= t and t0 > best_t0:
            best, best_t0 = slot, t0
    return best


@njit(cache=True)
def newest_stamp(slots: Vector) -> float:
    """The newest ramp's ``t0`` in ``slots`` (RING, RAMP) (s); NaN when the ring is empty."""
    newest = math.nan
    for slot in range(slots.shape[0]):
        t0 = slots[slot, 0]
        if not math.isnan(t0) and (math.isnan(newest) or t0 > newest):
            newest = t0
    return newest


@njit(cache=True)
def reference_into(
    ramp: Vector, t: float, horizon: float, hold: float, decay: float, v_r: Vector, a_r: Vector
) -> None:
    """The velocity ``v_r`` and acceleration ``a_r`` (7,) the ramp ``ramp`` (RAMP,) asks at
    ``t``: its own until its end (its duration, at most ``horizon`` s past its stamp), then its
    end velocity for ``hold`` s (a late setter's velocity is the one it asked), then a decay to
    rest with the time constant ``decay`` s, the same for every joint."""
    age = t - ramp[0]
    end = min(ramp[RAMP_DURATION], horizon)
    if age <= end:
        for k in range(JOINTS):
            a_r[k] = ramp[1 + JOINTS + k]
            v_r[k] = ramp[1 + k] + a_r[k] * age
        return
    scale = 1.0 if age <= end + hold else math.exp(-(age - end - hold) / decay)
    for k in range(JOINTS):
        v_r[k] = (ramp[1 + k] + ramp[1 + JOINTS + k] * end) * scale
        a_r[k] = 0.0 if scale == 1.0 else -v_r[k] / decay


@njit(cache=True)
def ramp_travel(ramp: Vector, start: float, stop: float, horizon: float, hold: float,
                decay: float, moved: Vector) -> None:  # fmt: skip
    """Add to ``moved`` (7,) rad the integral of :func:`reference_into`'s velocity over the
    ramp's ages ``[start, stop]`` (s, ``0 <= start <= stop``)."""
    end = min(ramp[RAMP_DURATION], horizon)
    for k in range(JOINTS):
        v, a = ramp[1 + k], ramp[1 + JOINTS + k]
        v_end = v + a * end
        a1, b1 = min(start, end), min(stop, end)  # the ramp itself
        total = v * (b1 - a1) + 0.5 * a * (b1 * b1 - a1 * a1)
        a2, b2 = min(max(start, end), end + hold), min(max(stop, end), end + hold)  # the hold
        total += v_end * (b2 - a2)
        a3, b3 = max(start, end + hold) - end - hold, max(stop, end + hold) - end - hold
        total += v_end * decay * (math.exp(-a3 / decay) - math.exp(-b3 / decay))  # the decay
        moved[k] += total


#: Bisection steps of the tracker's guard (the acceleration interval shrinks 2^-30 times).
GUARD_STEPS = 30


@njit(cache=True)
def settled(v: float, x: float, step: float, cycle: float) -> float:
    """The velocity (rad/s) a joint at ``v`` settles at after one cycle at the acceleration
    ``x`` (rad/s^2), then ``x`` ramped to zero by ``step`` per cycle (:func:`settle_velocity`)."""
    return settle_velocity(v + x * cycle, x, cycle, step)


@njit(cache=True)
def guarded_acceleration(
    v: float, a: float, a_next: float, step: float, limit: float, cycle: float,
    lower: float, upper: float,
) -> float:  # fmt: skip
    """``a_next`` (rad/s^2) moved, within a jerk ``step`` of ``a``, so that the velocity it
    leaves once ramped back to zero at the jerk limit (:func:`settle_velocity` from
    ``v + a_next cycle``) stays within ``[lower, upper]`` (rad/s): the tracked velocity never
    runs past its band, whatever its reference asks. When no acceleration within the step can,
    the one that turns hardest back into the band."""

    low, high = max(a - step, -limit), min(a + step, limit)
    if settled(v, a_next, step, cycle) > upper:
        if settled(v, low, step, cycle) > upper:
            return low
        good, bad = low, a_next
        for _ in range(GUARD_STEPS):
            middle = 0.5 * (good + bad)
            if settled(v, middle, step, cycle) > upper:
                bad = middle
            else:
                good = middle
        return good
    if settled(v, a_next, step, cycle) < lower:
        if settled(v, high, step, cycle) < lower:
            return high
        good, bad = high, a_next
        for _ in range(GUARD_STEPS):
            middle = 0.5 * (good + bad)
            if settled(v, middle, step, cycle) < lower:
                bad = middle
            else:
                good = middle
        return good
    return a_next


@njit(cache=True)
def tracker_step(
    v: Vector,
    a: Vector,
    v_r: Vector,
    a_r: Vector,
    acceleration: Vector,
    jerk_step: Vector,
    gain: float,
    cycle: float,
    lower: Vector,
    upper: Vector,
) -> None:
    """One cycle of the tracker, in place on ``v``, ``a`` (7,): the acceleration wanted,
    ``a_r + gain (v_r - v)`` clipped to ``acceleration``, is approached by at most
    ``jerk_step`` (rad/s^2 per cycle) and kept where the velocity stays within its band
    ``[lower, upper]`` (7,) rad/s (:func:`guarded_acceleration`); then ``v += a cycle``."""
    for k in range(JOINTS):
        limit = acceleration[k]
        wanted = min(max(a_r[k] + gain * (v_r[k] - v[k]), -limit), limit)
        step = jerk_step[k]
        a_next = a[k] + min(max(wanted - a[k], -step), step)
        a[k] = guarded_acceleration(v[k], a[k], a_next, step, limit, cycle, lower[k], upper[k])
        v[k] = v[k] + a[k] * cycle


@njit(cache=True)
def brake_step(v: Vector, a: Vector, acceleration: Vector, jerk: Vector, cycle: float) -> None:
    """One cycle of the brake, in place on ``v``, ``a`` (7,): per joint the acceleration moves,
    by at most ``jerk cycle``, towards ``-sign(v) min(A, sqrt(2 J |v|))`` (the deceleration that
    still lands at rest without a jerk step) within ``acceleration``; a joint that would cross
    zero, or stands at zero, stops there."""
    for k in range(JOINTS):
        limit, velocity = acceleration[k], v[k]
        wanted = -np.sign(velocity) * min(limit, math.sqrt(2.0 * jerk[k] * abs(velocity)))
        step = jerk[k] * cycle
        a_next = min(max(a[k] + min(max(wanted - a[k], -step), step), -limit), limit)
        v_next = velocity + a_next * cycle
        if velocity == 0.0 or np.sign(v_next) != np.sign(velocity):
            v_next, a_next = 0.0, 0.0
        v[k], a[k] = v_next, a_next


@njit(cache=True)
def keep_in_envelope(
    v_r: Vector, a_r: Vector, p: Vector, limits: Vector, lower: Vector, upper: Vector
) -> None:
    """Clip the reference ``v_r`` (7,) to the flat velocity cap of ``limits`` (a late setter's
    ramp, extrapolated at constant acceleration, would otherwise run past the robot's velocity
    limit; a capped joint's ``a_r`` becomes 0), then to the envelope at positions ``p`` (7,)
    rad; a joint clipped there gets the curve's own reference acceleration along the motion at
    the bound's speed, ``-D v / (|v| + offset)`` with ``v`` the bound (``d/dt`` of
    ``sqrt(2 D (q_upper - q)) - offset`` at ``dq/dt = v``), so that the tracker follows the
    curve without a lag. The band ``[lower, upper]`` (7,) rad/s is narrowed to the cap and the
    envelope at ``p``: the tracked velocity's own bounds (:func:`tracker_step`)."""
    for k in range(JOINTS):
        cap = limits[VELOCITY_CAP + k]
        if abs(v_r[k]) > cap:
            v_r[k], a_r[k] = math.copysign(cap, v_r[k]), 0.0
        offset, deceleration = limits[ENVELOPE_OFFSET + k], limits[ENVELOPE_DECELERATION + k]
        upper_bound = envelope_upper(p[k], limits[ENVELOPE_UPPER + k], offset, deceleration)
        lower_bound = -envelope_upper(-p[k], -limits[ENVELOPE_LOWER + k], offset, deceleration)
        top = min(upper_bound, cap)
        bottom = max(lower_bound, -cap)
        upper[k], lower[k] = min(upper[k], top), max(lower[k], bottom)
        if v_r[k] > upper_bound:
            v_r[k] = upper_bound
            a_r[k] = -deceleration * max(upper_bound, 0.0) / (abs(upper_bound) + offset)
        elif v_r[k] < lower_bound:
            v_r[k] = lower_bound
            a_r[k] = -deceleration * min(lower_bound, 0.0) / (abs(lower_bound) + offset)


@njit(cache=True)
def cycle_command(
    t: float,
    slots: Vector,
    flags: Vector,
    index: int,
    dq_d: Vector,
    q_d: Vector,
    q: Vector,
    memory: Vector,
    limits: Vector,
    constants: Vector,
    scratch: Vector,
    command: Vector,
) -> bool:
    """One cycle's arithmetic at the arm's time ``t`` (s): the command (7,) into ``command`` and
    whether it is the motion's last (an exact zero, braked to rest).

    ``slots``: the setpoint ring (RING, RAMP); ``flags``: the pair's (stop, left fault, right
    fault), this arm's fault raised when its watchdog fires; ``index``: 0 left, 1 right;
    ``dq_d``: the robot's (7,), the low-pass's start on the motion's first cycle; ``q_d``, ``q``:
    the robot's setpoint and measured positions (7,), where the envelope is taken (each
    ``lookahead`` s ahead at the tracked velocity; the tighter of the two bounds: a robot may
    judge its envelope at either, franka-sim at ``q``);
    ``memory``, ``limits``: the module docstring's vectors; ``constants``: (lead, watchdog,
    horizon, decay, tracker gain, low-pass gain, rest, cycle, lookahead, hold); ``scratch``: (35,)
    working space (the reference, the envelope's positions, the velocity band).
    """
    lead, watchdog, horizon, decay = constants[0], constants[1], constants[2], constants[3]
    gain, lowpass, rest, cycle = constants[4], constants[5], constants[6], constants[7]
    lookahead, hold = constants[8], constants[9]
    v = memory[VELOCITY : VELOCITY + JOINTS]
    a = memory[ACCELERATION : ACCELERATION + JOINTS]
    last = memory[LAST : LAST + JOINTS]
    played = t - lead
    if memory[BRAKING] == FOLLOWING:
        newest = newest_stamp(slots)
        if flags[FLAG_STOP] != 0.0:
            memory[BRAKING] = STOP_REQUESTED
        elif flags[2 - index] != 0.0:  # the other arm's fault slot (1 + other index)
            memory[BRAKING] = OTHER_STOPPED
        elif not math.isnan(newest) and played - newest > watchdog:
            memory[BRAKING], memory[AGE] = WATCHDOG_FIRED, played - newest
            flags[1 + index] = 1.0
    v_r, a_r = scratch[:JOINTS], scratch[JOINTS : 2 * JOINTS]
    if memory[BRAKING] == FOLLOWING:
        v_r[:] = 0.0  # no ramp yet: hold still
        a_r[:] = 0.0
        slot = ramp_at(slots, played)
        if slot >= 0:
            reference_into(slots[slot], played, horizon, hold, decay, v_r, a_r)
        ahead = scratch[2 * JOINTS : 3 * JOINTS]
        lower, upper = scratch[3 * JOINTS : 4 * JOINTS], scratch[4 * JOINTS : 5 * JOINTS]
        lower[:] = -math.inf
        upper[:] = math.inf
        for k in range(JOINTS):
            ahead[k] = q_d[k] + v[k] * lookahead
        keep_in_envelope(v_r, a_r, ahead, limits, lower, upper)
        for k in range(JOINTS):
            ahead[k] = q[k] + v[k] * lookahead
        keep_in_envelope(v_r, a_r, ahead, limits, lower, upper)
        tracker_step(
            v, a, v_r, a_r,
            limits[TRACK_ACCELERATION : TRACK_ACCELERATION + JOINTS],
            limits[TRACK_JERK_STEP : TRACK_JERK_STEP + JOINTS], gain, cycle, lower, upper,
        )  # fmt: skip
    else:
        brake_step(
            v, a, limits[BRAKE_ACCELERATION : BRAKE_ACCELERATION + JOINTS],
            limits[BRAKE_JERK : BRAKE_JERK + JOINTS], cycle,
        )  # fmt: skip
    if memory[HAS_LAST] == 0.0:
        last[:] = dq_d
        memory[HAS_LAST] = 1.0
    resting = memory[BRAKING] != FOLLOWING
    for k in range(JOINTS):
        command[k] = last[k] + lowpass * (v[k] - last[k])
        resting = resting and v[k] == 0.0 and abs(command[k]) < rest
    if resting:
        command[:] = 0.0
    last[:] = command
    return resting
