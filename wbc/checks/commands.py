"""Would a robot accept this command stream? Joint limits checked the way Franka's FCI does.

The rules (libfranka's joint-velocity interface, one command per tick of ``dt`` s):

* the commanded velocity ``q_dot_k`` within ``[-velocity, velocity]``;
* its backward difference ``(q_dot_k - q_dot_{k-1}) / dt`` within ``[-acceleration,
  acceleration]``, and that one's backward difference within ``[-jerk, jerk]``, from rest:
  ``q_dot_{-1} = 0`` and the acceleration before the first command 0;
* the motion ends at rest: the last command exactly zero;
* the positions inside ``[q_min, q_max]``;
* with an envelope (an FR3's), each command within it at the position it is issued from.

A value counts as a violation only beyond ``limit * (1 + tolerance)`` (positions: beyond the
bound by ``tolerance * (1 + |bound|)`` rad), so floating-point round-off of an exact command
(1e-16 relative, amplified by the two divisions by ``dt``) is not reported. The default
tolerance, 1e-9, is far below libfranka's own margin (it subtracts 1e-3 from its limits).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidArgumentError
from ..limits.envelope import VelocityEnvelope
from ..limits.kinematic import KinematicLimits
from ..validation import as_finite_matrix, as_finite_vector, as_positive


@dataclass(frozen=True)
class Violation:
    """One limit broken: at ``tick`` (``time = tick * dt`` s), coordinate ``joint``, ``limit``
    one of ``"position"``, ``"velocity"``, ``"acceleration"``, ``"jerk"``, ``"rest"``,
    ``"envelope"``; ``value``
    and the ``bound`` it broke (same unit; for ``"rest"``: the last command and 0)."""

    tick: int
    time: float
    joint: int
    limit: str
    value: float
    bound: float


@dataclass(frozen=True)
class CommandCheck:
    """The verdict on a command stream.

    ``executable`` when no limit is broken and the stream ends at rest. The ratios are the
    largest ``|value| / limit`` over ticks and coordinates (0 for an empty stream). At most
    ``max_violations`` violations are listed (``violation_count`` has them all), by tick.
    """

    executable: bool
    ends_at_rest: bool
    velocity_ratio_max: float
    acceleration_ratio_max: float
    jerk_ratio_max: float
    violations: tuple[Violation, ...]
    violation_count: int


def _rate_violations(
    values: NDArray[np.float64], limit: NDArray[np.float64], name: str, dt: float, tol: float
) -> tuple[float, list[Violation]]:
    ratio = np.abs(values) / limit
    ticks, joints = np.nonzero(ratio > 1.0 + tol)
    found = [
        Violation(int(k), k * dt, int(j), name, float(values[k, j]), float(limit[j]))
        for k, j in zip(ticks, joints, strict=True)
    ]
    return float(np.max(ratio, initial=0.0)), found


def check_commands(
    q_dot: ArrayLike,
    dt: float,
    limits: KinematicLimits,
    positions: ArrayLike | None = None,
    tolerance: float = 1e-9,
    max_violations: int = 100,
    initial_velocity: ArrayLike | None = None,
    initial_acceleration: ArrayLike | None = None,
    envelope: VelocityEnvelope | None = None,
) -> CommandCheck:
    """Check a command stream against ``limits`` (see the module docstring for the rules).

    Parameters
    ----------
    q_dot:
        The commands, shape ``(T, n)`` (rad/s), one per tick of ``dt`` s, the first from rest.
    positions:
        ``(T, n)``: the position at which each command was issued (rad); or ``(n,)``: the start,
        from which ``q_{k+1} = q_k + q_dot_k dt``. Either way the position after the last
        command is checked too. Omitted: positions are not checked.
    tolerance:
        Relative slack before a value counts as a violation (>= 0).
    initial_velocity, initial_acceleration:
        ``q_dot_{-1}`` and the acceleration before the first command (n,); zero (from rest) by
        default. Give them to check a window of a longer stream.
    envelope:
        A position-based velocity envelope (n,) (an FR3's): with ``positions``, every command
        must be within it at the position it is issued from (violations ``"envelope"``).
    """
    dt = as_positive(dt, "dt")
    commands = as_finite_matrix(q_dot, limits.size, "q_dot")
    if not 0.0 <= tolerance < 1.0:
        raise InvalidArgumentError(f"tolerance must be in [0, 1), got {tolerance}")
    n = limits.size
    v_start = np.zeros(n) if initial_velocity is None else initial_velocity
    a_start = np.zeros(n) if initial_acceleration is None else initial_acceleration
    v_before = as_finite_vector(v_start, n, "initial_velocity")
    a_before = as_finite_vector(a_start, n, "initial_acceleration")
    velocity = commands
    previous = np.vstack([v_before[None, :], commands[:-1]])
    acceleration = (velocity - previous) / dt
    acceleration_before = np.vstack([a_before[None, :], acceleration[:-1]])
    jerk = (acceleration - acceleration_before) / dt
    violations: list[Violation] = []
    ratios = []
    for values, limit, name in (
        (velocity, limits.velocity, "velocity"),
        (acceleration, limits.acceleration, "acceleration"),
        (jerk, limits.jerk, "jerk"),
    ):
        ratio, found = _rate_violations(values, limit, name, dt, tolerance)
        ratios.append(ratio)
        violations += found
    if positions is not None:
        path = _path(positions, commands, dt, n)
        violations += _position_violations(path, dt, limits, tolerance)
        if envelope is not None and commands.shape[0]:
            violations += _envelope_violations(path, commands, dt, envelope, tolerance)
    ends_at_rest = commands.shape[0] > 0 and not np.any(commands[-1])
    if not ends_at_rest:
        last = commands.shape[0] - 1
        for j in np.flatnonzero(commands[-1]) if last >= 0 else ():
            violations.append(Violation(last, last * dt, int(j), "rest", commands[-1, j], 0.0))
    violations.sort(key=lambda violation: (violation.tick, violation.joint))
    return CommandCheck(
        executable=ends_at_rest and not violations,
        ends_at_rest=ends_at_rest,
        velocity_ratio_max=ratios[0],
        acceleration_ratio_max=ratios[1],
        jerk_ratio_max=ratios[2],
        violations=tuple(violations[:max_violations]),
        violation_count=len(violations),
    )


def _path(
    positions: ArrayLike, commands: NDArray[np.float64], dt: float, n: int
) -> NDArray[np.float64]:
    """Positions ``(T + 1, n)``: before every command and after the last."""
    array = np.asarray(positions, dtype=float)
    if array.ndim == 1:
        start = as_finite_vector(array, n, "positions")
        steps = np.vstack([np.zeros((1, n)), commands * dt])
        return start + np.cumsum(steps, axis=0)
    issued = as_finite_matrix(array, n, "positions")
    if issued.shape[0] != commands.shape[0]:
        raise InvalidArgumentError(
            f"positions must have one row per command ({commands.shape[0]}), got {issued.shape[0]}"
        )
    return np.vstack([issued, issued[-1:] + commands[-1:] * dt]) if len(issued) else issued


def _position_violations(
    path: NDArray[np.float64], dt: float, limits: KinematicLimits, tolerance: float
) -> list[Violation]:
    """Positions of ``path`` (T + 1, n) outside the limits."""
    low = limits.q_min - tolerance * (1.0 + np.abs(limits.q_min))
    high = limits.q_max + tolerance * (1.0 + np.abs(limits.q_max))
    found = []
    for ticks, joints, bound in (
        (*np.nonzero(path < low), limits.q_min),
        (*np.nonzero(path > high), limits.q_max),
    ):
        for k, j in zip(ticks, joints, strict=True):
            found.append(Violation(int(k), k * dt, int(j), "position", path[k, j], bound[j]))
    return found


def _envelope_violations(
    path: NDArray[np.float64],
    commands: NDArray[np.float64],
    dt: float,
    envelope: VelocityEnvelope,
    tolerance: float,
) -> list[Violation]:
    """Commands above the envelope at the position each is issued from (libfranka's rule:
    ``robot_state.q_d``), beyond ``tolerance`` relative to ``1 + |bound|``."""
    t, n = commands.shape
    stacked = VelocityEnvelope.of(
        np.tile(envelope.q_lower, t), np.tile(envelope.q_upper, t),
        np.tile(envelope.offset, t), np.tile(envelope.deceleration, t),
    )  # fmt: skip
    lower, upper = (bound.reshape(t, n) for bound in stacked.bounds(path[:t].ravel()))
    found = []
    for bound, outside in (
        (upper, commands > upper + tolerance * (1.0 + np.abs(upper))),
        (lower, commands < lower - tolerance * (1.0 + np.abs(lower))),
    ):
        for k, j in zip(*np.nonzero(outside), strict=True):
            found.append(Violation(int(k), k * dt, int(j), "envelope", commands[k, j], bound[k, j]))
    return found
