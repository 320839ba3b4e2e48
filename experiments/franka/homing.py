"""Homing: each arm moves slowly, within a small share of its limits, from where it stands to
the setter's start, through its own arm process (the same setpoints as the set), before the
paddle is mounted (Franka Desk cannot move a clamped pair).

The path is a minimum-jerk joint motion per arm, both arms sharing one duration, long enough
that every joint stays within :data:`SPEED_SHARE` of its velocity limit, :data:`ACCELERATION_SHARE`
of its acceleration limit and :data:`JERK_SHARE` of its jerk limit. The setpoints add a gentle
correction on the measured ``q`` (:data:`CORRECTION` per second), so the arm ends on the goal
however well its joints track the commanded velocity (franka-sim's arms move up to ~1.4 times
the integrated command when the machine is loaded).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .limits import ArmLimits
from .pair import ArmPair
from .shared import Setpoint

SPEED_SHARE = 0.2
ACCELERATION_SHARE = 0.1
JERK_SHARE = 0.01
#: The feedback gain on the measured position error (1/s).
CORRECTION = 4.0
#: How long (s) the arms hold the goal after the path, before braking.
SETTLE = 1.0


@dataclass(frozen=True)
class MinimumJerk:
    """``q(tau) = q0 + (q1 - q0) s(tau / duration)``, ``s(x) = 10x^3 - 15x^4 + 6x^5``; joints
    (n,) rad, ``duration`` s."""

    q0: NDArray[np.float64]
    q1: NDArray[np.float64]
    duration: float

    def at(self, tau: float) -> tuple[NDArray[np.float64], ...]:
        """Position (rad), velocity (rad/s) and acceleration (rad/s^2) at ``tau`` s, (n,) each."""
        x = min(max(tau / self.duration, 0.0), 1.0)
        span, T = self.q1 - self.q0, self.duration
        s = x**3 * (10 - 15 * x + 6 * x * x)
        ds = 30 * x * x * (1 - x) ** 2 / T
        dds = (60 * x - 180 * x * x + 120 * x**3) / T**2
        return self.q0 + span * s, span * ds, span * dds


def homing_duration(distance: NDArray[np.float64], limits: ArmLimits) -> float:
    """The shortest minimum-jerk duration (s, at least 1) over ``distance`` (7,) rad within the
    shares of ``limits`` (the module docstring): peaks 1.875 d/T, 5.774 d/T^2, 60 d/T^3."""
    d = np.abs(distance)
    candidates = [
        1.0,
        float(np.max(1.875 * d / (SPEED_SHARE * limits.velocity))),
        float(np.max(np.sqrt(5.774 * d / (ACCELERATION_SHARE * limits.acceleration)))),
        float(np.max(np.cbrt(60.0 * d / (JERK_SHARE * limits.jerk)))),
    ]
    return max(candidates)


@dataclass(frozen=True)
class Homing:
    """What a homing did: its ``duration`` (s) and the largest joint error at the end (rad)."""

    duration: float
    error: float


def home(
    pair: ArmPair, goal: NDArray[np.float64], limits: ArmLimits, tick: float = 0.002
) -> Homing:
    """Move both arms to ``goal`` (14,) rad, left first (module docstring)."""
    start = np.concatenate([state.field("q") for state in pair.read()])
    goal = np.asarray(goal, dtype=float)
    duration = max(homing_duration(goal[i : i + 7] - start[i : i + 7], limits) for i in (0, 7))
    paths = [MinimumJerk(start[i : i + 7], goal[i : i + 7], duration) for i in (0, 7)]
    origins = [state.time for state in pair.start_motion()]
    try:
        done = False
        while not done:
            pair.check_alive()
            done = True
            for i, state in enumerate(pair.newest()):
                tau = state.time - origins[i]
                q, v, a = paths[i].at(tau)
                v = v + CORRECTION * (q - state.field("q"))
                pair.write(i, Setpoint(state.time, v, a))
                done = done and tau > duration + SETTLE
            time.sleep(tick)
    finally:
        pair.stop_motion()
    pair.check_alive()
    reached = np.concatenate([state.field("q") for state in pair.read()])
    return Homing(duration, float(np.max(np.abs(reached - goal))) if reached.size else math.nan)
