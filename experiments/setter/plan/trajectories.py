"""Reference trajectories for the paddle: a position spline and an angular spline of the normal.

Both use the quintic rest-to-rest profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, whose velocity
and acceleration vanish at both ends (report III.B-C). Before t = 0 they hold the start, after
the duration they hold the end.

Given a start velocity (``v0`` / ``omega0``: the paddle's, when a plan is made while it moves,
e.g. just after an impact), they start from it instead of from rest: the quintic that matches
position and velocity at the start (acceleration 0) and rest at the end, so the reference asks
for no velocity step (a real arm cannot make one).

A position spline may also end moving (``vf``: the paddle's velocity at a set's impact, with
acceleration 0); it then coasts on at ``vf`` for :data:`COAST_TIME` s after its end (the ball
may come a little late) and holds there.
"""

from __future__ import annotations

import math

import numpy as np

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import ArrayLike, as_unit_vector3, as_vector3, check_positive

#: A moving start (``omega0``) is used for turns below this angle (rad): the normalised
#: quintic stays far from the origin.
MAX_MOVING_TURN = 2.0
#: How long a spline that ends moving coasts on at its end velocity (s), then holds.
COAST_TIME = 0.1
#: Below this sine of the angle between n0 and nf the rotation axis is not defined by n0 x nf.
_PARALLEL_SINE = 1e-12


def quintic_profile(t: float, duration: float) -> tuple[float, float]:
    """Progress s in [0, 1] and its time derivative ds/dt (1/s) at time ``t`` (clipped)."""
    tau = min(max(float(t) / duration, 0.0), 1.0)
    progress = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    rate = 30.0 * tau**2 * (1.0 - tau) ** 2 / duration
    return progress, rate


class QuinticMotion:
    """The quintic from velocity ``velocity`` and ``acceleration`` (default 0) to
    ``end_velocity`` (default rest; acceleration 0) after displacement ``delta`` (each (3,)) in
    ``duration`` s, its coefficients computed once (a spline evaluates it every tick)."""

    def __init__(
        self,
        duration: float,
        delta: np.ndarray,
        velocity: np.ndarray,
        end_velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
    ) -> None:
        self.duration = duration
        v = velocity * duration
        c2 = np.zeros_like(v) if acceleration is None else 0.5 * acceleration * duration**2
        a = delta - v - c2  # what the start velocity and acceleration alone do not cover
        b = (-v if end_velocity is None else end_velocity * duration - v) - 2.0 * c2
        c = -2.0 * c2
        c3, c4 = 10.0 * a - 4.0 * b + 0.5 * c, 7.0 * b - 15.0 * a - c
        c5 = 6.0 * a - 3.0 * b + 0.5 * c
        # per axis (v, c2, c3, c4, c5) as floats: 3 axes of scalar Horner steps cost less than
        # the same steps on (3,) arrays, with the same operations in the same order
        self._axes = tuple(zip(*(x.tolist() for x in (v, c2, c3, c4, c5)), strict=True))

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Displacement from the start (3,) and velocity (3,) at ``t`` (clipped to the span)."""
        duration = self.duration
        tau = min(max(float(t) / duration, 0.0), 1.0)
        positions = []
        rates = []
        for v, c2, c3, c4, c5 in self._axes:
            positions.append(tau * (v + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5)))))
            rate = v + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5)))
            rates.append(rate / duration)
        return np.array(positions), np.array(rates)


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` of two (3,) vectors (the same products and differences) without its
    general-shape overhead."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _check_time(t: float) -> float:
    time = float(t)
    if math.isnan(time):
        raise ScenarioError("spline time must be a number, got NaN")
    return time


class PositionSpline:
    """Quintic straight-line spline from ``p0`` to ``pf`` in ``duration`` seconds.

    Parameters
    ----------
    p0, pf : array_like, shape (3,)
        Start and end positions (m).
    duration : float
        Time to travel (s), > 0.
    v0 : array_like, shape (3,), optional
        Start velocity (m/s); rest by default (then the path is a straight line).
    vf : array_like, shape (3,), optional
        End velocity (m/s); rest by default. Non-zero: after ``duration`` the spline coasts at
        ``vf`` for :data:`COAST_TIME` s, then holds.
    a0 : array_like, shape (3,), optional
        Start acceleration (m/s^2); 0 by default (e.g. a revision continues a spline's).
    """

    def __init__(
        self,
        p0: ArrayLike,
        pf: ArrayLike,
        duration: float,
        v0: ArrayLike | None = None,
        vf: ArrayLike | None = None,
        a0: ArrayLike | None = None,
    ) -> None:
        self.start = as_vector3(p0, "p0")
        self.end = as_vector3(pf, "pf")
        self.duration = check_positive(duration, "duration")
        self.start_velocity = np.zeros(3) if v0 is None else as_vector3(v0, "v0")
        self.end_velocity = np.zeros(3) if vf is None else as_vector3(vf, "vf")
        self.start_acceleration = np.zeros(3) if a0 is None else as_vector3(a0, "a0")
        moving = (self.start_velocity, self.end_velocity, self.start_acceleration)
        self._motion = (
            QuinticMotion(self.duration, self.end - self.start, *moving)
            if any(np.any(vector) for vector in moving)
            else None
        )  # None: rest to rest along the straight line

    def acceleration(self, t: float, step: float = 1e-5) -> np.ndarray:
        """Acceleration (3,) in m/s^2 at ``t`` (s), by a central difference of the velocity."""
        return (self.evaluate(t + step)[1] - self.evaluate(t - step)[1]) / (2.0 * step)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) in m and velocity (3,) in m/s at ``t`` (s), clipped to [0, duration]
        (or, ending moving, coasting on for :data:`COAST_TIME` s)."""
        time = _check_time(t)
        displacement = self.end - self.start
        if time >= self.duration:
            coast = min(time - self.duration, COAST_TIME)
            moving = coast < COAST_TIME
            velocity = self.end_velocity.copy() if moving else np.zeros(3)
            return self.end + coast * self.end_velocity, velocity
        if self._motion is not None:
            offset, velocity = self._motion.evaluate(time)
            return self.start + offset, velocity
        progress, rate = quintic_profile(time, self.duration)
        return self.start + progress * displacement, rate * displacement


def rotate_about_axis(vector: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula: ``vector`` (3,) turned by ``angle`` (rad) about unit ``axis`` (3,)."""
    cosine, sine = math.cos(angle), math.sin(angle)
    return (
        vector * cosine
        + np.cross(axis, vector) * sine
        + axis * float(axis @ vector) * (1.0 - cosine)
    )


def _perpendicular_unit(vector: np.ndarray) -> np.ndarray:
    """Some unit vector perpendicular to the unit (3,) ``vector``."""
    least_aligned = np.zeros(3)
    least_aligned[int(np.argmin(np.abs(vector)))] = 1.0
    perpendicular = np.cross(vector, least_aligned)
    return perpendicular / np.linalg.norm(perpendicular)


class NormalSpline:
    """Rotate the unit normal ``n0`` onto ``nf`` about a fixed axis in ``duration`` seconds.

    The angle alpha(t) follows the quintic profile from 0 to theta = arccos(n0 . nf) about
    a = n0 x nf / sin(theta) (report III.B). If n0 and nf are parallel there is no motion; if
    they are opposite the axis is an arbitrary unit vector perpendicular to n0.

    Parameters
    ----------
    n0, nf : array_like, shape (3,)
        Start and end unit normals (norm within 1e-6 of 1; they are renormalised).
    duration : float
        Time to turn (s), > 0.
    omega0 : array_like, shape (3,), optional
        Start angular velocity (rad/s) of the normal. When it moves ``n0`` (and the turn is
        below :data:`MAX_MOVING_TURN`), the normal is instead the normalised quintic from ``n0``
        with rate ``omega0 x n0`` to ``nf`` at rest, turning at ``n x dn/dt``.
    """

    def __init__(
        self, n0: ArrayLike, nf: ArrayLike, duration: float, omega0: ArrayLike | None = None
    ) -> None:
        self.start = as_unit_vector3(n0, "n0")
        self.end = as_unit_vector3(nf, "nf")
        self.duration = check_positive(duration, "duration")
        rate = np.zeros(3) if omega0 is None else np.cross(as_vector3(omega0, "omega0"), self.start)
        turn = math.acos(min(1.0, max(-1.0, float(self.start @ self.end))))
        self.start_rate = rate if turn < MAX_MOVING_TURN else np.zeros(3)
        self._motion = (
            QuinticMotion(self.duration, self.end - self.start, self.start_rate)
            if np.any(self.start_rate)
            else None
        )  # None: a turn about a fixed axis
        cross = np.cross(self.start, self.end)
        sine = float(np.linalg.norm(cross))
        cosine = float(self.start @ self.end)
        self.angle = math.atan2(sine, cosine)
        if sine > _PARALLEL_SINE:
            self.axis = cross / sine
        elif cosine > 0.0:
            self.angle = 0.0
            self.axis = _perpendicular_unit(self.start)
        else:
            self.angle = math.pi
            self.axis = _perpendicular_unit(self.start)
        # Rodrigues' terms of the start normal, fixed for the spline (see rotate_about_axis)
        self._axis_cross_start = np.cross(self.axis, self.start)
        self._axial_start = self.axis * float(self.axis @ self.start)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Desired unit normal (3,) and angular velocity (3,) in rad/s at time ``t`` (s).

        The angular velocity is alpha_dot(t) a; it is zero outside (0, duration), where the
        spline holds ``n0`` (before) or ``nf`` (after).
        """
        time = _check_time(t)
        if time >= self.duration:
            return self.end.copy(), np.zeros(3)
        if self._motion is not None:
            offset, rate_vector = self._motion.evaluate(time)
            vector = self.start + offset
            length = float(np.linalg.norm(vector))
            unit = vector / length
            unit_rate = (rate_vector - unit * float(unit @ rate_vector)) / length
            return unit, cross3(unit, unit_rate)
        progress, rate = quintic_profile(time, self.duration)
        angle = self.angle * progress
        cosine, sine = math.cos(angle), math.sin(angle)
        # rotate_about_axis(self.start, self.axis, angle), with its fixed products precomputed
        normal = self.start * cosine + self._axis_cross_start * sine
        normal += self._axial_start * (1.0 - cosine)
        return normal, (self.angle * rate) * self.axis
