"""The ball-sensor protocol: the virtual ball's sensor hands over frames only, the camera
model's, and a belief fed by it is the belief fed by the camera on the same ball."""

from __future__ import annotations

import numpy as np

from experiments.setter.physics.ball import BallState, BallWorld, step_ball
from experiments.setter.sense.ball_sensor import BallSensor, VirtualBallSensor
from experiments.setter.sense.belief import BallBelief
from experiments.setter.sense.sensing import CameraSettings

CAMERA = CameraSettings(noise=0.003, rate=100.0, latency=0.01, drop=0.1)


def flight(n=300, dt=0.002):
    world = BallWorld(gravity=9.81, restitution=0.8)
    ball = BallState(np.array([0.1, 0.0, 1.5]), np.array([0.2, -0.1, 1.0]))
    for _ in range(n):
        yield ball
        ball = step_ball(ball, dt, world)


def test_the_virtual_sensor_is_a_ball_sensor_of_timestamped_frames():
    current = {"ball": None}
    sensor: BallSensor = VirtualBallSensor(lambda: current["ball"], CAMERA, seed=4)
    frames = []
    for k, ball in enumerate(flight()):
        current["ball"] = ball
        frames += sensor.frames(0.002 * k)
    times = [f.t for f in frames]
    assert frames and times == sorted(times) and len(set(times)) == len(times)
    assert all(f.position.shape == (3,) for f in frames)
    assert sensor.noise == CAMERA.noise


#: The setter's paddle, far below the ball's flight.
PADDLE = (np.array([0.0, 0.0, -5.0]), np.array([0.0, 0.0, 1.0]))


def test_a_belief_on_the_sensor_is_the_belief_on_the_camera():
    current = {"ball": None}
    sensor = VirtualBallSensor(lambda: current["ball"], CAMERA, seed=4)
    with_sensor = BallBelief(9.81, CAMERA, seed=4, sensor=sensor)
    with_camera = BallBelief(9.81, CAMERA, seed=4)
    far = BallState(np.zeros(3), np.zeros(3))  # what the sensor's belief is told: ignored
    for k, ball in enumerate(flight()):
        current["ball"] = ball
        t = 0.002 * k
        assert with_sensor.sense(t, far, PADDLE, 0.8) == with_camera.sense(t, ball, PADDLE, 0.8)
    a, b = with_sensor.estimate(0.6), with_camera.estimate(0.6)
    assert a is not None and b is not None
    assert np.allclose(a.position, b.position) and np.allclose(a.velocity, b.velocity)
