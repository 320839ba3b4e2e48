"""What the setter knows of the ball: the true state (exact sensing) or a camera and a fit.

With a camera (:mod:`~experiments.setter.sensing`) the estimate is the ballistic least-squares
fit of the pictures since the last impact (:class:`~experiments.setter.estimator.BallisticFit`).
At an impact, which the setter feels (the time, and its own paddle's normal and velocity there),
the fit restarts from a prior: the estimate just before the impact, reflected at the paddle.
Pictures taken before the impact that arrive after it are dropped. Given the setter's model
``restitution``, a camera belief also estimates the restitution online from the bounces it sees
(:class:`~experiments.setter.restitution.RestitutionEstimator`) and reflects with its estimate.
"""

from __future__ import annotations

import numpy as np

from .ball import BallState, ballistic_state
from .ball_sensor import BallSensor
from .contact import reflect_velocity
from .estimator import BallisticFit
from .restitution import RestitutionEstimator
from .sensing import Camera, CameraSettings

#: Floor of the prior's position standard deviation after an impact (m).
PRIOR_POSITION_STD = 0.002
#: Floor of the prior's velocity standard deviation after an impact (m/s): the reflection's
#: model error (paddle velocity and normal over the tick).
PRIOR_VELOCITY_STD = 0.05
#: The setter plans only once the velocity estimate is this good (m/s, standard deviation).
PLAN_VELOCITY_STD = 0.1


class BallBelief:
    """The setter's view of the ball; ``camera`` None: the true state, at once. With a camera
    and the model's ``restitution``, the restitution is estimated online (:attr:`restitution`)."""

    def __init__(
        self,
        gravity: float,
        camera: CameraSettings | None = None,
        seed: int = 0,
        restitution: float | None = None,
        sensor: BallSensor | None = None,
    ):
        self.gravity = float(gravity)
        self.settings = camera
        self.camera = None if camera is None else Camera(camera, seed)
        #: Where the frames come from: a ball sensor (``sensor``; its ``camera`` settings give the
        #: fit's noise), else the camera model looking at the true ball :meth:`observe` is given.
        self.sensor = sensor
        self.fit = None if camera is None else BallisticFit(gravity, camera.noise)
        self.estimator = (
            None
            if camera is None or restitution is None
            else RestitutionEstimator(restitution, gravity, camera.noise)
        )
        self._truth: BallState | None = None
        self._truth_t = 0.0

    def observe(self, t: float, ball: BallState) -> bool:
        """The true ball at tick time ``t`` (ignored with a ball sensor: its frames count);
        returns whether new information arrived."""
        if self.camera is None or self.fit is None:
            self._truth, self._truth_t = ball, float(t)
            return True
        if self.sensor is not None:
            frames = self.sensor.frames(t)
        else:
            self.camera.capture(t, ball.position)
            frames = self.camera.deliver(t)
        arrived = [m for m in frames if m.t >= self.fit.t_ref]
        for measurement in arrived:
            self.fit.add(measurement.t, measurement.position)
            if self.estimator is not None:
                self.estimator.add_picture(measurement.t, measurement.position)
        return bool(arrived)

    @property
    def restitution(self) -> float | None:
        """The online estimate of the restitution (None: not estimated)."""
        return None if self.estimator is None else self.estimator.value

    def estimate(self, t: float) -> BallState | None:
        """The ball at time ``t`` as the setter believes it; None before it knows anything or
        while the estimate is too uncertain to plan on (:data:`PLAN_VELOCITY_STD`)."""
        if self.fit is None:
            if self._truth is None:
                return None
            return ballistic_state(self._truth, float(t) - self._truth_t, self.gravity)
        if self.fit.velocity_std(t) > PLAN_VELOCITY_STD:
            return None
        return self.fit.estimate(t)

    def on_impact(
        self,
        t: float,
        normal: np.ndarray,
        paddle_velocity: np.ndarray,
        restitution: float,
        point: np.ndarray | None = None,
    ) -> None:
        """The paddle hit the ball at time ``t`` (facing ``normal``, moving at
        ``paddle_velocity``): restart the fit from the pre-impact estimate reflected with
        ``restitution`` (the online estimate instead, if there is one, which learns from the
        release ``point``, m (3,), when given)."""
        if self.fit is None:
            return
        if self.estimator is not None:
            if point is not None:
                self.estimator.on_impact(t, normal, paddle_velocity, point)
            restitution = self.estimator.value
        before = self.fit.estimate(t)
        position_std, velocity_std = self.fit.position_std(t), self.fit.velocity_std(t)
        if before is None:
            self.fit.reset(t, None)
            return
        after = reflect_velocity(before.velocity, normal, paddle_velocity, restitution)
        self.fit.reset(
            t,
            BallState(before.position, after),
            max(position_std, PRIOR_POSITION_STD),
            max((1.0 + restitution) * velocity_std, PRIOR_VELOCITY_STD),
        )
