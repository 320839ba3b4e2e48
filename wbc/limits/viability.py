"""Compiled kernels of :class:`~wbc.limits.motion.MotionLimit` (numba), one joint at a time.

Notation (one joint, one tick of ``dt`` s): ``p`` the position (rad), ``v`` the last command
(rad/s), ``a`` its backward difference (rad/s^2); a command ``u`` leads to ``p + u dt``, ``u``,
``(u - v) / dt``. ``A`` and ``J`` are the acceleration and jerk limits, ``c = J dt`` the largest
change of the acceleration in one tick. The derivation is in ``docs/panda-limits.md``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .envelope_bounds import envelope_excess_up

Vector = NDArray[np.float64]

#: Iterations of the bracketing search (Illinois steps, every fourth one a bisection).
_MAX_ITERATIONS = 80
#: The search stops at a passing command whose excess is this close to 0 (rad or rad/s).
_CLOSE_ENOUGH = 1e-12


@njit(cache=True)
def ramp_sum(a: float, c: float) -> float:
    """``sum_{k>=1} max(a - k c, 0)`` (rad/s^2): what a ramp of the acceleration from ``a`` down to
    0 at ``c`` per tick still adds (times ``dt``) to the velocity; 0 for ``a <= c``."""
    if a <= c:
        return 0.0
    m = math.ceil(a / c) - 1.0  # the k >= 1 with k c < a
    return m * a - c * m * (m + 1.0) * 0.5


@njit(cache=True)
def settle_velocity(v: float, a: float, dt: float, c: float) -> float:
    """The velocity (rad/s) at which the acceleration, ramped to 0 at the jerk limit, leaves the
    joint: ``v + dt sum_k sign(a) max(|a| - k c, 0)``. Nondecreasing in ``v`` and in ``a``."""
    if a >= 0.0:
        return v + dt * ramp_sum(a, c)
    return v - dt * ramp_sum(-a, c)


@njit(cache=True)
def excursion_up(v: float, a: float, dt: float, a_max: float, c: float) -> float:
    """Largest further displacement (rad, >= 0) under the hardest braking from ``(v, a)``.

    The hardest braking lowers the acceleration by ``c`` per tick down to ``-a_max`` and holds
    it; every feasible command sequence is pointwise above it, so no sequence stays lower. The
    result is nondecreasing in ``v`` and in ``a``.
    """
    best = 0.0
    position = 0.0
    velocity = v
    acceleration = a
    while acceleration > -a_max:  # the ramp: at most (a + a_max) / c + 1 ticks
        acceleration = max(acceleration - c, -a_max)
        velocity += acceleration * dt
        position += velocity * dt
        best = max(best, position)
    if velocity > 0.0:  # then -a_max: velocity - j a_max dt, j >= 1, while positive
        step = a_max * dt
        n = math.ceil(velocity / step) - 1.0
        best = max(best, position + dt * (n * velocity - step * n * (n + 1.0) * 0.5))
    return best


@njit(cache=True)
def upper_excess(
    p: float, v: float, u: float, dt: float, q_max: float, v_max: float, a_max: float, c: float,
    envelope: Vector,
) -> float:  # fmt: skip
    """How far the state after command ``u`` is beyond the upper-side conditions (> 0: out).

    ``max(u + dt ramp_sum(a) - v_max, p + u dt + excursion_up - q_max, envelope excess)`` with
    ``a = (u - v) / dt`` (the velocity's peak, the position's peak, the hardest braking above
    the position-based velocity envelope ``envelope = (q_ref, offset, deceleration)``; ``q_ref =
    inf``: none), nondecreasing in ``u`` (the envelope's in sign).
    """
    a = (u - v) / dt
    excess = u + dt * ramp_sum(a, c) - v_max  # the velocity's peak
    if q_max < math.inf:
        excess = max(excess, p + u * dt + excursion_up(u, a, dt, a_max, c) - q_max)
    if envelope[0] < math.inf:
        excess = max(
            excess,
            envelope_excess_up(p + u * dt, u, a, dt, a_max, c, envelope[0], envelope[1],
                               envelope[2]),
        )  # fmt: skip
    return excess


@njit(cache=True)
def bracket_point(low: float, high: float, f_low: float, f_high: float, iteration: int) -> float:
    """The next point of a bracketing search on ``[low, high]`` (``f_low < 0 < f_high``): the
    Illinois regula falsi point, with a bisection every fourth iteration or when it falls out."""
    x = 0.5 * (low + high)
    if iteration % 4 != 3 and f_high > f_low:
        x = (low * f_high - high * f_low) / (f_high - f_low)
        if not low < x < high:
            x = 0.5 * (low + high)
    return x


@njit(cache=True)
def bracket_update(
    low: float, high: float, f_low: float, f_high: float, side: int, x: float, f_x: float,
    x_is_low: bool,
) -> tuple[float, float, float, float, int]:  # fmt: skip
    """The bracket after evaluating ``f(x) = f_x``: ``x`` replaces the end it belongs to
    (``x_is_low``), and the other end's value is halved when the same end moved twice running
    (the Illinois rule, which keeps regula falsi from stalling). Returns the bracket and side."""
    if x_is_low:
        if side == -1:
            f_high *= 0.5
        return x, high, f_x, f_high, -1
    if side == 1:
        f_low *= 0.5
    return low, x, f_low, f_x, 1


@njit(cache=True)
def largest_command(
    p: float, v: float, low: float, high: float, dt: float,
    q_max: float, v_max: float, a_max: float, c: float, envelope: Vector,
) -> float:  # fmt: skip
    """The largest ``u`` in ``[low, high]`` with ``upper_excess(u) <= 0`` (``low`` if none).

    The excess is nondecreasing in ``u``, so every command in ``[low, result]`` passes too. The
    returned value is always one that was evaluated and passed (or ``low``): a certified point.
    """
    f_high = upper_excess(p, v, high, dt, q_max, v_max, a_max, c, envelope)
    if f_high <= 0.0:
        return high
    f_low = upper_excess(p, v, low, dt, q_max, v_max, a_max, c, envelope)
    if f_low > 0.0:
        return low
    side = 0
    for iteration in range(_MAX_ITERATIONS):
        if high - low <= 1e-13 * (1.0 + abs(low)) or f_low > -_CLOSE_ENOUGH:
            break
        x = bracket_point(low, high, f_low, f_high, iteration)
        f_x = upper_excess(p, v, x, dt, q_max, v_max, a_max, c, envelope)
        low, high, f_low, f_high, side = bracket_update(
            low, high, f_low, f_high, side, x, f_x, f_x <= 0.0
        )
    return low


@njit(cache=True)
def motion_interval(
    p: float, v: float, a: float, dt: float,
    q_min: float, q_max: float, v_max: float, a_max: float, j_max: float,
    up_side: Vector, down_side: Vector,
) -> tuple[float, float]:  # fmt: skip
    """One joint's box ``(low, high)`` (rad/s) of commands leading to admitted states.

    The acceleration/jerk interval ``[b_lo, b_hi]``, cut above by the upper-side conditions and
    below by their mirror image. From an admitted state ``low <= high`` (see the docs); from any
    other state the box is still a point or an interval (best effort). ``up_side`` and
    ``down_side`` (3,): the position-based velocity envelope of each side as
    :func:`upper_excess` reads it, ``(q_ref, offset, deceleration)``, the lower side mirrored
    (``-q_lower``; ``q_ref = inf``: none). The limits' table
    (:func:`~wbc.limits.boxes.limit_boxes`) calls it for every joint of a motion row.
    """
    c = j_max * dt
    b_lo = v + dt * max(a - c, -a_max)  # the hardest braking's first command
    b_hi = v + dt * min(a + c, a_max)
    if b_lo > b_hi:  # |a| > a_max + c: only outside the admitted set
        b_lo = b_hi = (v + dt * a_max) if a > 0.0 else (v - dt * a_max)
    high = largest_command(p, v, b_lo, b_hi, dt, q_max, v_max, a_max, c, up_side)
    low = -largest_command(-p, -v, -b_hi, -b_lo, dt, -q_min, v_max, a_max, c, down_side)
    if low <= high:
        return low, high
    middle = 0.5 * (low + high)  # only outside the admitted set
    return middle, middle


@njit(cache=True)
def state_excess(
    q: Vector, q_index: NDArray[np.int64], velocity: Vector, acceleration: Vector, dt: float,
    q_min: Vector, q_max: Vector, v_max: Vector, a_max: Vector, j_max: Vector,
    envelope: NDArray[np.float64],
) -> Vector:  # fmt: skip
    """Per joint (nv,): the largest excess over the admitted set's conditions, each divided by
    ``1 + |limit|`` (<= 0: admitted); ``envelope`` (nv, 4): per joint the position-based
    velocity envelope's lower and upper reference positions, offset and deceleration
    (references -inf / inf: none)."""
    n = q_index.shape[0]
    out = np.empty(n)
    for i in range(n):
        p = q[q_index[i]]
        v = velocity[i]
        a = acceleration[i]
        c = j_max[i] * dt
        excess = (abs(a) - a_max[i]) / (1.0 + a_max[i])
        if v_max[i] < math.inf:
            scale = 1.0 + v_max[i]
            excess = max(excess, (v + dt * ramp_sum(a, c) - v_max[i]) / scale)
            excess = max(excess, (-v_max[i] - v + dt * ramp_sum(-a, c)) / scale)
        if q_max[i] < math.inf:
            top = p + excursion_up(v, a, dt, a_max[i], c)
            excess = max(excess, (top - q_max[i]) / (1.0 + abs(q_max[i])))
        if q_min[i] > -math.inf:
            bottom = p - excursion_up(-v, -a, dt, a_max[i], c)
            excess = max(excess, (q_min[i] - bottom) / (1.0 + abs(q_min[i])))
        if envelope[i, 1] < math.inf:
            over = envelope_excess_up(
                p, v, a, dt, a_max[i], c, envelope[i, 1], envelope[i, 2], envelope[i, 3]
            )
            excess = max(excess, over / (1.0 + v_max[i]))
        if envelope[i, 0] > -math.inf:
            under = envelope_excess_up(
                -p, -v, -a, dt, a_max[i], c, -envelope[i, 0], envelope[i, 2], envelope[i, 3]
            )
            excess = max(excess, under / (1.0 + v_max[i]))
        out[i] = excess
    return out


@njit(cache=True)
def braking_commands(
    lower: Vector, upper: Vector, velocity: Vector, acceleration: Vector, dt: float,
    j_max: Vector, snap: float,
) -> Vector:  # fmt: skip
    """Per joint (nv,): the command of ``[lower, upper]`` whose settle velocity is 0 (the ramp
    that lands exactly at rest), clipped into the box; exactly 0 when that command and the box
    are within ``snap`` (rad/s) of 0 (the box may then be missed by ``snap``: round-off at a
    position limit can leave a box like ``[1e-16, ...]`` that would never let the joint rest)."""
    n = lower.shape[0]
    out = np.empty(n)
    for i in range(n):
        v = velocity[i]
        c = j_max[i] * dt
        low = lower[i]
        high = upper[i]
        f_low = settle_velocity(low, (low - v) / dt, dt, c)
        f_high = settle_velocity(high, (high - v) / dt, dt, c)
        if f_low >= 0.0:
            command = low
        elif f_high <= 0.0:
            command = high
        else:
            side = 0
            for iteration in range(_MAX_ITERATIONS):
                if high - low <= 1e-15 * (1.0 + abs(low)):
                    break
                x = bracket_point(low, high, f_low, f_high, iteration)
                f_x = settle_velocity(x, (x - v) / dt, dt, c)
                if f_x == 0.0:
                    low = high = x
                    break
                low, high, f_low, f_high, side = bracket_update(
                    low, high, f_low, f_high, side, x, f_x, f_x < 0.0
                )
            command = low if -f_low <= f_high else high
        if lower[i] <= snap and upper[i] >= -snap and abs(command) <= snap:
            command = 0.0
        out[i] = command
    return out
