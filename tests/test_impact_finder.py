"""The impact finder: a fitted flight meets the setter's swept paddle where the analytic crossing
is (a static and a rising paddle), a flight past the rim is no impact but is found late within
the rim margin, and the outlier gate separates a frame on the flight from one off it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.setter.physics.ball import BallState, ballistic_state
from experiments.setter.sense.estimator import BallisticFit
from experiments.setter.sense.impact_finder import (
    OUTLIER_FLOOR,
    OUTLIER_SIGMAS,
    RIM_MARGIN,
    TRACK_HORIZON,
    ImpactFinder,
    PaddleTrack,
)

G = 9.81
DT = 0.002
RADIUS = 0.15
UP = np.array([0.0, 0.0, 1.0])


def _fit_of(truth: BallState, until: float, noise: float = 0.0) -> BallisticFit:
    """A fit of noiseless (or ``noise`` m) 100 Hz frames of ``truth`` from 0 to ``until`` s."""
    rng = np.random.default_rng(7)
    fit = BallisticFit(G, noise)
    for t in np.arange(0.0, until, 0.01):
        fit.add(t, ballistic_state(truth, t, G).position + rng.normal(0.0, noise, 3) * (noise > 0))
    return fit


def _crossing_time(z0: float, w0: float, lift: float, height: float) -> float:
    """When z0 + w0 t - g t^2 / 2 meets a plane at ``height`` rising at ``lift`` m/s (the first
    positive root of the quadratic)."""
    a, b, c = -0.5 * G, w0 - lift, z0 - height
    return (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)


@pytest.mark.parametrize("lift", [0.0, 0.6], ids=["static-paddle", "rising-paddle"])
def test_the_prediction_is_the_analytic_crossing(lift):
    truth = BallState([0.05, -0.02, 1.5], [0.0, 0.0, 0.5])
    crossing = _crossing_time(1.5, 0.5, lift, 1.0 - lift * 0.3)  # plane at 1.0 m when t = 0.3 s
    fit = _fit_of(truth, crossing - 0.05)
    finder, track = ImpactFinder(G, RADIUS, 0.0), PaddleTrack()
    found = None
    for t in np.arange(0.0, crossing + 0.05, DT):
        track.add(t, (np.array([0.0, 0.0, 1.0 + lift * (t - 0.3)]), UP))
        found = found or finder.predict(fit, track)
    assert found is not None and not found.late
    assert found.t == pytest.approx(crossing, abs=1e-9)
    np.testing.assert_allclose(found.paddle_velocity, [0.0, 0.0, lift], atol=1e-9)
    np.testing.assert_allclose(found.normal, UP, atol=1e-12)
    assert found.point[2] == pytest.approx(ballistic_state(truth, crossing, G).position[2])


def test_a_flight_past_the_rim_is_no_impact_but_is_found_late_within_the_margin():
    offset = RADIUS + 0.5 * RIM_MARGIN  # outside the paddle, inside the late search's margin
    truth = BallState([offset, 0.0, 1.5], [0.0, 0.0, 0.0])
    crossing = _crossing_time(1.5, 0.0, 0.0, 1.0)
    fit = _fit_of(truth, crossing - 0.05)
    finder, track = ImpactFinder(G, RADIUS, 0.0), PaddleTrack()
    for t in np.arange(0.0, crossing + 0.05, DT):
        track.add(t, (np.array([0.0, 0.0, 1.0]), UP))
        assert finder.predict(fit, track) is None
    late = finder.search(fit, track, crossing - 0.04, crossing + 0.04)
    assert late is not None and late.late and late.t == pytest.approx(crossing, abs=1e-9)
    assert finder.search(fit, track, crossing + 0.001, crossing + 0.04) is None  # not in there
    far = BallState([RADIUS + 2 * RIM_MARGIN, 0.0, 1.5], [0.0, 0.0, 0.0])
    assert finder.search(_fit_of(far, crossing - 0.05), track, 0.0, crossing + 0.04) is None


def test_the_track_keeps_its_horizon_and_sweeps_the_ticks_asked_for():
    track = PaddleTrack()
    for k in range(400):
        track.add(k * DT, (np.zeros(3), UP))
    times = [t for t, _ in track.poses]
    assert times[-1] - times[0] <= TRACK_HORIZON and times[-1] - times[0] > TRACK_HORIZON - DT
    sweeps = track.sweeps(0.7005, 0.7095)
    assert [round(s[0] / DT) for s in sweeps] == list(range(350, 355))


@pytest.mark.parametrize("noise", [0.0, 0.003], ids=["noiseless", "3mm"])
def test_the_gate_passes_a_frame_on_the_flight_and_stops_one_off_it(noise):
    truth = BallState([0.0, 0.0, 1.5], [0.2, 0.0, 1.0])
    fit = _fit_of(truth, 0.3, noise)
    finder = ImpactFinder(G, RADIUS, noise)
    t = 0.31
    on = ballistic_state(truth, t, G).position
    gate = OUTLIER_SIGMAS * math.hypot(noise, fit.position_std(t)) + OUTLIER_FLOOR
    assert not finder.is_outlier(fit, t, on)
    predicted = fit.estimate(t)
    assert predicted is not None
    assert not finder.is_outlier(fit, t, predicted.position + np.array([0.0, 0.0, 0.98 * gate]))
    assert finder.is_outlier(fit, t, predicted.position + np.array([0.0, 0.0, 1.02 * gate]))
    assert not finder.is_outlier(BallisticFit(G, noise), t, on + 1.0)  # no fit: no judgement
