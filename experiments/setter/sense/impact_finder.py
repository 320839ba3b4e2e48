"""Impacts as the setter finds them: from its camera frames and its own paddle (issue 38).

A camera belief is never told of an impact by the world. It finds each one from the fitted
flight of the ball and the poses of the paddle the setter computes from its own joint state
(:class:`PaddleTrack`), with the contact rule the worlds use (the ball's centre crossing the
paddle's plane from the front within its radius, the paddle swept linearly over each tick:
:func:`~experiments.setter.physics.contact.detect_paddle_contact`):

- **predicted**, in the tick it happens: the fitted flight crosses the paddle swept over the
  tick just run (:meth:`ImpactFinder.predict`);
- **late**, on the first frame the fitted flight cannot explain (:meth:`ImpactFinder.is_outlier`)
  when the flight crossed the paddle, within a rim margin, between the last frame it did explain
  and that frame (:meth:`ImpactFinder.search`): a prediction that missed, e.g. at the rim.

The derivation and the thresholds' reasons are in docs/sensing.md.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from itertools import pairwise
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from experiments.setter.physics.contact import detect_paddle_contact

from .estimator import BallisticFit

#: A frame this many standard deviations (its noise and the fit's, per axis) from the fitted
#: flight is one the flight cannot explain.
OUTLIER_SIGMAS = 5.0
#: ... and at least this far (m): a noiseless camera's fit is not exact in a simulated world.
OUTLIER_FLOOR = 0.005
#: A late impact may lie this far (m) beyond the paddle's radius: the fit that missed the rim.
RIM_MARGIN = 0.01
#: The late search starts this long (s) before the last frame the flight explained: a frame
#: taken a few ms after an impact is still within the gate of the flight before it.
SEARCH_BACK = 0.02
#: The paddle poses kept for the late search (s): the latency, a few dropped frames and more.
TRACK_HORIZON = 0.3

#: A paddle pose: its centre (m) and unit normal (world), (3,) each.
PaddlePose = tuple[NDArray[np.float64], NDArray[np.float64]]


class SensedImpact(Protocol):
    """What the setter and its belief learn of an impact (the world's
    :class:`~experiments.setter.physics.world.Impact` in exact sensing, a :class:`FoundImpact` with a
    camera): its time (s), a point of the paddle's plane then (m, (3,)), the paddle's unit
    normal and its velocity (m/s), (3,) each, world axes."""

    @property
    def t(self) -> float: ...

    @property
    def point(self) -> NDArray[np.float64]: ...

    @property
    def normal(self) -> NDArray[np.float64]: ...

    @property
    def paddle_velocity(self) -> NDArray[np.float64]: ...


@dataclass(frozen=True, eq=False)
class FoundImpact:
    """An impact the belief found (module docstring): when the fitted flight met the paddle
    (s), the paddle's centre then (m, (3,), in its plane), its unit normal and its velocity over
    the tick (m/s), (3,) each, and whether it was found ``late`` (on a frame) or predicted."""

    t: float
    point: NDArray[np.float64]
    normal: NDArray[np.float64]
    paddle_velocity: NDArray[np.float64]
    late: bool = False


class PaddleTrack:
    """The setter's paddle poses at its last ticks (times in s), oldest first, for
    :data:`TRACK_HORIZON` s."""

    def __init__(self) -> None:
        self.poses: deque[tuple[float, PaddlePose]] = deque()

    def add(self, t: float, pose: PaddlePose) -> None:
        """The paddle's pose at tick time ``t`` (s), later than the last one."""
        self.poses.append((float(t), (np.array(pose[0], float), np.array(pose[1], float))))
        while self.poses and self.poses[0][0] < t - TRACK_HORIZON:
            self.poses.popleft()

    def sweeps(self, start: float, end: float) -> list[tuple[float, float, PaddlePose, PaddlePose]]:
        """The ticks ``(t0, t1, pose0, pose1)`` that overlap ``[start, end]`` (s), in order."""
        return [
            (t0, t1, pose0, pose1)
            for (t0, pose0), (t1, pose1) in pairwise(self.poses)
            if t1 >= start and t0 <= end
        ]


@dataclass(frozen=True)
class ImpactFinder:
    """Finds impacts of the fitted flight on the paddle (module docstring): ``gravity``
    (m/s^2), the paddle's ``radius`` (m) and the camera's ``noise`` (m per axis)."""

    gravity: float
    radius: float
    noise: float

    def crossing(
        self, fit: BallisticFit, t0: float, t1: float, pose0: PaddlePose, pose1: PaddlePose,
        radius: float,
    ) -> FoundImpact | None:  # fmt: skip
        """Where the fitted flight crosses the paddle swept from ``pose0`` at ``t0`` to
        ``pose1`` at ``t1`` (s) within ``radius`` (m); None if it does not, or before a fit."""
        ball = fit.estimate(t0)
        if ball is None or t1 <= t0:
            return None
        contact = detect_paddle_contact(ball, t1 - t0, self.gravity, *pose0, *pose1, radius)
        if contact is None:
            return None
        t = t0 + contact.fraction * (t1 - t0)
        center = pose0[0] + contact.fraction * (pose1[0] - pose0[0])
        return FoundImpact(t, center, contact.normal, contact.paddle_velocity)

    def predict(self, fit: BallisticFit, track: PaddleTrack) -> FoundImpact | None:
        """An impact in the track's last tick, from the fit; None: no impact predicted."""
        if len(track.poses) < 2:
            return None
        (t0, pose0), (t1, pose1) = track.poses[-2], track.poses[-1]
        if t0 < fit.t_ref:  # the flight started within this tick: no second impact in it
            return None
        return self.crossing(fit, t0, t1, pose0, pose1, self.radius)

    def search(
        self, fit: BallisticFit, track: PaddleTrack, start: float, end: float
    ) -> FoundImpact | None:
        """The first crossing of the fitted flight with the paddle (its radius plus
        :data:`RIM_MARGIN`) between ``start`` and ``end`` (s); None: none."""
        for t0, t1, pose0, pose1 in track.sweeps(start, end):
            if t0 < fit.t_ref:
                continue
            found = self.crossing(fit, t0, t1, pose0, pose1, self.radius + RIM_MARGIN)
            if found is not None and start <= found.t <= end:
                return FoundImpact(found.t, found.point, found.normal, found.paddle_velocity, True)
        return None

    def is_outlier(self, fit: BallisticFit, t: float, position: NDArray[np.float64]) -> bool:
        """Whether the frame (taken at ``t`` s, at ``position`` m) is one the fitted flight
        cannot explain (:data:`OUTLIER_SIGMAS`, :data:`OUTLIER_FLOOR`); False before a fit."""
        predicted = fit.estimate(t)
        spread = fit.position_std(t)
        if predicted is None or not math.isfinite(spread):
            return False
        gate = OUTLIER_SIGMAS * math.hypot(self.noise, spread) + OUTLIER_FLOOR
        return float(np.max(np.abs(np.asarray(position) - predicted.position))) > gate
