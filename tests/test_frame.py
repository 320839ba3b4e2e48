"""Tests of the world-frame pose task."""

from __future__ import annotations

import example_robot_data
import numpy as np
import pinocchio as pin
import pytest

from tests.helpers import (
    assert_desired_velocity_consistent,
    finite_difference_jacobian,
    random_configuration,
)
from wbc import Configuration, FrameTask, InvalidArgumentError, RelativePoseTask, UnknownNameError


@pytest.fixture(scope="module")
def talos() -> pin.Model:
    """A floating-base model: the free flyer's columns are in the base's local frame."""
    return example_robot_data.load("talos").model


def test_jacobian_matches_finite_differences(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = FrameTask(config, dual_panda.paddle_frame)
    for _ in range(5):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(pin.SE3.Random())  # Jlog3 makes the Jacobian exact away from the target
        numeric = finite_difference_jacobian(task, config)
        np.testing.assert_allclose(task.compute_jacobian(config), numeric, atol=1e-5)


def test_jacobian_matches_finite_differences_on_a_floating_base(talos, rng):
    config = Configuration(talos)
    task = FrameTask(config, "gripper_left_base_link")
    for _ in range(3):
        config.update(pin.randomConfiguration(talos))
        task.set_target(pin.SE3.Random())
        numeric = finite_difference_jacobian(task, config)
        np.testing.assert_allclose(task.compute_jacobian(config), numeric, atol=1e-5)


def test_equals_the_relative_pose_task_to_the_world(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    target = pin.SE3.Random()
    world = RelativePoseTask(config, dual_panda.paddle_frame, "universe", target=target)
    task = FrameTask(config, dual_panda.paddle_frame, target=target)
    np.testing.assert_allclose(task.compute_error(config), world.compute_error(config), atol=1e-12)
    np.testing.assert_allclose(
        task.compute_jacobian(config), world.compute_jacobian(config), atol=1e-12
    )


def test_default_target_is_the_current_placement_and_errors_are_world_axes(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    task = FrameTask(config, dual_panda.paddle_frame)
    np.testing.assert_allclose(task.compute_error(config), 0.0, atol=1e-12)
    placement = task.compute_placement(config)
    rotation = pin.exp3(np.array([0.0, 0.0, 0.2]))
    task.set_target(
        pin.SE3(rotation @ placement.rotation, placement.translation + np.array([0.1, 0, 0]))
    )
    np.testing.assert_allclose(task.compute_error(config), [0.1, 0, 0, 0, 0, 0.2], atol=1e-12)


def test_feedforward_is_the_error_rate_of_a_moving_target(dual_panda, rng):
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    task = FrameTask(config, dual_panda.paddle_frame)
    start = pin.SE3.Random()
    velocity = rng.normal(size=6)

    def error_at(t: float) -> np.ndarray:
        moved = pin.SE3(
            pin.exp3(velocity[3:] * t) @ start.rotation, start.translation + velocity[:3] * t
        )
        task.set_target(moved, velocity)
        return task.compute_error(config)

    step = 1e-6
    rate = (error_at(step) - error_at(-step)) / (2 * step)
    error_at(0.0)
    np.testing.assert_allclose(task.compute_feedforward(config), rate, atol=1e-6)


def test_desired_velocity_consistent_and_never_stale(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = FrameTask(config, dual_panda.paddle_frame, gain=5.0)
    for _ in range(5):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(pin.SE3.Random(), rng.normal(size=6))
        assert_desired_velocity_consistent(task, config)


def test_rejects_bad_arguments(dual_panda):
    config = Configuration(dual_panda.model)
    with pytest.raises(UnknownNameError):
        FrameTask(config, "no_such_frame")
    task = FrameTask(config, dual_panda.paddle_frame)
    with pytest.raises(InvalidArgumentError, match=r"pinocchio\.SE3"):
        task.set_target(np.eye(4))
    with pytest.raises(InvalidArgumentError, match=r"shape \(6,\)"):
        task.set_target(pin.SE3.Identity(), velocity=[0.0, 1.0])
    with pytest.raises(InvalidArgumentError):
        FrameTask(config, dual_panda.paddle_frame, gain=-1.0)


def test_an_unknown_frame_on_a_large_model_suggests_the_closest_names(talos):
    config = Configuration(talos)
    with pytest.raises(UnknownNameError) as caught:
        FrameTask(config, "left_sole")
    message = str(caught.value)
    assert "left_sole_link" in message and f"{len(talos.frames)} valid frames" in message
    assert len(message) < 300, message
    assert len(caught.value.valid) == len(talos.frames)  # all of them, for code
    with pytest.raises(UnknownNameError, match="none is close"):
        config.get_frame_id("qwertzuiop")


def test_an_unknown_frame_gives_the_close_matches_not_every_frame(dual_panda):
    # docs/your-robot.md: "an unknown name raises wbc.UnknownNameError listing the close matches"
    with pytest.raises(UnknownNameError) as caught:
        Configuration(dual_panda.model).get_frame_id("left_panda_hand_tc")
    message = str(caught.value)
    assert "the closest are: left_panda_hand_tcp" in message, message
    assert "right_panda_link0" not in message and len(message) < 300, message
    assert len(caught.value.valid) == len(dual_panda.model.frames)


def test_a_short_list_of_names_is_given_in_full():
    with pytest.raises(UnknownNameError, match=r"valid solvers are: a, b, c$"):
        raise UnknownNameError("solver", "d", ["c", "b", "a"])


def test_a_non_finite_target_is_refused_and_the_old_one_kept(dual_panda):
    config = Configuration(dual_panda.model)
    task = FrameTask(config, dual_panda.paddle_frame)
    kept = pin.SE3(pin.utils.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.1, 0.2, 0.3]))
    task.set_target(kept)
    for bad in (np.array([np.nan, 0.0, 0.0]), np.array([0.0, -np.inf, 0.0])):
        with pytest.raises(InvalidArgumentError, match="target must be finite"):
            task.set_target(pin.SE3(np.eye(3), bad))
        rotation = np.eye(3)
        rotation[1, 2] = bad.sum()
        with pytest.raises(InvalidArgumentError, match="target must be finite"):
            task.set_target(pin.SE3(rotation, np.zeros(3)))
    assert task.target.isApprox(kept, 0.0)
