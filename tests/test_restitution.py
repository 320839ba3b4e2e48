"""The online restitution estimate converges on a scripted sequence of bounces seen by a noisy
camera, from a model that is off; a contact that lasts a while (the release later than the touch)
does not bias it; in a kinematic rally whose world is off the model, from camera frames alone
(the impacts found by the belief), it is within 0.02 of the world's after 10 bounces; the camera
drops the share of pictures asked for."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.act.setter import SetterSettings
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import make_throw
from experiments.setter.physics.world import KinematicWorld
from experiments.setter.plan.set_plan import SetGoal
from experiments.setter.rally_episode import RallyOptions, start_rally_episode
from experiments.setter.sense.restitution import RestitutionEstimator
from experiments.setter.sense.sensing import Camera, CameraSettings
from experiments.setter.stats import TABLE_TOP

G = 9.81
NOISE = 0.003
RATE = 100.0


def _rally(world: float, model: float, normal, paddle_velocity, contact: float, seed: int):
    """Eleven bounces at restitution ``world`` off a paddle (its plane through the origin at each
    touch, facing ``normal``, moving at ``paddle_velocity`` during the contact), each contact
    lasting ``contact`` s (the ball leaves from the paddle's plane then); 3 mm pictures at
    100 Hz. The estimator's history."""
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    paddle_velocity = np.asarray(paddle_velocity, float)
    rng = np.random.default_rng(seed)
    estimator = RestitutionEstimator(model, G, NOISE)
    gravity = np.array([0.0, 0.0, -G])
    t, position, velocity = 0.0, np.zeros(3), 3.4 * normal  # leaves the first impact
    estimator.on_impact(t, normal, paddle_velocity, position)
    for _ in range(11):
        # the free flight back to the paddle's plane (through the origin: the paddle is back)
        times = np.arange(0.0, 2.0, 1e-4)
        points = position + np.outer(times, velocity) + 0.5 * np.outer(times**2, gravity)
        plane = points @ normal
        flight = times[np.nonzero((plane < 0) & (times > 0.05))[0][0]]
        for tau in np.arange(0.5 / RATE, flight, 1.0 / RATE):
            seen = position + velocity * tau + 0.5 * gravity * tau**2 + rng.normal(0, NOISE, 3)
            estimator.add_picture(t + tau, seen)
        touch_velocity = velocity + gravity * flight
        touch_point = position + velocity * flight + 0.5 * gravity * flight**2
        relative = touch_velocity - paddle_velocity
        after = touch_velocity - (1 + world) * (relative @ normal) * normal
        # the contact: the ball leaves ``contact`` s later from the paddle's plane, at the
        # restitution as a contact is calibrated (release speed over touch speed)
        t += flight + contact
        velocity = after
        position = touch_point + paddle_velocity * contact
        estimator.on_impact(t, normal, paddle_velocity, position)
    return estimator.history


#: The paddle moves up at the speed that keeps a 3.4 m/s rally at restitution 0.75.
LIFT = 3.4 * 0.25 / 1.75
CASES = {
    "level": ((0, 0, 1), (0, 0, LIFT), 0.0),
    "tilted-sideways": ((0.1, -0.05, 1), (0.05, 0.0, LIFT), 0.0),
    "long-contact": ((0, 0, 1), (0, 0, LIFT), 0.016),
}


@pytest.mark.parametrize("seed", [0, 1, 2], ids=lambda s: f"seed{s}")
@pytest.mark.parametrize("case", CASES, ids=str)
def test_the_estimate_converges_within_0_02_after_10_bounces(case, seed):
    normal, paddle_velocity, contact = CASES[case]
    history = _rally(0.75, 0.8, normal, paddle_velocity, contact, seed)
    assert len(history) == 10  # the first and the last impact see one side each
    assert history[-1] == pytest.approx(0.75, abs=0.02)
    assert abs(history[-1] - 0.75) < abs(0.8 - 0.75)  # it moved from the model towards the world


@pytest.mark.parametrize("seed", [0, 1], ids=lambda s: f"seed{s}")
def test_in_a_rally_from_camera_frames_alone_within_0_02_after_10_bounces(dual_panda, seed):
    """The world's restitution 0.75 against the setter's 0.8, the mismatch camera (3 mm, 100 Hz,
    20 ms late, 5% dropped): the belief finds the impacts itself (tests/test_loop.py proves it
    never reads the world's)."""
    settings = SetterSettings()
    world = KinematicWorld(dual_panda, BallWorld(G, 0.75), settings.dt)
    log = start_rally_episode(
        dual_panda, make_throw("random", G, seed),
        RallyOptions(SetGoal(height=0.6), CameraSettings(NOISE, RATE, 0.02, 0.05), seed),
        settings, BallWorld(G, 0.8), 9.5, stop_below=TABLE_TOP, simulator=world,
    ).finish()  # fmt: skip
    estimates = log.restitution_estimates
    assert len(estimates) >= 10 and log.ended == "completed"
    assert estimates[9] == pytest.approx(0.75, abs=0.02)


def test_before_any_bounce_the_estimate_is_the_model():
    assert RestitutionEstimator(0.8, G, NOISE).value == 0.8


@pytest.mark.parametrize("drop", [0.0, 0.05, 0.3], ids=lambda p: f"drop{p:g}")
def test_the_camera_drops_the_share_asked_for(drop):
    camera = Camera(CameraSettings(NOISE, RATE, 0.01, drop), seed=3)
    for k in range(50000):
        camera.capture(k * 0.002, np.zeros(3))
    total = camera.taken + camera.dropped
    assert total == 10000  # every picture due is taken or lost
    assert camera.dropped / total == pytest.approx(drop, abs=0.01)


def test_dropping_keeps_the_noise_of_the_pictures_kept():
    """The drops are drawn apart from the noise: with none dropped, the same pictures."""
    kept = Camera(CameraSettings(NOISE, RATE, 0.0, 0.0), seed=5)
    other = Camera(CameraSettings(NOISE, RATE, 0.0, 1e-9), seed=5)
    for camera in (kept, other):
        camera.capture(0.0, np.zeros(3))
    np.testing.assert_array_equal(kept.deliver(0.0)[0].position, other.deliver(0.0)[0].position)
