"""Swept ball-paddle contact between two control ticks, and the reflection at the paddle.

The report's test (IV.C) checks, once per tick, whether the ball lies in the paddle's plane and
within its radius. Sampled that way, a fast ball can jump through the plane between two ticks,
and a one-sided tolerance fires on a ball behind the paddle. Here the paddle centre and normal
are interpolated linearly over the tick and the ball follows its exact parabola, so the signed
distance of the ball to the plane is a cubic in the tick fraction; its roots are solved exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import (
    ArrayLike,
    BallState,
    as_unit_vector3,
    as_vector3,
    ballistic_state,
    check_positive,
    check_restitution,
)
from experiments.setter.physics.polynomials import real_roots

#: Roots this far outside [0, 1] (in tick fractions) still count, to survive rounding at the ends.
_FRACTION_SLACK = 1e-9
#: Safety factor of the no-root bound (covers (1 + slack)^3 and rounding many times over).
_ROOT_BOUND_MARGIN = 1.01


@dataclass(frozen=True, eq=False)
class PaddleContact:
    """The ball crossing the paddle's face from the front during one tick.

    Attributes
    ----------
    fraction : float
        Time of the crossing as a fraction of the tick, in [0, 1].
    point : np.ndarray, shape (3,)
        World position of the ball at the crossing (m).
    normal : np.ndarray, shape (3,)
        Unit paddle normal at the crossing (interpolated over the tick).
    paddle_velocity : np.ndarray, shape (3,)
        Velocity of the paddle centre over the tick (m/s).
    offset : float
        Distance from the crossing point to the paddle centre at the crossing (m).
    """

    fraction: float
    point: np.ndarray
    normal: np.ndarray
    paddle_velocity: np.ndarray
    offset: float

    def __post_init__(self) -> None:
        fraction = float(self.fraction)
        if not 0.0 <= fraction <= 1.0:
            raise ScenarioError(f"contact fraction must lie in [0, 1], got {self.fraction!r}")
        offset = float(self.offset)
        if not (math.isfinite(offset) and offset >= 0.0):
            raise ScenarioError(f"contact offset must be finite and >= 0, got {self.offset!r}")
        object.__setattr__(self, "fraction", fraction)
        object.__setattr__(self, "offset", offset)
        object.__setattr__(self, "point", as_vector3(self.point, "contact point"))
        object.__setattr__(self, "normal", as_unit_vector3(self.normal, "contact normal"))
        velocity = as_vector3(self.paddle_velocity, "paddle velocity")
        object.__setattr__(self, "paddle_velocity", velocity)


Triple = tuple[float, float, float]


def _components(value: ArrayLike, name: str) -> Triple:
    """``value`` (3,) as three finite floats (:func:`as_vector3`'s checks; a float (3,) array,
    the usual argument, is read without a copy)."""
    if isinstance(value, np.ndarray) and value.shape == (3,) and value.dtype == np.float64:
        x, y, z = value.tolist()
        if math.isfinite(x + y + z):
            return x, y, z
    x, y, z = as_vector3(value, name).tolist()
    return x, y, z


def _unit_components(value: ArrayLike, name: str) -> Triple:
    """``value`` (3,) renormalised, as three floats (:func:`as_unit_vector3`'s checks and
    rounding)."""
    x, y, z = _components(value, name)
    norm = math.sqrt(x * x + y * y + z * z)
    if abs(norm - 1.0) > 1e-6:
        as_unit_vector3(value, name)  # raises, naming the problem
    return x / norm, y / norm, z / norm


def _dot(a: Triple, b: Triple) -> float:
    """``a . b``, summed in the order NumPy's ``@`` sums a (3,) pair (the same rounding)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _no_root_near_the_tick(cubic: tuple[float, float, float, float]) -> bool:
    """True when the cubic (highest power first) certainly has no root with s in [0, 1].

    For |s| <= 1 + slack, |d(s) - d(0)| <= (1 + slack)^3 (|c3| + |c2| + |c1|); when |d(0)|
    exceeds that bound (with a wide margin for rounding) d keeps its sign over the tick, so the
    root search would find nothing in the tick. Exact early exit: no contact is ever missed.
    """
    return abs(cubic[3]) > _ROOT_BOUND_MARGIN * (abs(cubic[0]) + abs(cubic[1]) + abs(cubic[2]))


def _real_roots_in_tick(coefficients: np.ndarray) -> list[float]:
    """Sorted real roots in [0, 1] (tick fractions) of the polynomial, highest power first."""
    return [
        min(max(s, 0.0), 1.0)
        for s in real_roots(coefficients)
        if -_FRACTION_SLACK <= s <= 1.0 + _FRACTION_SLACK
    ]


def detect_paddle_contact(
    ball_before: BallState,
    dt: float,
    gravity: float,
    center_before: ArrayLike,
    normal_before: ArrayLike,
    center_after: ArrayLike,
    normal_after: ArrayLike,
    radius: float,
) -> PaddleContact | None:
    """Find the first time in the tick at which the ball crosses the paddle disk from the front.

    Over the tick fraction s in [0, 1] the paddle centre is c(s) = (1 - s) c0 + s c1, its
    normal n(s) is the renormalised (1 - s) n0 + s n1, and the ball follows its exact parabola
    p(s). The signed distance d(s) = n(s) . (p(s) - c(s)) has the sign of a cubic in s, solved
    with ``numpy.roots``. A root counts when d decreases through it (the ball approaches from
    the normal's side, relative normal velocity < 0) and the crossing point lies within
    ``radius`` of c(s). A ball moving through the plane from behind, or grazing it, never counts.

    Parameters
    ----------
    ball_before : BallState
        Ball at the start of the tick.
    dt : float
        Tick length (s), > 0.
    gravity : float
        Gravitational acceleration along -z (m/s^2), > 0.
    center_before, center_after : array_like, shape (3,)
        Paddle centre at the start and end of the tick (m).
    normal_before, normal_after : array_like, shape (3,)
        Unit paddle normal at the start and end of the tick; they must differ by < 90 degrees.
    radius : float
        Paddle radius (m), > 0.

    Returns
    -------
    PaddleContact or None
        The first crossing within the radius, or None if the ball does not hit the paddle.
    """
    duration = check_positive(dt, "dt")
    g = check_positive(gravity, "gravity")
    paddle_radius = check_positive(radius, "radius")
    c0 = _components(center_before, "center_before")
    c1 = _components(center_after, "center_after")
    n0 = _unit_components(normal_before, "normal_before")
    n1 = _unit_components(normal_after, "normal_after")
    if _dot(n0, n1) <= 0.0:
        raise ScenarioError(
            f"the paddle normal must turn by less than 90 degrees within one tick, "
            f"got {list(n0)} then {list(n1)}"
        )
    # Unnormalised normal m(s) = a0 + a1 s; ball relative to centre r(s) = b0 + b1 s + b2 s^2
    # (in floats, each operation as NumPy would round it on the (3,) arrays).
    p, v = ball_before.position.tolist(), ball_before.velocity.tolist()
    a0 = n0
    a1 = (n1[0] - n0[0], n1[1] - n0[1], n1[2] - n0[2])
    b0 = (p[0] - c0[0], p[1] - c0[1], p[2] - c0[2])
    moved = (c1[0] - c0[0], c1[1] - c0[1], c1[2] - c0[2])
    b1 = (v[0] * duration - moved[0], v[1] * duration - moved[1], v[2] * duration - moved[2])
    b2 = (0.0, 0.0, -0.5 * g * duration * duration)
    terms = (_dot(a1, b2), _dot(a0, b2) + _dot(a1, b1), _dot(a0, b1) + _dot(a1, b0), _dot(a0, b0))
    if _no_root_near_the_tick(terms):
        return None  # the usual case: the ball is far from the paddle's plane
    cubic = np.array(terms)
    slope = np.polyder(cubic)
    start, shift = np.array(c0), np.array(moved)
    paddle_velocity = shift / duration
    for s in _real_roots_in_tick(cubic):
        if float(np.polyval(slope, s)) >= 0.0:
            continue  # leaving the front, entering from behind, or grazing
        point = ballistic_state(ball_before, s * duration, g).position
        center = start + s * shift
        offset = float(np.linalg.norm(point - center))
        if offset <= paddle_radius:
            normal = np.array(a0) + s * np.array(a1)
            return PaddleContact(s, point, normal / np.linalg.norm(normal), paddle_velocity, offset)
    return None


def reflect_velocity(
    v: ArrayLike,
    n: ArrayLike,
    paddle_velocity: ArrayLike | None = None,
    restitution: float = 1.0,
) -> np.ndarray:
    """Reflect a ball velocity at a plane: v' = v - (1 + e) (v . n) n (report IV.E for e = 1).

    Parameters
    ----------
    v : array_like, shape (3,)
        Ball velocity before the bounce (m/s).
    n : array_like, shape (3,)
        Unit plane normal (norm within 1e-6 of 1; it is renormalised).
    paddle_velocity : array_like, shape (3,), optional
        Velocity of the plane (m/s). If given, the velocity relative to the plane is reflected
        and the plane velocity added back; if None the plane is taken as static.
    restitution : float
        Coefficient e in [0, 1] scaling the normal component of the (relative) velocity.

    Returns
    -------
    np.ndarray, shape (3,)
        Ball velocity after the bounce (m/s).
    """
    velocity = as_vector3(v, "ball velocity")
    normal = as_unit_vector3(n, "paddle normal")
    e = check_restitution(restitution)
    plane_velocity = (
        np.zeros(3) if paddle_velocity is None else as_vector3(paddle_velocity, "paddle velocity")
    )
    relative = velocity - plane_velocity
    reflected = relative - (1.0 + e) * float(relative @ normal) * normal
    return reflected + plane_velocity


@dataclass(frozen=True, eq=False)
class PaddleBounce:
    """A ball's bounce at a paddle contact within one tick.

    Attributes
    ----------
    at_contact : BallState
        The ball at the contact, before the bounce.
    velocity_after : np.ndarray, shape (3,)
        Its velocity just after the bounce (m/s).
    end : BallState
        The ball at the end of the tick (table and floor bounces not resolved).
    """

    at_contact: BallState
    velocity_after: np.ndarray
    end: BallState


def paddle_bounce(
    ball_before: BallState,
    dt: float,
    gravity: float,
    contact: PaddleContact,
    restitution: float = 1.0,
    paddle_velocity_aware: bool = True,
) -> PaddleBounce:
    """Fly to the contact, reflect the velocity there (:func:`reflect_velocity`), and fly the
    rest of the tick: the one bounce of the ball at the paddle. See
    :func:`resolve_paddle_contact` for the parameters."""
    duration = check_positive(dt, "dt")
    g = check_positive(gravity, "gravity")
    contact_time = contact.fraction * duration
    at_contact = ballistic_state(ball_before, contact_time, g)
    plane_velocity = contact.paddle_velocity if paddle_velocity_aware else None
    bounced = reflect_velocity(at_contact.velocity, contact.normal, plane_velocity, restitution)
    end = ballistic_state(BallState(at_contact.position, bounced), duration - contact_time, g)
    return PaddleBounce(at_contact, bounced, end)


def resolve_paddle_contact(
    ball_before: BallState,
    dt: float,
    gravity: float,
    contact: PaddleContact,
    paddle_velocity_aware: bool = False,
    restitution: float = 1.0,
) -> BallState:
    """Fly to the contact, reflect the velocity there, and fly the rest of the tick.

    Parameters
    ----------
    ball_before : BallState
        Ball at the start of the tick (the one passed to ``detect_paddle_contact``).
    dt : float
        Tick length (s), > 0.
    gravity : float
        Gravitational acceleration along -z (m/s^2), > 0.
    contact : PaddleContact
        The contact found in this tick.
    paddle_velocity_aware : bool
        If True, reflect in the frame of the moving paddle centre (``contact.paddle_velocity``);
        if False (the report's rule), treat the paddle as static.
    restitution : float
        Coefficient in [0, 1] scaling the normal component at the bounce.

    Returns
    -------
    BallState
        Ball at the end of the tick. Table and floor bounces in the rest of the tick are not
        resolved here.
    """
    bounce = paddle_bounce(ball_before, dt, gravity, contact, restitution, paddle_velocity_aware)
    return bounce.end
