"""The pair world's pieces that need no arm: the setpoint of a tick, the ramps in flight against
a fine numerical integral, the virtual ball on its own clock."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.franka.arm_cycle import LEAD, ramp_velocity
from experiments.franka.pair_world import InFlight, VirtualBall, ramp_setpoint
from experiments.franka.shared import ramp_at
from experiments.setter.physics.ball import BallState, BallWorld


def test_a_tick_s_setpoint_ramps_from_the_last_command_to_the_new_one():
    rng = np.random.default_rng(3)
    previous, q_dot = rng.normal(size=7), rng.normal(size=7)
    setpoint = ramp_setpoint(1.25, previous, q_dot, 0.002)
    np.testing.assert_allclose(ramp_velocity(setpoint, 1.25), previous)
    np.testing.assert_allclose(ramp_velocity(setpoint, 1.252), q_dot, atol=1e-12)
    np.testing.assert_allclose(ramp_velocity(setpoint, 1.254), q_dot, atol=1e-12)  # it holds


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("dt", [0.001, 0.002])
@pytest.mark.parametrize("late", [0.0, 0.003])
def test_the_ramps_in_flight_integrate_what_the_arm_still_has_to_play(seed, dt, late):
    """Against a midpoint sum of the arm's reference over the ramp each instant of
    [t - LEAD, t] falls in (the arm's own choice, shared.ramp_at), after a run of ticks with
    random commands, every third one ``late`` s late (a ramp's hold in the integral)."""
    rng = np.random.default_rng(seed)
    flight, previous, t = InFlight(), np.zeros(7), 0.0
    for k in range(12):
        q_dot = rng.uniform(-1.0, 1.0, 7)
        flight.add(ramp_setpoint(t, previous, q_dot, dt))
        previous, t = q_dot, t + dt + (late if k % 3 == 2 else 0.0)
    slots = np.array([ramp.pack() for ramp in flight.ramps])
    steps = 2000
    instants = t - LEAD + (np.arange(steps) + 0.5) * LEAD / steps
    expected = sum(
        ramp_velocity(flight.ramps[ramp_at(slots, s)], s) for s in instants
    ) * (LEAD / steps)  # fmt: skip
    np.testing.assert_allclose(flight.displacement(t), expected, atol=1e-9)


def test_nothing_in_flight_before_a_ramp_or_after_a_clear():
    flight = InFlight()
    assert not np.any(flight.displacement(0.3))
    flight.add(ramp_setpoint(0.0, np.zeros(7), np.ones(7), 0.001))
    assert np.all(flight.displacement(0.002) > 0)
    flight.clear()
    assert not np.any(flight.displacement(0.002))


def test_the_virtual_ball_flies_on_its_own_clock(dual_panda):
    ball = VirtualBall(dual_panda, BallWorld(gravity=9.81, restitution=0.8))
    start = BallState(np.array([2.0, 2.0, 2.0]), np.zeros(3))  # far from the paddle
    ball.reset(dual_panda.q_home, start)
    ball.fly_to(0.1, dual_panda.q_home)
    ball.fly_to(0.05, dual_panda.q_home)  # not later: nothing
    ball.fly_to(0.3, dual_panda.q_home)
    assert ball.time == 0.3
    np.testing.assert_allclose(ball.state.position[2], 2.0 - 0.5 * 9.81 * 0.3**2, atol=1e-12)
