"""Tests of the centre-of-mass task."""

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
from wbc import ComTask, Configuration, InvalidArgumentError


@pytest.fixture(scope="module")
def talos() -> pin.Model:
    return example_robot_data.load("talos").model


def test_jacobian_matches_finite_differences_on_a_floating_base(talos):
    config = Configuration(talos)
    task = ComTask(config)
    for _ in range(3):
        config.update(pin.randomConfiguration(talos))
        numeric = finite_difference_jacobian(task, config)
        np.testing.assert_allclose(task.compute_jacobian(config), numeric, atol=1e-6)


def test_com_and_jacobian_equal_pinocchio_full_pass(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = ComTask(config)
    reference = dual_panda.model.createData()
    for _ in range(3):
        q = random_configuration(dual_panda, rng)
        config.update(q)
        jacobian = pin.jacobianCenterOfMass(dual_panda.model, reference, q)
        np.testing.assert_allclose(task.compute_jacobian(config), jacobian, atol=1e-12)
        np.testing.assert_allclose(task.compute_com(config), reference.com[0], atol=1e-12)


def test_desired_velocity_consistent_and_never_stale(dual_panda, rng):
    config = Configuration(dual_panda.model)
    task = ComTask(config, gain=4.0)
    np.testing.assert_allclose(task.compute_error(config), 0.0, atol=1e-15)
    for _ in range(5):
        config.update(random_configuration(dual_panda, rng))
        task.set_target(rng.normal(size=3), rng.normal(size=3))
        assert_desired_velocity_consistent(task, config)


def test_rejects_bad_arguments(dual_panda):
    config = Configuration(dual_panda.model)
    with pytest.raises(InvalidArgumentError, match=r"shape \(3,\), got \(2,\)"):
        ComTask(config, target=[0.0, 1.0])
    task = ComTask(config)
    with pytest.raises(InvalidArgumentError, match="finite"):
        task.set_target([0.0, np.nan, 1.0])
    massless = pin.Model()
    massless.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "joint")
    with pytest.raises(InvalidArgumentError, match="mass"):
        ComTask(Configuration(massless))
