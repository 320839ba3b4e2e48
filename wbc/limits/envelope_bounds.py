"""Compiled kernels of a position-based velocity envelope (numba), one joint at a time.

An FR3 bounds each joint's velocity by its position (libfranka ``joint_velocity_limits.h``,
``getUpperJointVelocityLimits``): towards the upper end the velocity may be at most

    ``upper(p) = max(0, -offset + sqrt(max(0, 2 deceleration (q_ref - p))))``

(``q_ref`` the envelope's upper reference position, rad; ``offset`` rad/s; ``deceleration``
rad/s^2), and mirrored towards the lower end; the flat velocity limit caps both. Here only the
position-dependent part is computed: :class:`~wbc.MotionLimit` caps the velocity itself.

The motion limit keeps a whole future inside the envelope: the hardest braking (see
:mod:`~wbc.limits.viability`) from the state a command leads to must stay under the curve
at every tick (``docs/panda-limits.md``, "The FR3's position-based velocity envelope").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Vector = NDArray[np.float64]


@njit(cache=True)
def envelope_upper(p: float, q_ref: float, offset: float, deceleration: float) -> float:
    """The largest velocity (rad/s, >= 0) the envelope allows at position ``p`` (rad) towards
    ``q_ref``; ``inf`` for ``q_ref = inf`` (no envelope). The lower side is
    ``-envelope_upper(-p, -q_ref_lower, offset, deceleration)``."""
    if q_ref == math.inf:
        return math.inf
    room = math.sqrt(max(0.0, 2.0 * deceleration * (q_ref - p)))
    return max(0.0, room - offset)


@njit(cache=True)
def _squared_gap(v: float, p: float, q_ref: float, offset: float, deceleration: float) -> float:
    """``(v + offset)^2 - 2 deceleration (q_ref - p)``: > 0 exactly where a velocity ``v > 0``
    is above the envelope at ``p`` (the form that is quadratic along a constant deceleration)."""
    return (v + offset) ** 2 - 2.0 * deceleration * (q_ref - p)


@njit(cache=True)
def envelope_excess_up(
    p: float, v: float, a: float, dt: float, a_max: float, c: float,
    q_ref: float, offset: float, deceleration: float,
) -> float:  # fmt: skip
    """How far (rad/s; > 0: out) the hardest braking from the state ``(p, v, a)`` goes above
    the upper envelope: the largest ``v_k - envelope_upper(p_k)`` over its ticks ``k >= 0`` with
    ``v_k > 0`` (the state itself first). ``-inf`` without an envelope.

    Nondecreasing in ``p``, ``v`` and ``a`` in sign (the hardest braking's positions and
    velocities are, and the envelope falls with the position), which is what the box's search
    needs. The jerk-limited ramp to ``-a_max`` is walked tick by tick (a few ticks); on the
    constant deceleration after it, ``_squared_gap`` is a quadratic in the tick, so its
    largest value (the sign of the excess) is at an end of the stretch or at the vertex.
    """
    if q_ref == math.inf:
        return -math.inf
    worst = v - envelope_upper(p, q_ref, offset, deceleration)
    position = p
    velocity = v
    acceleration = a
    while acceleration > -a_max:  # the ramp (a few ticks)
        if velocity <= 0.0 and acceleration <= 0.0:
            return worst  # falling from here on: never above the envelope again
        acceleration = max(acceleration - c, -a_max)
        velocity += acceleration * dt
        position += velocity * dt
        if velocity > 0.0:
            worst = max(worst, velocity - envelope_upper(position, q_ref, offset, deceleration))
    if velocity <= 0.0:
        return worst
    # then v_j = velocity - j step, p_j = position + dt (j velocity - step j (j + 1) / 2)
    step = a_max * dt
    last = math.ceil(velocity / step) - 1.0  # the ticks j >= 1 with v_j > 0
    if last < 1.0:
        return worst
    quadratic = a_max * dt * dt * (a_max - deceleration)
    linear = -2.0 * step * (velocity + offset) + 2.0 * deceleration * dt * velocity
    linear -= deceleration * a_max * dt * dt
    candidates = (1.0, last, 1.0, 1.0)
    if quadratic < 0.0:  # concave: the vertex may be inside
        vertex = min(max(-linear / (2.0 * quadratic), 1.0), last)
        candidates = (1.0, last, math.floor(vertex), math.ceil(vertex))
    best_gap = -math.inf
    best_j = 1.0
    for j in candidates:
        v_j = velocity - j * step
        p_j = position + dt * (j * velocity - step * j * (j + 1.0) * 0.5)
        gap = _squared_gap(v_j, p_j, q_ref, offset, deceleration)
        if gap > best_gap:
            best_gap = gap
            best_j = j
    v_j = velocity - best_j * step
    p_j = position + dt * (best_j * velocity - step * best_j * (best_j + 1.0) * 0.5)
    return max(worst, v_j - envelope_upper(p_j, q_ref, offset, deceleration))


@njit(cache=True)
def envelope_bounds(
    p: Vector, q_lower: Vector, q_upper: Vector, offset: Vector, deceleration: Vector
) -> tuple[Vector, Vector]:
    """The envelope's velocity bounds ``(lower, upper)`` (n,) rad/s at positions ``p`` (n,) rad,
    one joint per entry (``-inf`` / ``inf`` where a side has no envelope)."""
    n = p.shape[0]
    lower = np.empty(n)
    upper = np.empty(n)
    for i in range(n):
        upper[i] = envelope_upper(p[i], q_upper[i], offset[i], deceleration[i])
        lower[i] = -envelope_upper(-p[i], -q_lower[i], offset[i], deceleration[i])
    return lower, upper
