"""The ball-paddle restitution, estimated online from the bounces the camera sees.

Each flight between two paddle impacts is fitted from its pictures alone (a
:class:`~experiments.setter.sense.estimator.BallisticFit` without a prior, so the setter's model does
not pull the estimate). An impact is given as a time, the paddle's unit normal ``n``, its
velocity ``v_p`` and a point of its plane then: the plane the ball's centre meets (the setter's
point-ball rule), moving at ``v_p``. A contact lasts a while (the ball sinks and rises
meanwhile), so the touch is where the fitted incoming flight meets that plane, and the release
where the fitted outgoing flight leaves it (:func:`crossing_time`, both near the impact's time).
With both, ``b = -(v_touch - v_p) . n`` is the approach speed and ``a = (v_release - v_p) . n``
the separation speed: the restitution as the world's contact is calibrated. The estimate is the
least-squares ratio over the bounces seen, with the model's value as a prior worth one bounce at
:data:`PRIOR_SPEED`:

    e = (sum a b + s^2 e_model) / (sum b^2 + s^2)

A bounce is learnt once the flight after it has ended at the next impact (so its pictures are
all in), and the flight before it has had its late pictures (taken before the impact, arriving
after it). Flights with fewer than :data:`MIN_PICTURES` pictures, an approach slower than
:data:`MIN_APPROACH_SPEED`, or a ratio outside ``(0, MAX_RATIO]`` (a miss taken for an impact:
the ball still falls after it; a flight that met something else) teach nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .estimator import BallisticFit

#: The prior's weight: one bounce approaching at this speed (m/s).
PRIOR_SPEED = 1.0
#: Pictures a flight needs before its fit counts.
MIN_PICTURES = 10
#: Slower approaches (m/s) are not used: the ratio is ill-conditioned.
MIN_APPROACH_SPEED = 0.3
#: A bounce whose ratio exceeds this (or is not positive) is not one (see the docstring).
MAX_RATIO = 1.2
#: The touch and the release are sought this close (s) to the impact's time.
CROSSING_WINDOW = 0.03

Vector = NDArray[np.float64]


@dataclass(frozen=True)
class PaddlePlane:
    """The paddle's plane at an impact: through ``point`` (m) at ``t`` (s), facing the unit
    ``normal``, moving at ``velocity`` (m/s); (3,) each."""

    t: float
    normal: Vector
    velocity: Vector
    point: Vector


def crossing_time(fit: BallisticFit, plane: PaddlePlane, approaching: bool) -> float | None:
    """When the fitted flight meets the moving ``plane`` (``approaching``: the ball's centre
    closing in on it, else leaving it): Newton's method from the plane's time, within
    :data:`CROSSING_WINDOW`; None if the flight does not cross it that way there."""
    t = plane.t
    for _ in range(6):
        ball = fit.estimate(t)
        if ball is None:
            return None
        gap = float((ball.position - plane.point - plane.velocity * (t - plane.t)) @ plane.normal)
        rate = float((ball.velocity - plane.velocity) @ plane.normal)
        if (rate >= 0.0) if approaching else (rate <= 0.0):
            return None
        t = min(max(t - gap / rate, plane.t - CROSSING_WINDOW), plane.t + CROSSING_WINDOW)
    return t


@dataclass
class RestitutionEstimator:
    """The online estimate (module docstring), starting from ``model``; ``history`` holds the
    estimate after each bounce used."""

    model: float
    gravity: float
    noise: float
    history: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        #: The flight since the last impact (or since the start, or an interruption), and the
        #: one that ended at the last impact with its plane (None: no such flight).
        self._flight = BallisticFit(self.gravity, self.noise)
        self._before: tuple[BallisticFit, PaddlePlane] | None = None
        self._sum_ab = PRIOR_SPEED**2 * self.model
        self._sum_bb = PRIOR_SPEED**2

    @property
    def value(self) -> float:
        """The estimate now (the model's value before any bounce)."""
        return self._sum_ab / self._sum_bb

    def add_picture(self, t: float, position: Vector) -> None:
        """A picture taken at ``t`` (s): of the flight since the last impact, or, taken before
        it and arriving late, of the flight that ended there."""
        if t >= self._flight.t_ref:
            self._flight.add(t, position)
        elif self._before is not None and t >= self._before[0].t_ref:
            self._before[0].add(t, position)

    def on_impact(self, t: float, normal: Vector, paddle_velocity: Vector, point: Vector) -> None:
        """An impact at ``t`` (s) on the paddle's plane through ``point`` (m, (3,)) facing
        ``normal`` and moving at ``paddle_velocity`` (m/s): learn from the impact before (both
        its flights are complete now) and start the next flight."""
        if self._before is not None:
            self.learn_bounce(self._before[0], self._flight, self._before[1])
        plane = PaddlePlane(float(t), np.array(normal, float), np.array(paddle_velocity, float),
                            np.array(point, float))  # fmt: skip
        self._before = (self._flight, plane)
        self._flight = BallisticFit(self.gravity, self.noise)
        self._flight.reset(t, None)

    def interrupt(self, t: float) -> None:
        """The ball met something other than the paddle at ``t`` (s): the flight since the last
        impact ends there unseen to its end, and the next one starts."""
        self._before = None
        self._flight.reset(t, None)

    def learn_bounce(self, before: BallisticFit, after: BallisticFit, plane: PaddlePlane) -> None:
        """The bounce on ``plane`` between the flights ``before`` and ``after`` it, if both were
        seen well enough (module docstring)."""
        if before.samples < MIN_PICTURES or after.samples < MIN_PICTURES:
            return
        touch = crossing_time(before, plane, approaching=True)
        release = crossing_time(after, plane, approaching=False)
        if touch is None or release is None:
            return
        incoming, outgoing = before.estimate(touch), after.estimate(release)
        if incoming is not None and outgoing is not None:
            self.learn(incoming.velocity, outgoing.velocity, plane.normal, plane.velocity)

    def learn(self, before: Vector, after: Vector, normal: Vector, paddle_velocity: Vector) -> None:
        """One bounce: the ball's velocity just ``before`` and ``after`` (m/s, (3,) each), the
        paddle's unit ``normal`` and ``paddle_velocity`` (m/s)."""
        approach = -float((before - paddle_velocity) @ normal)
        if approach < MIN_APPROACH_SPEED:
            return
        separation = float((after - paddle_velocity) @ normal)
        if not 0.0 < separation / approach <= MAX_RATIO:
            return
        self._sum_ab += separation * approach
        self._sum_bb += approach * approach
        self.history.append(self.value)
