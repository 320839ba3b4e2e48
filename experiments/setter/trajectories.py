"""Reference trajectories for the paddle: a position spline and an angular spline of the normal.

Both use the quintic rest-to-rest profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, whose velocity
and acceleration vanish at both ends (report III.B-C). Before t = 0 they hold the start, after
the duration they hold the end.
"""

from __future__ import annotations

import math

import numpy as np

from experiments.setter.ball import ArrayLike, as_unit_vector3, as_vector3, check_positive
from experiments.setter.errors import ScenarioError

#: Below this sine of the angle between n0 and nf the rotation axis is not defined by n0 x nf.
_PARALLEL_SINE = 1e-12


def quintic_profile(t: float, duration: float) -> tuple[float, float]:
    """Progress s in [0, 1] and its time derivative ds/dt (1/s) at time ``t`` (clipped)."""
    tau = min(max(float(t) / duration, 0.0), 1.0)
    progress = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    rate = 30.0 * tau**2 * (1.0 - tau) ** 2 / duration
    return progress, rate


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
    """

    def __init__(self, p0: ArrayLike, pf: ArrayLike, duration: float) -> None:
        self.start = as_vector3(p0, "p0")
        self.end = as_vector3(pf, "pf")
        self.duration = check_positive(duration, "duration")

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) in m and velocity (3,) in m/s at ``t`` (s), clipped to [0, duration]."""
        progress, rate = quintic_profile(_check_time(t), self.duration)
        displacement = self.end - self.start
        if progress >= 1.0:
            return self.end.copy(), np.zeros(3)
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
    """

    def __init__(self, n0: ArrayLike, nf: ArrayLike, duration: float) -> None:
        self.start = as_unit_vector3(n0, "n0")
        self.end = as_unit_vector3(nf, "nf")
        self.duration = check_positive(duration, "duration")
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
        progress, rate = quintic_profile(_check_time(t), self.duration)
        if progress >= 1.0:
            return self.end.copy(), np.zeros(3)
        angle = self.angle * progress
        cosine, sine = math.cos(angle), math.sin(angle)
        # rotate_about_axis(self.start, self.axis, angle), with its fixed products precomputed
        normal = self.start * cosine + self._axis_cross_start * sine
        normal += self._axial_start * (1.0 - cosine)
        return normal, (self.angle * rate) * self.axis
