"""The pieces of CollisionAvoidance's tick: the in-place view of the geometry placements and the
compiled broad phase against NumPy."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from robots.collision import setter_collision_model
from tests.helpers import random_configuration
from wbc import Configuration
from wbc.constraints import CollisionAvoidance, bounding_spheres, bounding_volumes
from wbc.constraints.proximity import broad_phase, damper_rows
from wbc.kinematics import joint_supports
from wbc.placements import placement_copy


@pytest.fixture(scope="module")
def setter_model(dual_panda):
    return setter_collision_model(dual_panda)


def _box_gaps(homogeneous, centres, half_extents, boxes, points):
    """NumPy: distance from each world point (k, 3) to geometry ``boxes[k]``'s placed box."""
    rotation, translation = homogeneous[boxes, :3, :3], homogeneous[boxes, :3, 3]
    local = np.einsum("kij,ki->kj", rotation, points - translation) - centres[boxes]
    return np.linalg.norm(np.maximum(np.abs(local) - half_extents[boxes], 0.0), axis=1)


def test_broad_phase_keeps_the_pairs_within_reach_of_both_bounds(dual_panda, setter_model):
    data, geometry_data = dual_panda.model.createData(), pin.GeometryData(setter_model)
    centres, radii, half_extents, swept = bounding_volumes(setter_model)
    first = np.array([pair.first for pair in setter_model.collisionPairs], dtype=np.int64)
    second = np.array([pair.second for pair in setter_model.collisionPairs], dtype=np.int64)
    reach = np.stack(
        [radii[first] + radii[second] + 0.05, radii[first] + swept[second] + 0.05,
         radii[second] + swept[first] + 0.05], axis=1,
    )  # fmt: skip
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = random_configuration(dual_panda, rng)
        pin.updateGeometryPlacements(dual_panda.model, data, setter_model, geometry_data, q)
        homogeneous = np.array([m.homogeneous for m in geometry_data.oMg])
        world = np.einsum("nij,nj->ni", homogeneous[:, :3, :3], centres) + homogeneous[:, :3, 3]
        gaps = np.stack(
            [np.linalg.norm(world[first] - world[second], axis=1),
             _box_gaps(homogeneous, centres, half_extents, second, world[first]),
             _box_gaps(homogeneous, centres, half_extents, first, world[second])], axis=1,
        )  # fmt: skip
        slack = np.empty(len(first))
        kept = broad_phase(
            placement_copy(geometry_data.oMg), centres, half_extents, first, second, reach,
            np.arange(len(first)), slack,
        )  # fmt: skip
        assert kept.dtype == np.int64 and 0 < len(kept) < len(first)
        # NumPy's sums and the kernel's may differ in the last bit: only at the boundary
        clear = (np.abs(gaps - reach) > 1e-12).all(axis=1)
        np.testing.assert_array_equal(
            np.isin(np.arange(len(first)), kept)[clear], (gaps < reach).all(axis=1)[clear]
        )
        spheres_only = (gaps[:, 0] < reach[:, 0]).sum()
        assert len(kept) < spheres_only  # the boxes drop pairs (the table's) the spheres keep


def test_no_pair_within_the_influence_distance_is_dropped(dual_panda, setter_model):
    """The kept pairs are exactly those coal finds within the influence distance (every pair
    computed by coal here, none skipped): the broad phase's bounds drop only farther ones."""
    influence = 0.05
    count = len(setter_model.collisionPairs)
    constraint = CollisionAvoidance(
        dual_panda.model, setter_model, influence_distance=influence, max_pairs=count
    )
    reference = pin.GeometryData(setter_model)
    names = [geometry.name for geometry in setter_model.geometryObjects]
    config = Configuration(dual_panda.model)
    rng = np.random.default_rng(3)
    for _ in range(20):
        config.update(random_configuration(dual_panda, rng))
        pin.updateGeometryPlacements(dual_panda.model, config.data, setter_model, reference)
        pin.computeDistances(setter_model, reference)
        pairs = zip(setter_model.collisionPairs, reference.distanceResults, strict=True)
        expected = {
            frozenset((names[pair.first], names[pair.second]))
            for pair, result in pairs
            if result.min_distance < influence
        }
        kept = {frozenset((pair.first, pair.second)) for pair in constraint.pair_distances(config)}
        assert kept == expected


def test_bounding_volumes_contain_the_shapes_and_flag_unbounded_ones(setter_model):
    centres, radii, half_extents, swept = bounding_volumes(setter_model)
    sphere_centres, sphere_radii = bounding_spheres(setter_model)
    np.testing.assert_array_equal(sphere_centres, centres)
    np.testing.assert_array_equal(sphere_radii, radii)
    assert centres.shape == half_extents.shape == (len(setter_model.geometryObjects), 3)
    assert swept.shape == (len(setter_model.geometryObjects),) and (swept >= 0).all()
    for index, geometry in enumerate(setter_model.geometryObjects):
        shape = geometry.geometry
        if hasattr(shape, "points"):  # a convex hull: every vertex inside its box
            points = np.array(shape.points())
            assert (np.abs(points - centres[index]) <= half_extents[index] + 1e-12).all()
    plane = pin.GeometryModel()
    plane.addGeometryObject(
        pin.GeometryObject("floor", 0, pin.SE3.Identity(), coal.Halfspace(np.array([0, 0, 1.0]), 0))
    )
    _, plane_radii, plane_extents, _ = bounding_volumes(plane)
    assert np.isinf(plane_extents).all() and np.isinf(plane_radii).all()


def test_the_viewed_geometry_data_cannot_be_replaced(dual_panda, setter_model):
    """The constraint reads its placements through a view of its own GeometryData's storage:
    the data is a read-only property, so the view never outlives it."""
    constraint = CollisionAvoidance(dual_panda.model, setter_model)
    assert len(constraint.geometry_model.collisionPairs) == len(constraint.pairs)
    with pytest.raises(AttributeError):
        constraint.geometry_data = pin.GeometryData(setter_model)  # type: ignore[misc]


def test_copied_placements_give_the_same_rows(dual_panda, setter_model, monkeypatch):
    """Another Pinocchio layout (no view): the placements go into an array of the constraint's
    own."""
    viewed = CollisionAvoidance(dual_panda.model, setter_model, influence_distance=0.3)
    monkeypatch.setattr("wbc.constraints.update.placement_view", lambda data, **_: None)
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


def test_damper_rows_are_the_point_jacobians_along_the_normal(dual_panda, setter_model):
    """Each row is ``-n^T (J_b(p_b) - J_a(p_a))`` with each point's Jacobian from Pinocchio
    (the parent joint's WORLD Jacobian shifted to the point); a pair with a non-finite point or
    a degenerate normal gets no row; in contact (``|d|`` tiny) the normal is coal's."""
    model = dual_panda.model
    data = model.createData()
    q = random_configuration(dual_panda, np.random.default_rng(3))
    pin.computeJointJacobians(model, data, q)
    parents = [geometry.parentJoint for geometry in setter_model.geometryObjects]
    pairs = np.array([0, 1, 2, 3], dtype=np.int64)
    joint_first = np.array([parents[p.first] for p in setter_model.collisionPairs], np.int64)
    joint_second = np.array([parents[p.second] for p in setter_model.collisionPairs], np.int64)
    rng = np.random.default_rng(4)
    results = np.zeros((4, 10))
    results[:, 1:7] = rng.uniform(-1.0, 1.0, (4, 6))
    results[:, 0] = np.linalg.norm(results[:, 4:7] - results[:, 1:4], axis=1)
    results[1, 0] = -results[1, 0]  # penetration: the normal still points from p_a to p_b / d
    results[2, 0] = 0.0  # contact: coal's normal
    results[2, 7:] = [0.0, 0.6, 0.8]
    results[3, 4] = np.nan
    rows, normals, valid = damper_rows(
        results, data.J, joint_supports(model), joint_first, joint_second, pairs, 1e-9
    )
    assert valid.tolist() == [True, True, True, False]
    assert not rows[3].any() and all(np.abs(rows[r]).max() > 0.1 for r in range(3))
    for r in range(3):
        normal = results[r, 7:] if r == 2 else (results[r, 4:7] - results[r, 1:4]) / results[r, 0]
        np.testing.assert_allclose(normals[r], normal, rtol=0, atol=1e-15)

        def point_jacobian(joint: int, point: np.ndarray) -> np.ndarray:
            jacobian = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.WORLD)
            return jacobian[:3] - pin.skew(point) @ jacobian[3:]  # v(p) = v_O + w x p

        pair = int(pairs[r])
        expected = -normal @ (
            point_jacobian(int(joint_second[pair]), results[r, 4:7])
            - point_jacobian(int(joint_first[pair]), results[r, 1:4])
        )
        np.testing.assert_allclose(rows[r], expected, rtol=0, atol=1e-14, err_msg=f"pair {r}")
