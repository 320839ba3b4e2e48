"""Tests for experiments.setter.physics.ball: exact flight, table-top and floor bounces, validation."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState, BallWorld, ballistic_state, step_ball


def energy(state: BallState, gravity: float) -> float:
    """Mechanical energy per unit mass (J/kg)."""
    return 0.5 * float(state.velocity @ state.velocity) + gravity * float(state.position[2])


def test_flight_matches_closed_form_over_many_steps() -> None:
    rng = np.random.default_rng(0)
    world = BallWorld(gravity=9.81)
    for _ in range(20):
        # High above the table and far from the floor's reach during the run: pure flight.
        start = BallState(
            rng.uniform(-3, 3, 3) + np.array([0.0, 0.0, 500.0]), rng.uniform(-2, 2, 3)
        )
        state, dt = start, 0.002
        for k in range(1, 2001):
            state = step_ball(state, dt, world)
            if k % 500 == 0:
                exact = ballistic_state(start, k * dt, world.gravity)
                np.testing.assert_allclose(state.position, exact.position, rtol=0, atol=1e-10)
                np.testing.assert_allclose(state.velocity, exact.velocity, rtol=0, atol=1e-10)
        exact = ballistic_state(start, 2000 * dt, world.gravity)
        assert np.max(np.abs(state.position - exact.position)) < 1e-9


def test_single_step_is_exact_closed_form() -> None:
    world = BallWorld(gravity=1.0)
    start = BallState([1.5, 0.0, 1.5], [-1.0, 0.0, 0.85])
    after = step_ball(start, 0.3, world)
    t = 0.3
    expected = np.array([1.5 - 1.0 * t, 0.0, 1.5 + 0.85 * t - 0.5 * t * t])
    np.testing.assert_allclose(after.position, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(after.velocity, [-1.0, 0.0, 0.85 - t], rtol=0, atol=1e-15)


@pytest.mark.parametrize("dt", [0.002, 0.05, 0.37])
def test_table_bounces_conserve_energy_and_stay_above_top(dt: float) -> None:
    world = BallWorld(gravity=1.0, restitution=1.0)
    state = BallState([0.1, 0.2, 1.8], [0.0, 0.0, -0.3])
    initial_energy = energy(state, world.gravity)
    lowest = np.inf
    bounces = 0
    for _ in range(int(20.0 / dt)):
        previous_vz = state.velocity[2]
        state = step_ball(state, dt, world)
        lowest = min(lowest, state.position[2])
        bounces += previous_vz < 0.0 < state.velocity[2]
        assert abs(energy(state, world.gravity) - initial_energy) < 1e-12
    assert lowest >= world.table_top - 1e-12
    assert bounces >= 3


def test_floor_bounce_conserves_energy_and_stays_above_floor() -> None:
    world = BallWorld(gravity=9.81)
    state = BallState([2.0, 0.0, 1.0], [0.0, 0.3, 0.0])  # beside the table
    initial_energy = energy(state, world.gravity)
    bounces = 0
    for _ in range(3000):
        previous_vz = state.velocity[2]
        state = step_ball(state, 0.002, world)
        bounces += previous_vz < 0.0 < state.velocity[2]
        assert state.position[2] >= world.floor_height - 1e-12
        assert abs(energy(state, world.gravity) - initial_energy) < 1e-11
    assert bounces >= 5


def test_fast_ball_does_not_tunnel_through_table_top() -> None:
    world = BallWorld(gravity=1.0)
    # 40 m/s downward, 0.1 m above the top: one 0.01 s step would carry it 0.4 m down.
    state = BallState([0.0, 0.0, 1.1], [0.0, 0.0, -40.0])
    after = step_ball(state, 0.01, world)
    assert after.position[2] > world.table_top
    assert after.velocity[2] > 0.0
    # Exact: hit at t_c, fly up for 0.01 - t_c.
    t_c = -40.0 + np.sqrt(40.0**2 + 2 * 0.1)  # root of 1.1 - 40 t - t^2 / 2 = 1
    up_speed = 40.0 + t_c
    rest = 0.01 - t_c
    np.testing.assert_allclose(after.position[2], 1.0 + up_speed * rest - 0.5 * rest**2, atol=1e-12)
    np.testing.assert_allclose(after.velocity[2], up_speed - rest, atol=1e-12)


def test_ball_beside_the_table_falls_to_the_floor() -> None:
    world = BallWorld()
    state = BallState([0.6, 0.0, 1.2], [0.0, 0.0, 0.0])  # x just outside [-0.5, 0.5]
    for _ in range(1000):
        state = step_ball(state, 0.002, world)
    assert state.position[2] < world.table_top
    assert state.position[2] >= 0.0


def test_restitution_below_one_loses_energy_and_comes_to_rest_on_table() -> None:
    world = BallWorld(gravity=1.0, restitution=0.5)
    state = BallState([0.0, 0.0, 1.5], [0.0, 0.0, 0.0])
    previous = energy(state, world.gravity)
    for _ in range(2000):
        state = step_ball(state, 0.01, world)
        current = energy(state, world.gravity)
        assert current <= previous + 1e-12
        previous = current
    assert state.position[2] == pytest.approx(world.table_top, abs=1e-9)
    assert abs(state.velocity[2]) < 1e-3


def test_resting_ball_slides_off_the_table_edge_and_falls() -> None:
    world = BallWorld(gravity=1.0, restitution=0.0)
    state = BallState([0.4, 0.0, 1.0], [0.5, 0.0, 0.0])  # on the top, heading to x = 0.5
    state = step_ball(state, 0.1, world)
    np.testing.assert_allclose(state.position, [0.45, 0.0, 1.0], atol=1e-12)
    state = step_ball(state, 1.0, world)  # leaves at t = 0.1, then falls 0.9 s
    np.testing.assert_allclose(state.position, [0.95, 0.0, 1.0 - 0.5 * 0.9**2], atol=1e-12)


def test_ball_inside_the_table_moving_down_is_turned_up() -> None:
    world = BallWorld()
    state = BallState([0.0, 0.0, 0.8], [0.0, 0.0, -0.5])
    after = step_ball(state, 0.002, world)
    assert after.velocity[2] > 0.0


def test_ballistic_state_closed_form() -> None:
    start = BallState([0.0, 1.0, 2.0], [1.0, -1.0, 3.0])
    later = ballistic_state(start, 2.0, 9.81)
    np.testing.assert_allclose(later.position, [2.0, -1.0, 2.0 + 6.0 - 0.5 * 9.81 * 4.0])
    np.testing.assert_allclose(later.velocity, [1.0, -1.0, 3.0 - 2.0 * 9.81])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"gravity": 0.0},
        {"gravity": -1.0},
        {"gravity": float("nan")},
        {"restitution": 1.5},
        {"restitution": -0.1},
        {"table_size": (1.0, 0.0, 1.0)},
        {"table_center": (0.0, float("inf"), 0.5)},
        {"floor_height": 2.0},
    ],
)
def test_world_rejects_invalid_parameters(kwargs: dict) -> None:
    with pytest.raises(ScenarioError):
        BallWorld(**kwargs)


def test_state_rejects_bad_shapes_and_nonfinite_values() -> None:
    with pytest.raises(ScenarioError, match="shape"):
        BallState([0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(ScenarioError, match="finite"):
        BallState([0.0, 0.0, np.nan], [0.0, 0.0, 0.0])
    with pytest.raises(ScenarioError):
        step_ball(BallState([0, 0, 2], [0, 0, 0]), 0.0, BallWorld())


def test_scenario_error_is_a_value_error() -> None:
    assert issubclass(ScenarioError, ValueError)


def test_state_arrays_are_read_only_copies() -> None:
    position = np.array([0.0, 0.0, 2.0])
    state = BallState(position, [0.0, 0.0, 0.0])
    position[2] = 5.0
    assert state.position[2] == 2.0
    with pytest.raises(ValueError):
        state.position[0] = 1.0
