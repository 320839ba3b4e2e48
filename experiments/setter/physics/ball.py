"""The ball world: exact ballistic flight with table-top and floor bounces (report IV.C).

The world frame is the centre of the table's bottom face, z up. The ball is a point mass; the
table is an axis-aligned box whose top face and the floor reflect the ball's z velocity. Bounces
are resolved at the exact crossing time inside a step, so a step conserves energy (restitution
1) and a fast ball cannot tunnel through the table top.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from experiments.setter.errors import ScenarioError

ArrayLike = Sequence[float] | np.ndarray

#: Upward speed (m/s) below which a bounce is treated as the ball coming to rest on the surface.
REST_SPEED = 1e-6
#: Upper bound on surface events resolved inside one step (a restitution below 1 can chatter).
MAX_EVENTS_PER_STEP = 10_000


def as_vector3(value: ArrayLike, name: str) -> np.ndarray:
    """Return ``value`` as a new read-only float array of shape (3,), or raise ``ScenarioError``."""
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ScenarioError(f"{name} must be 3 finite numbers, got {value!r}") from error
    if array.shape != (3,):
        raise ScenarioError(f"{name} must have shape (3,), got shape {array.shape}")
    x, y, z = array.tolist()
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ScenarioError(f"{name} must be finite, got {array}")
    array.setflags(write=False)
    return array


def as_unit_vector3(value: ArrayLike, name: str, tolerance: float = 1e-6) -> np.ndarray:
    """Return ``value`` (3,) renormalised; raise unless its norm is within ``tolerance`` of 1."""
    array = as_vector3(value, name)
    norm = math.sqrt(float(array @ array))
    if abs(norm - 1.0) > tolerance:
        raise ScenarioError(
            f"{name} must be a unit vector (norm 1 +- {tolerance}), got norm {norm}"
        )
    unit = array / norm
    unit.setflags(write=False)
    return unit


def check_positive(value: float, name: str) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise ``ScenarioError``."""
    number = float(value)
    if not (math.isfinite(number) and number > 0.0):
        raise ScenarioError(f"{name} must be a finite number > 0, got {value!r}")
    return number


def check_restitution(value: float) -> float:
    """Return ``value`` as a float if it lies in [0, 1], else raise ``ScenarioError``."""
    number = float(value)
    if not (math.isfinite(number) and 0.0 <= number <= 1.0):
        raise ScenarioError(f"restitution must lie in [0, 1], got {value!r}")
    return number


@dataclass(frozen=True)
class BallWorld:
    """Gravity, restitution and the table/floor geometry.

    Attributes
    ----------
    gravity : float
        Gravitational acceleration along -z (m/s^2), > 0. The report's slowed world uses 1.0.
    restitution : float
        Coefficient in [0, 1] scaling the z speed at a table or floor bounce.
    table_center : tuple of 3 floats
        Centre of the table box in the world frame (m).
    table_size : tuple of 3 floats
        Edge lengths of the table box along x, y, z (m), each > 0.
    floor_height : float
        Height of the floor plane (m); must lie below the table top.
    """

    gravity: float = 1.0
    restitution: float = 1.0
    table_center: tuple[float, float, float] = (0.0, 0.0, 0.5)
    table_size: tuple[float, float, float] = (1.0, 2.0, 1.0)
    floor_height: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "gravity", check_positive(self.gravity, "gravity"))
        object.__setattr__(self, "restitution", check_restitution(self.restitution))
        center = as_vector3(self.table_center, "table_center")
        size = as_vector3(self.table_size, "table_size")
        if np.any(size <= 0.0):
            raise ScenarioError(f"table_size must be > 0 along x, y and z, got {size}")
        floor = float(self.floor_height)
        if not math.isfinite(floor):
            raise ScenarioError(f"floor_height must be finite, got {self.floor_height!r}")
        object.__setattr__(self, "table_center", tuple(float(c) for c in center))
        object.__setattr__(self, "table_size", tuple(float(s) for s in size))
        object.__setattr__(self, "floor_height", floor)
        if self.table_top <= floor:
            raise ScenarioError(
                f"the table top (z = {self.table_top}) must lie above the floor (z = {floor})"
            )

    @property
    def table_top(self) -> float:
        """Height of the table's top face (m)."""
        return self.table_center[2] + 0.5 * self.table_size[2]

    def is_over_table(self, position: ArrayLike) -> bool:
        """Whether the (3,) position lies inside the table's x-y footprint (edges included)."""
        return bool(
            abs(position[0] - self.table_center[0]) <= 0.5 * self.table_size[0]
            and abs(position[1] - self.table_center[1]) <= 0.5 * self.table_size[1]
        )

    def time_to_leave_table(self, position: np.ndarray, velocity: np.ndarray) -> float:
        """Time (s) until a ball sliding at ``velocity`` leaves the footprint; inf if never."""
        exit_time = math.inf
        for axis in (0, 1):
            half = 0.5 * self.table_size[axis]
            speed = float(velocity[axis])
            relative = float(position[axis]) - self.table_center[axis]
            if speed > 0.0:
                exit_time = min(exit_time, max(0.0, (half - relative) / speed))
            elif speed < 0.0:
                exit_time = min(exit_time, max(0.0, (-half - relative) / speed))
        return exit_time


@dataclass(frozen=True, eq=False)
class BallState:
    """Position (3,) in m and velocity (3,) in m/s of the ball in the world frame (read-only)."""

    position: np.ndarray
    velocity: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", as_vector3(self.position, "ball position"))
        object.__setattr__(self, "velocity", as_vector3(self.velocity, "ball velocity"))


def _flown(position: list[float], velocity: list[float]) -> BallState:
    """A :class:`BallState` of the three coordinates of each, computed here from a valid state:
    read-only arrays without :class:`BallState`'s copies (an overflow to inf still raises)."""
    if not math.isfinite(sum(position) + sum(velocity)):  # NaN or inf (or a rare overflow)
        return BallState(np.array(position), np.array(velocity))  # raises, naming the problem
    state = object.__new__(BallState)
    position_array, velocity_array = np.array(position), np.array(velocity)
    position_array.setflags(write=False)
    velocity_array.setflags(write=False)
    object.__setattr__(state, "position", position_array)
    object.__setattr__(state, "velocity", velocity_array)
    return state


def ballistic_state(state: BallState, t: float, gravity: float) -> BallState:
    """Exact free flight for ``t`` s: p0 + v0 t - g t^2 / 2 e_z, v0 - g t e_z (m, m/s)."""
    g = check_positive(gravity, "gravity")
    duration = float(t)
    if not math.isfinite(duration):
        raise ScenarioError(f"flight time must be finite, got {t!r}")
    (x, y, z), (u, v, w) = state.position.tolist(), state.velocity.tolist()
    position = [
        x + u * duration,
        y + v * duration,
        z + w * duration - 0.5 * g * duration * duration,
    ]
    return _flown(position, [u, v, w - g * duration])


def _descending_crossing(z: float, vz: float, height: float, gravity: float) -> float:
    """Time >= 0 at which z + vz t - g t^2 / 2 falls through ``height``; inf if never."""
    discriminant = vz * vz + 2.0 * gravity * (z - height)
    if discriminant < 0.0:
        return math.inf
    root = (vz + math.sqrt(discriminant)) / gravity
    return root if root >= 0.0 else math.inf


def _with_z(state: BallState, z: float, vz: float) -> BallState:
    position, velocity = state.position.tolist(), state.velocity.tolist()
    position[2] = z
    velocity[2] = vz
    return _flown(position, velocity)


def step_ball(state: BallState, dt: float, world: BallWorld) -> BallState:
    """Advance the ball by ``dt`` seconds of exact flight with table-top and floor bounces.

    Each bounce happens at the exact time the ball falls through the table top (inside the
    table's footprint) or the floor: the z velocity is reversed and scaled by
    ``world.restitution`` there and the remaining time is flown again. A ball that starts inside
    the table or below the floor while moving down (it entered through a side face, which is
    not modelled, or was placed there) has its z velocity reversed at once, as in the report. A
    bounce slower than ``REST_SPEED`` leaves the ball sliding on the surface without friction.

    Parameters
    ----------
    state : BallState
        Ball at the start of the step.
    dt : float
        Step length (s), > 0.
    world : BallWorld
        Gravity, restitution and geometry.

    Returns
    -------
    BallState
        Ball at the end of the step.
    """
    remaining = check_positive(dt, "dt")
    g, top, floor = world.gravity, world.table_top, world.floor_height
    table_allowed = True
    for _ in range(MAX_EVENTS_PER_STEP):
        position = state.position.tolist()
        z, vz = position[2], float(state.velocity[2])
        over_table = world.is_over_table(position)
        support = top if over_table and z <= top else floor
        if vz < 0.0 and z < support:  # inside the table or under the floor, moving down
            state = _with_z(state, z, -world.restitution * vz)
            continue
        on_table = over_table and z == top
        if (on_table or z == floor) and abs(vz) <= REST_SPEED:  # resting: slide on the surface
            slide = remaining
            if on_table:
                slide = min(slide, world.time_to_leave_table(state.position, state.velocity))
            if slide > 0.0:
                moved = state.position + slide * state.velocity
                state = _with_z(BallState(moved, state.velocity), z, 0.0)
                remaining -= slide
                if remaining <= 0.0:
                    return state
            # It left the table's edge at the top: below the top until it bounces on the floor.
            table_allowed = False
            state = _with_z(state, z, 0.0)
            if slide > 0.0:
                continue
        table_time = math.inf
        if table_allowed:
            table_time = _descending_crossing(z, vz, top, g)
            if table_time <= remaining:
                landing = ballistic_state(state, table_time, g)
                if not world.is_over_table(landing.position):
                    table_time = math.inf
        floor_time = _descending_crossing(z, vz, floor, g)
        event_time = min(table_time, floor_time)
        if event_time > remaining:
            return ballistic_state(state, remaining, g)
        height = top if table_time <= floor_time else floor
        landing = ballistic_state(state, event_time, g)
        bounce_speed = -world.restitution * float(landing.velocity[2])
        state = _with_z(landing, height, bounce_speed if bounce_speed > REST_SPEED else 0.0)
        remaining -= event_time
        table_allowed = True
    return state
