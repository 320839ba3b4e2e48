"""min_pair_distances: the minimum distance of each pair along a log, and the sample where."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from wbc import InvalidArgumentError
from wbc.checks import min_pair_distances

RADIUS = 0.1
WALL = 0.3  # the fixed sphere's centre on x (m)


@pytest.fixture(scope="module")
def slider():
    """A sphere on a prismatic x joint and a fixed sphere at x = WALL: d = WALL - q - 2 RADIUS."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "x")
    geometry_model = pin.GeometryModel()
    for name, parent, x in (("ball", joint, 0.0), ("wall", 0, WALL)):
        placement = pin.SE3(np.eye(3), np.array([x, 0.0, 0.0]))
        geometry_model.addGeometryObject(
            pin.GeometryObject(name, parent, 0, placement, coal.Sphere(RADIUS))
        )
    return model, geometry_model


def test_min_pair_distances_gives_the_minimum_and_when(slider):
    model, geometry_model = slider
    q_log = np.linspace(-0.1, 0.1, 21)[:, None]  # d from 0.2 down to 0.0
    (minimum,) = min_pair_distances(model, geometry_model, [("wall", "ball")], q_log)
    assert (minimum.first, minimum.second) == ("ball", "wall")
    assert minimum.distance == pytest.approx(0.0, abs=1e-9) and minimum.sample == 20
    with pytest.raises(InvalidArgumentError, match=r"shape \(T, 1\)"):
        min_pair_distances(model, geometry_model, [("wall", "ball")], np.zeros((3, 2)))
