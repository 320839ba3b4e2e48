"""The setter's collision model: convex links, paddle prism, pair set, home clearance,
obstacles."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from robots.collision import (
    add_obstacle,
    link_number,
    setter_collision_avoidance,
    setter_collision_model,
    setter_pairs,
)
from wbc import Configuration, InvalidArgumentError
from wbc.constraints import min_pair_distances


@pytest.fixture(scope="module")
def setter_model(dual_panda):
    return setter_collision_model(dual_panda)


def names_of(geometry_model, pairs):
    objects = geometry_model.geometryObjects
    return {frozenset((objects[p.first].name, objects[p.second].name)) for p in pairs}


def test_model_is_convex_and_the_robot_model_is_untouched(dual_panda, setter_model):
    assert not any(isinstance(g.geometry, coal.BVHModelBase) for g in setter_model.geometryObjects)
    assert len(dual_panda.collision_model.collisionPairs) == 376  # the SRDF's, still there
    paddle = setter_model.geometryObjects[setter_model.getGeometryId("paddle_disk")].geometry
    corners = np.asarray(paddle.points())
    radial = np.linalg.norm(corners[:, :2], axis=1)
    assert radial.min() >= dual_panda.paddle_radius  # the prism encloses the disk
    assert radial.max() <= 1.006 * dual_panda.paddle_radius


def test_pair_set(setter_model):
    chosen = names_of(setter_model, setter_model.collisionPairs)
    assert len(chosen) == len(setter_model.collisionPairs) == 347
    assert chosen == {frozenset(pair) for pair in setter_pairs(setter_model)}
    for pair in chosen:
        parts = {name: link_number(name) for name in pair}
        if "paddle_disk" in pair:
            (other,) = pair - {"paddle_disk"}
            assert other == "table" or 1 <= parts[other][1] <= 6  # no hand, finger, link 7
        elif "table" in pair:
            (other,) = pair - {"table"}
            assert parts[other][1] >= 3
        else:
            (arm_a, link_a), (arm_b, link_b) = parts.values()
            if arm_a == arm_b:
                assert {link_a <= 3, link_b <= 3} == {True, False}
                assert min(link_a, link_b) >= 1 and max(link_a, link_b) <= 7
    assert frozenset(("left_panda_hand_0", "right_panda_leftfinger_3")) in chosen
    assert frozenset(("left_panda_link0_0", "right_panda_link0_0")) not in chosen


def test_every_pair_is_clear_at_home(dual_panda, setter_model):
    minima = min_pair_distances(dual_panda.model, setter_model, None, dual_panda.q_home[None])
    closest = min(m.distance for m in minima)
    assert closest > 0.05  # beyond d_i = 5 cm, so farther than d_s = 1 cm
    constraint = setter_collision_avoidance(dual_panda, setter_model)
    rows, _ = constraint.compute_inequalities(
        Configuration(dual_panda.model, dual_panda.q_home), 0.01
    )
    assert rows.shape == (0, 14)


def test_hands_touch_the_paddle_at_home_so_those_pairs_are_left_out(dual_panda, setter_model):
    fingers = [
        (g.name, "paddle_disk") for g in setter_model.geometryObjects if "left_panda_" in g.name
        and link_number(g.name)[1] >= 8
    ]  # fmt: skip
    minima = min_pair_distances(dual_panda.model, setter_model, fingers, dual_panda.q_home[None])
    assert min(m.distance for m in minima) < 0.01


def test_add_obstacle_goes_into_both_models(dual_panda):
    collision = setter_collision_model(dual_panda)
    visual = dual_panda.visual_model.copy()
    before = len(collision.collisionPairs)
    placement = pin.SE3(np.eye(3), np.array([0.6, 0.0, 1.5]))
    add_obstacle(collision, visual, "obstacle_pole", coal.Cylinder(0.03, 1.0), placement)
    assert collision.existGeometryName("obstacle_pole") and visual.existGeometryName(
        "obstacle_pole"
    )
    added = names_of(collision, collision.collisionPairs) - names_of(
        setter_collision_model(dual_panda), setter_collision_model(dual_panda).collisionPairs
    )
    assert (
        len(collision.collisionPairs) == before + 2 * 16 + 1
    )  # both arms' moving geometries, paddle
    assert all("obstacle_pole" in pair for pair in added)
    constraint = setter_collision_avoidance(dual_panda, collision)
    assert ("obstacle_pole", "paddle_disk") in constraint.pairs or (
        "paddle_disk",
        "obstacle_pole",
    ) in constraint.pairs


@pytest.mark.parametrize(
    ("name", "message"),
    [("pole", "start with 'obstacle'"), ("obstacle_a", "exists already")],
    ids=["prefix", "duplicate"],
)
def test_add_obstacle_refuses_bad_names(dual_panda, name, message):
    collision = setter_collision_model(dual_panda)
    visual = dual_panda.visual_model.copy()
    add_obstacle(collision, visual, "obstacle_a", coal.Sphere(0.05), pin.SE3.Identity())
    with pytest.raises(InvalidArgumentError, match=message):
        add_obstacle(collision, visual, name, coal.Sphere(0.05), pin.SE3.Identity())
