"""What the setter knows of the ball: the true state (exact sensing) or a camera and a fit.

Exact sensing is the ideal sensor: the world's true ball, and the world's impacts (its contact
physics) as they happen. With a camera (:mod:`~experiments.setter.sense.sensing`, or any
:class:`~experiments.setter.sense.ball_sensor.BallSensor`) the belief sees timestamped frames and
nothing else: the estimate is the ballistic least-squares fit of the frames since the last
impact (:class:`~experiments.setter.sense.estimator.BallisticFit`), and the impacts are found from
that fit and the setter's own paddle poses (:mod:`~experiments.setter.sense.impact_finder`): predicted
in the tick they happen, or found late on the first frame the flight cannot explain. At an
impact the fit restarts from a prior: the estimate just before it, reflected at the paddle.
Frames taken before the impact that arrive after it go to the restitution estimate's incoming
flight only. Frames the flight cannot explain without an impact are set aside; after
:data:`MAX_UNEXPLAINED` in a row (the ball met something else) the fit restarts from them.
Given the setter's model ``restitution``, a camera belief also estimates the restitution online
from the bounces it sees (:class:`~experiments.setter.sense.restitution.RestitutionEstimator`) and
reflects with its estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from experiments.setter.physics.ball import BallState, ballistic_state
from experiments.setter.physics.contact import reflect_velocity

from .ball_sensor import BallSensor
from .estimator import BallisticFit
from .impact_finder import (
    SEARCH_BACK,
    FoundImpact,
    ImpactFinder,
    PaddlePose,
    PaddleTrack,
    SensedImpact,
)
from .restitution import RestitutionEstimator
from .sensing import Camera, CameraSettings, Measurement

#: Floor of the prior's position standard deviation after an impact (m).
PRIOR_POSITION_STD = 0.002
#: Floor of the prior's velocity standard deviation after an impact (m/s): the reflection's
#: model error (paddle velocity and normal over the tick).
PRIOR_VELOCITY_STD = 0.05
#: The setter plans only once the velocity estimate is this good (m/s, standard deviation).
PLAN_VELOCITY_STD = 0.1
#: Frames in a row the flight cannot explain without a paddle impact before the fit restarts
#: from them: the ball met something else (the table, the floor).
MAX_UNEXPLAINED = 3
#: The paddle radius (m) of the default dual Panda (:func:`robots.load_dual_panda`).
PADDLE_RADIUS = 0.15


@dataclass(frozen=True)
class Sensed:
    """One tick's sensing: whether new information arrived (``news``) and the impacts the
    setter learns of in it, in time order."""

    news: bool
    impacts: tuple[SensedImpact, ...] = ()


class BallBelief:
    """The setter's view of the ball; ``camera`` None: the true state and the world's impacts,
    at once. With a camera and the model's ``restitution``, the restitution is estimated online
    (:attr:`restitution`); ``paddle_radius`` (m) is the setter's paddle's, to find impacts."""

    def __init__(
        self,
        gravity: float,
        camera: CameraSettings | None = None,
        seed: int = 0,
        restitution: float | None = None,
        sensor: BallSensor | None = None,
        paddle_radius: float = PADDLE_RADIUS,
    ):
        self.gravity = float(gravity)
        self.settings = camera
        self.camera = None if camera is None else Camera(camera, seed)
        #: Where the frames come from: a ball sensor (``sensor``; its ``camera`` settings give the
        #: fit's noise), else the camera model looking at the true ball :meth:`sense` is given.
        self.sensor = sensor
        self.fit = None if camera is None else BallisticFit(gravity, camera.noise)
        self.estimator = (
            None
            if camera is None or restitution is None
            else RestitutionEstimator(restitution, gravity, camera.noise)
        )
        self.finder = None if camera is None else ImpactFinder(gravity, paddle_radius, camera.noise)
        #: The setter's paddle poses at its last ticks (camera: to find impacts).
        self.track = PaddleTrack()
        #: The impacts found so far (camera), in time order.
        self.found: list[FoundImpact] = []
        self._unexplained: list[Measurement] = []
        self._explained_until = 0.0
        self._truth: BallState | None = None
        self._truth_t = 0.0

    @property
    def exact(self) -> bool:
        """Exact sensing: the world's truth is the ideal sensor (its ball and its impacts)."""
        return self.fit is None

    def sense(
        self,
        t: float,
        ball: BallState,
        paddle: PaddlePose,
        restitution: float,
    ) -> Sensed:
        """Tick time ``t`` (s): the true ``ball`` (a camera model looks at it; ignored with a
        ball sensor), the setter's ``paddle`` pose from its own joint state and the model's
        ``restitution``.

        Exact sensing: the true ball; the impacts are the world's (the loop gives them to the
        setter). A camera belief finds the impacts itself (module docstring): first in the
        frames that arrived (late), then in the paddle's sweep since the last tick.
        """
        if self.fit is None or self.finder is None:
            self._truth, self._truth_t = ball, float(t)
            return Sensed(True)
        self.track.add(t, paddle)
        found: list[SensedImpact] = []
        frames = self.sensor.frames(t) if self.sensor is not None else self._pictures(t, ball)
        news = False
        for frame in frames:
            late = self._take(frame, restitution)
            news = news or frame.t >= self.fit.t_ref
            if late is not None:
                found.append(late)
        predicted = self.finder.predict(self.fit, self.track)
        if predicted is not None:
            found.append(self._found(predicted, restitution))
        return Sensed(news, tuple(found))

    def _pictures(self, t: float, ball: BallState) -> list[Measurement]:
        assert self.camera is not None
        self.camera.capture(t, ball.position)
        return self.camera.deliver(t)

    def _take(self, frame: Measurement, restitution: float) -> FoundImpact | None:
        """One frame, oldest first: fitted, set aside, or the sign of an impact found late."""
        assert self.fit is not None and self.finder is not None
        fit, estimator = self.fit, self.estimator
        if frame.t < fit.t_ref:  # taken before the last impact: its incoming flight's
            if estimator is not None:
                estimator.add_picture(frame.t, frame.position)
            return None
        if not self.finder.is_outlier(fit, frame.t, frame.position):
            self._add(frame)
            self._unexplained.clear()
            return None
        start = max(fit.t_ref, self._explained_until - SEARCH_BACK)
        late = self.finder.search(fit, self.track, start, frame.t)
        if late is not None:
            self._found(late, restitution)
            for kept in [*self._unexplained, frame]:
                if kept.t >= late.t:
                    self._add(kept)
            self._unexplained.clear()
            return late
        self._unexplained.append(frame)
        if len(self._unexplained) >= MAX_UNEXPLAINED:  # the ball met something else
            first = self._unexplained[0].t
            fit.reset(first, None)
            if estimator is not None:
                estimator.interrupt(first)
            for kept in self._unexplained:
                self._add(kept)
            self._unexplained.clear()
        return None

    def _add(self, frame: Measurement) -> None:
        assert self.fit is not None
        self.fit.add(frame.t, frame.position)
        self._explained_until = frame.t
        if self.estimator is not None:
            self.estimator.add_picture(frame.t, frame.position)

    def _found(self, impact: FoundImpact, restitution: float) -> FoundImpact:
        self.on_impact(impact.t, impact.normal, impact.paddle_velocity, restitution, impact.point)
        self._explained_until = impact.t
        self.found.append(impact)
        return impact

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
        paddle's plane through ``point``, m (3,), when given)."""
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
