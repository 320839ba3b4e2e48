"""Tests of the posture task."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import random_configuration
from tests.jacobian_check import assert_fused_matches_separate, finite_difference_jacobian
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
        task.compute_target_velocity(config), 10.0 * (target - q), atol=1e-12
    )


def test_rejects_wrong_size(dual_panda):
    task = PostureTask(Configuration(dual_panda.model))
    with pytest.raises(InvalidArgumentError):
        task.set_target(np.zeros(9))


def test_fused_jacobian_and_target_equal_the_separate_methods(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = PostureTask(config, gain=7.0)
    for _ in range(10):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(random_configuration(dual_panda, rng))
        assert_fused_matches_separate(task, config)
