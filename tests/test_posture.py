"""Tests of the posture task."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tests.helpers import (
    assert_desired_velocity_consistent,
    finite_difference_jacobian,
    random_configuration,
)
from wbc import Configuration, InvalidArgumentError, PostureTask


def test_jacobian_matches_finite_differences(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    task = PostureTask(config)
    task.set_target(random_configuration(dual_panda, rng))
    np.testing.assert_allclose(
        task.compute_jacobian(config), finite_difference_jacobian(task, config), atol=1e-5
    )


def test_report_form(dual_panda, rng):
    """The report's quaternary velocity lambda_q (q_d - q)."""
    q = random_configuration(dual_panda, rng)
    target = random_configuration(dual_panda, rng)
    config = Configuration(dual_panda.model, q)
    task = PostureTask(config, gain=10.0)
    task.set_target(target)
    np.testing.assert_allclose(
        task.compute_desired_velocity(config), 10.0 * (target - q), atol=1e-12
    )


@pytest.mark.parametrize("name", ["dual_panda (vector joints)", "humanoid (a free flyer)"])
def test_the_error_is_pinocchios_difference_bit_for_bit(dual_panda, rng, name):
    """On vector joints the task subtracts (no Pinocchio call), elsewhere it asks Pinocchio:
    either way the error is ``pinocchio.difference(q, q_d)``."""
    model = dual_panda.model if name.startswith("dual") else pin.buildSampleModelHumanoidRandom()
    bounds = -np.ones(model.nq), np.ones(model.nq)
    config = Configuration(model, pin.randomConfiguration(model, *bounds))
    task = PostureTask(config)
    for _ in range(5):
        config.update(pin.randomConfiguration(model, *bounds))
        task.set_target(pin.randomConfiguration(model, *bounds))
        np.testing.assert_array_equal(
            task.compute_error(config), pin.difference(model, config.q, task.target_q)
        )


def test_rejects_wrong_size(dual_panda):
    task = PostureTask(Configuration(dual_panda.model))
    with pytest.raises(InvalidArgumentError):
        task.set_target(np.zeros(9))


def test_desired_velocity_is_feedforward_plus_gain_error_and_never_stale(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = PostureTask(config, gain=7.0)
    for _ in range(10):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(random_configuration(dual_panda, rng))
        assert_desired_velocity_consistent(task, config)


@pytest.mark.parametrize("max_speed", [0.05, 0.5, 3.0])
def test_max_speed_scales_a_fast_correction_down_keeping_its_direction(dual_panda, rng, max_speed):
    for _ in range(10):
        config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
        target = random_configuration(dual_panda, rng)
        free = PostureTask(config, gain=10.0)
        bounded = PostureTask(config, gain=10.0, max_speed=max_speed)
        free.set_target(target)
        bounded.set_target(target)
        unbounded = free.compute_desired_velocity(config)
        velocity = bounded.compute_desired_velocity(config)
        fastest = np.max(np.abs(unbounded))
        assert np.max(np.abs(velocity)) == pytest.approx(min(max_speed, fastest), rel=1e-12)
        np.testing.assert_allclose(velocity, unbounded * min(1.0, max_speed / fastest), atol=1e-12)
        assert_desired_velocity_consistent(free, config)


def test_max_speed_leaves_a_slow_correction_as_it_is(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    task = PostureTask(config, gain=2.0, max_speed=1.0)
    target = config.q + rng.uniform(-0.2, 0.2, config.nq)  # 2/s * 0.2 rad = 0.4 rad/s < 1
    task.set_target(target)
    np.testing.assert_allclose(
        task.compute_desired_velocity(config), 2.0 * (target - config.q), atol=1e-12
    )
    _, rows_velocity = task.compute_rows(config)
    np.testing.assert_array_equal(rows_velocity, task.compute_desired_velocity(config))


@pytest.mark.parametrize("max_speed", [0.0, -1.0, float("nan"), float("inf"), "fast"])
def test_rejects_a_max_speed_that_is_not_a_positive_number(dual_panda, max_speed):
    with pytest.raises(InvalidArgumentError, match="max_speed"):
        PostureTask(Configuration(dual_panda.model), max_speed=max_speed)
