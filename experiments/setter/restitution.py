"""The ball-paddle restitution, estimated online from the bounces the camera sees.

Each flight between two paddle impacts is fitted from its pictures alone (a
:class:`~experiments.setter.estimator.BallisticFit` without a prior, so the setter's model does
not pull the estimate): at its start the fit gives the ball's velocity at the release of the
impact before, at its end the velocity at the touch of the next. A contact lasts a while (the
ball falls meanwhile), so the touch is found on the incoming flight: where the ball's centre
meets the paddle's plane, which passes through the release point (the setter's point-ball
rule) and moves with the paddle's velocity. An impact with both, the paddle's normal ``n`` and
velocity ``v_p`` gives the approach speed ``b = -(v_touch - v_p) . n`` and the separation speed
``a = (v_release - v_p) . n``: the restitution as the world's contact is calibrated. The estimate is the least-squares ratio over the
bounces seen, with the model's value as a prior worth one bounce at :data:`PRIOR_SPEED`:

    e = (sum a b + s^2 e_model) / (sum b^2 + s^2)

Flights with fewer than :data:`MIN_PICTURES` pictures, or an approach slower than
:data:`MIN_APPROACH_SPEED`, teach nothing.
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


@dataclass
class RestitutionEstimator:
    """The online estimate (module docstring), starting from ``model``; ``history`` holds the
    estimate after each bounce used."""

    model: float
    gravity: float
    noise: float
    history: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._flight = BallisticFit(self.gravity, self.noise)
        self._started = False
        self._pending: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None
        self._pending = None
        self._sum_ab = PRIOR_SPEED**2 * self.model
        self._sum_bb = PRIOR_SPEED**2

    @property
    def value(self) -> float:
        """The estimate now (the model's value before any bounce)."""
        return self._sum_ab / self._sum_bb

    def add_picture(self, t: float, position: NDArray[np.float64]) -> None:
        """A picture of the flight since the last impact (taken at ``t`` s, after it)."""
        if self._started and t >= self._flight.t_ref:
            self._flight.add(t, position)

    def on_impact(
        self,
        t: float,
        normal: NDArray[np.float64],
        paddle_velocity: NDArray[np.float64],
        point: NDArray[np.float64],
    ) -> None:
        """An impact released at ``t`` (s) at ``point`` (m, (3,)): close the flight before it
        (learning from the impact before, if both its sides were seen) and start the next."""
        usable = self._started and self._flight.samples >= MIN_PICTURES
        start = self._flight.estimate(self._flight.t_ref) if usable else None
        end = (
            self._flight.estimate(self.touch_time(t, normal, paddle_velocity, point))
            if usable
            else None
        )
        if start is not None and self._pending is not None:
            self.learn(self._pending[0], start.velocity, *self._pending[1:])
        self._pending = None if end is None else (end.velocity, np.array(normal),
                                                  np.array(paddle_velocity))  # fmt: skip
        self._flight.reset(t, None)
        self._started = True

    def touch_time(
        self,
        t: float,
        normal: NDArray[np.float64],
        paddle_velocity: NDArray[np.float64],
        point: NDArray[np.float64],
    ) -> float:
        """When the fitted incoming flight met the paddle's plane (through ``point`` at ``t``,
        moving at ``paddle_velocity``): Newton's method from ``t``, at most ``t``."""
        touch = t
        for _ in range(4):
            ball = self._flight.estimate(touch)
            if ball is None:
                return t
            gap = float((ball.position - point - paddle_velocity * (touch - t)) @ normal)
            closing = float((ball.velocity - paddle_velocity) @ normal)
            if closing >= 0.0:
                return t
            touch = min(t, touch - gap / closing)
        return touch

    def learn(
        self,
        before: NDArray[np.float64],
        after: NDArray[np.float64],
        normal: NDArray[np.float64],
        paddle_velocity: NDArray[np.float64],
    ) -> None:
        """One bounce: the ball's velocity just ``before`` and ``after`` (m/s, (3,) each), the
        paddle's unit ``normal`` and ``paddle_velocity`` (m/s)."""
        approach = -float((before - paddle_velocity) @ normal)
        if approach < MIN_APPROACH_SPEED:
            return
        separation = float((after - paddle_velocity) @ normal)
        self._sum_ab += separation * approach
        self._sum_bb += approach * approach
        self.history.append(self.value)
