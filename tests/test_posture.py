"""Tests of the posture task."""

from __future__ import annotations

import numpy as np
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
