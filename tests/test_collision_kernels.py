"""The pieces of CollisionAvoidance's tick: the in-place view of the geometry placements, each
joint's Jacobian columns, and the compiled broad phase against NumPy."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robots.collision import setter_collision_model
from tests.helpers import random_configuration
from wbc import Configuration
from wbc.constraints import CollisionAvoidance, bounding_spheres
from wbc.constraints.geometry import joint_supports, placement_copy, placement_view
from wbc.constraints.kernels import broad_phase


@pytest.fixture(scope="module")
def setter_model(dual_panda):
    return setter_collision_model(dual_panda)


def test_placement_view_follows_every_update(dual_panda, setter_model):
    data, geometry_data = dual_panda.model.createData(), pin.GeometryData(setter_model)
    view = placement_view(geometry_data)
    assert view is not None and view.shape == (len(setter_model.geometryObjects), 12)
    assert not view.flags.writeable
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = random_configuration(dual_panda, rng)
        pin.updateGeometryPlacements(dual_panda.model, data, setter_model, geometry_data, q)
        expected = [
            np.concatenate([m.rotation.ravel("F"), m.translation]) for m in geometry_data.oMg
        ]
        np.testing.assert_array_equal(view, expected)
        np.testing.assert_array_equal(placement_copy(geometry_data), expected)


def test_joint_supports_are_the_nonzero_columns_of_each_joint_jacobian(dual_panda):
    humanoid = pin.buildSampleModelHumanoidRandom()  # a free flyer: joints of nv 6 too
    bounds = -np.ones(humanoid.nq), np.ones(humanoid.nq)
    cases = [
        (dual_panda.model, dual_panda.q_home),
        (humanoid, pin.randomConfiguration(humanoid, *bounds)),
    ]
    for robot_model, q in cases:
        data = robot_model.createData()
        pin.computeJointJacobians(robot_model, data, q)
        support = joint_supports(robot_model)
        assert support.shape == (robot_model.njoints, robot_model.nv) and not support[0].any()
        for joint in range(1, robot_model.njoints):
            jacobian = pin.getJointJacobian(robot_model, data, joint, pin.ReferenceFrame.WORLD)
            nonzero = np.abs(jacobian).max(axis=0) > 0.0
            assert not (nonzero & ~support[joint]).any()
            np.testing.assert_array_equal(
                np.where(support[joint], data.J, 0.0), jacobian, err_msg=str(joint)
            )


def test_broad_phase_keeps_the_pairs_whose_spheres_are_within_reach(dual_panda, setter_model):
    data, geometry_data = dual_panda.model.createData(), pin.GeometryData(setter_model)
    centres, radii = bounding_spheres(setter_model)
    first = np.array([pair.first for pair in setter_model.collisionPairs], dtype=np.int64)
    second = np.array([pair.second for pair in setter_model.collisionPairs], dtype=np.int64)
    reach = radii[first] + radii[second] + 0.05
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = random_configuration(dual_panda, rng)
        pin.updateGeometryPlacements(dual_panda.model, data, setter_model, geometry_data, q)
        homogeneous = np.array([m.homogeneous for m in geometry_data.oMg])
        world = np.einsum("nij,nj->ni", homogeneous[:, :3, :3], centres) + homogeneous[:, :3, 3]
        gaps = np.linalg.norm(world[first] - world[second], axis=1)
        kept = broad_phase(placement_copy(geometry_data), centres, first, second, reach)
        assert kept.dtype == np.int64 and 0 < len(kept) < len(first)
        # NumPy's norm and the kernel's may differ in the last bit: only at the boundary
        clear = np.abs(gaps - reach) > 1e-12
        np.testing.assert_array_equal(
            np.isin(np.arange(len(first)), kept)[clear], (gaps < reach)[clear]
        )


def test_the_viewed_geometry_data_cannot_be_replaced(dual_panda, setter_model):
    """The constraint reads its placements through a view of its own GeometryData's storage:
    the data is a read-only property, so the view never outlives it."""
    constraint = CollisionAvoidance(dual_panda.model, setter_model)
    assert len(constraint.geometry_model.collisionPairs) == len(constraint.pairs)
    with pytest.raises(AttributeError):
        constraint.geometry_data = pin.GeometryData(setter_model)  # type: ignore[misc]


def test_copied_placements_give_the_same_rows(dual_panda, setter_model, monkeypatch):
    """Another Pinocchio layout (no view): the placements are copied after each update."""
    viewed = CollisionAvoidance(dual_panda.model, setter_model, influence_distance=0.3)
    monkeypatch.setattr("wbc.constraints.collision.placement_view", lambda data: None)
    copied = CollisionAvoidance(dual_panda.model, setter_model, influence_distance=0.3)
    config = Configuration(dual_panda.model)
    rng = np.random.default_rng(2)
    for _ in range(3):
        config.update(random_configuration(dual_panda, rng))
        rows, bounds = viewed.compute_inequalities(config, 0.01)
        assert len(rows) > 0
        copied_rows, copied_bounds = copied.compute_inequalities(config, 0.01)
        np.testing.assert_array_equal(rows, copied_rows)
        np.testing.assert_array_equal(bounds, copied_bounds)
