"""Tests of the relative-pose (closed-chain) task."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tests.helpers import (
    assert_desired_velocity_consistent,
    finite_difference_jacobian,
    random_configuration,
)
from wbc import Configuration, InvalidArgumentError, RelativePoseTask, UnknownNameError


def test_jacobian_matches_finite_differences_anywhere(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = RelativePoseTask(config, dual_panda.left_hand_frame, dual_panda.paddle_frame)
    for _ in range(5):
        config.update(random_configuration(dual_panda, rng))
        # a seeded target (not pin.SE3.Random: Pinocchio's unseeded global generator) whose
        # relative rotation stays below pi, where log3 and a finite difference are well defined
        axis = rng.normal(size=3)
        rotation = pin.exp3(rng.uniform(0.2, 2.5) * axis / np.linalg.norm(axis))
        offset = pin.SE3(rotation, rng.normal(size=3) * 0.1)
        task.set_target(task.compute_relative_transform(config) * offset)
        numeric = finite_difference_jacobian(task, config)
        np.testing.assert_allclose(task.compute_jacobian(config), numeric, atol=1e-5)


def test_error_is_zero_at_home_grip(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    task = dual_panda.make_closed_chain_task(config)
    assert np.max(np.abs(task.compute_error(config))) < 1e-8


def test_error_is_target_minus_measured(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    task = RelativePoseTask(config, dual_panda.left_hand_frame, dual_panda.paddle_frame)
    measured = task.compute_relative_transform(config)
    offset = pin.SE3(np.eye(3), np.array([0.01, -0.02, 0.03]))
    task.set_target(measured * offset)
    error = task.compute_error(config)
    np.testing.assert_allclose(error[:3], measured.rotation @ offset.translation, atol=1e-12)
    np.testing.assert_allclose(error[3:], 0.0, atol=1e-12)


def test_construction_validates(dual_panda):
    config = Configuration(dual_panda.model)
    with pytest.raises(UnknownNameError):
        RelativePoseTask(config, "no_such_frame", dual_panda.paddle_frame)
    with pytest.raises(InvalidArgumentError):
        RelativePoseTask(config, dual_panda.paddle_frame, dual_panda.paddle_frame)
    with pytest.raises(InvalidArgumentError):
        RelativePoseTask(config, dual_panda.left_hand_frame, dual_panda.paddle_frame, gain=-1.0)


def test_desired_velocity_is_feedforward_plus_gain_error_and_never_stale(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = RelativePoseTask(config, dual_panda.left_hand_frame, dual_panda.paddle_frame, gain=7.0)
    pin.seed(3)
    for _ in range(10):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(pin.SE3.Random())
        assert_desired_velocity_consistent(task, config)


@pytest.mark.parametrize(
    "target",
    [
        pin.SE3(np.eye(3), np.array([0.1, np.nan, 0.0])),
        pin.SE3(np.diag([1.0, 1.0, np.inf]), np.zeros(3)),
        np.eye(4),
    ],
    ids=["nan-translation", "infinite-rotation", "not-se3"],
)
def test_a_bad_target_is_refused_and_the_old_one_kept(dual_panda, target):
    config = Configuration(dual_panda.model)
    task = RelativePoseTask(config, dual_panda.left_hand_frame, dual_panda.paddle_frame)
    kept = pin.SE3(pin.utils.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.1, 0.2, 0.3]))
    task.set_target(kept)
    with pytest.raises(InvalidArgumentError, match=r"must be (finite|a pinocchio\.SE3)"):
        task.set_target(target)
    assert task.target.isApprox(kept, 0.0)


def test_the_relative_transform_is_the_placements_composed_exactly(dual_panda, rng):
    """``compute_relative_transform`` (read in place from the data) is ``T_ref^-1 T_frame`` of
    the configuration's placement copies, bit for bit, and a new SE3 each call."""
    config = Configuration(dual_panda.model)
    task = RelativePoseTask(config, dual_panda.left_hand_frame, dual_panda.paddle_frame)
    for _ in range(5):
        config.update(random_configuration(dual_panda, rng))
        expected = config.get_transform_frame_to_world(dual_panda.paddle_frame).actInv(
            config.get_transform_frame_to_world(dual_panda.left_hand_frame)
        )
        measured = task.compute_relative_transform(config)
        np.testing.assert_array_equal(measured.homogeneous, expected.homogeneous)
        measured.translation = np.zeros(3)  # a copy: the data's placements are untouched
        again = task.compute_relative_transform(config)
        np.testing.assert_array_equal(again.homogeneous, expected.homogeneous)
