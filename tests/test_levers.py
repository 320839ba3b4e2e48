"""Lever bounds of temporal coherence: no point of a geometry moves farther than its levers
allow between two configurations (sampled along the path, dual Panda and a prismatic slider)."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from robots.collision import setter_collision_model
from tests.helpers import random_configuration
from wbc.constraints.geometry import bounding_volumes
from wbc.constraints.levers import geometry_levers, has_lever_bounds


def _sphere_points(model, geometry_model, q, centres, radii):
    """World positions (n, 7, 3) of each bounding sphere's centre and its six axis points."""
    data, geometry_data = model.createData(), pin.GeometryData(geometry_model)
    pin.updateGeometryPlacements(model, data, geometry_model, geometry_data, q)
    offsets = np.vstack([np.zeros(3), np.eye(3), -np.eye(3)])
    points = []
    for g, placement in enumerate(geometry_data.oMg):
        radius = radii[g] if np.isfinite(radii[g]) else 0.0
        points.append([placement.act(centres[g] + radius * o) for o in offsets])
    return np.array(points)


@pytest.mark.parametrize("seed", range(4), ids=lambda s: f"seed{s}")
def test_no_point_moves_farther_than_the_levers_allow(dual_panda, seed):
    model = dual_panda.model
    geometry_model = setter_collision_model(dual_panda)
    assert has_lever_bounds(model)
    levers = geometry_levers(model, geometry_model)
    centres, radii, _, _ = bounding_volumes(geometry_model)
    rng = np.random.default_rng(seed)
    q0 = random_configuration(dual_panda, rng)
    step = rng.standard_normal(model.nq) * 0.3
    start = _sphere_points(model, geometry_model, q0, centres, radii)
    for fraction in (0.1, 0.5, 1.0):
        moved = np.linalg.norm(
            _sphere_points(model, geometry_model, q0 + fraction * step, centres, radii) - start,
            axis=2,
        ).max(axis=1)
        bound = levers @ np.abs(fraction * step)
        assert (moved <= bound + 1e-12).all()
        assert (bound[moved > 0] < 10 * moved[moved > 0] + 0.5).all()  # not uselessly loose


def test_prismatic_travel_and_world_geometries():
    model = pin.Model()
    slide = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "slide")
    model.lowerPositionLimit[:] = -0.5
    model.upperPositionLimit[:] = 0.2
    arm = model.addJoint(slide, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([0, 0.3, 0])), "z")
    geometry_model = pin.GeometryModel()
    tip = pin.SE3(np.eye(3), np.array([0.4, 0.0, 0.0]))
    for name, parent, placement in (("tip", arm, tip), ("wall", 0, pin.SE3.Identity())):
        geometry_model.addGeometryObject(
            pin.GeometryObject(name, parent, 0, placement, coal.Sphere(0.1))
        )
    levers = geometry_levers(model, geometry_model)
    # the tip: 0.4 + 0.1 from the revolute axis; the slide moves it 1 m per m
    np.testing.assert_allclose(levers, [[1.0, 0.5], [0.0, 0.0]])


def test_free_flyer_has_no_lever_bounds():
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    assert not has_lever_bounds(model)
