"""The setter's collision model: convex links, paddle prism, pair set, home clearance,
obstacles."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from robots.collision import (
    FR3_GEOMETRY_ALLOWANCE,
    FR3_SELF_COLLISION_MARGIN,
    add_obstacle,
    fr3_self_pairs,
    link_number,
    setter_collision_avoidance,
    setter_collision_model,
    setter_pairs,
)
from tests.helpers import random_configuration
from wbc import Configuration, InvalidArgumentError
from wbc.checks import min_pair_distances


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


def test_fr3_self_pairs_are_each_arm_s_links_three_apart(setter_model):
    pairs = fr3_self_pairs(setter_model)
    numbers = [(link_number(a), link_number(b)) for a, b in pairs]
    assert len(pairs) == 30  # franka-sim's 15 per arm
    assert all(arm_a == arm_b and k_a >= 0 and k_b <= 7 and k_b - k_a >= 3
               for (arm_a, k_a), (arm_b, k_b) in numbers)  # fmt: skip
    assert ("left_panda_link1_0", "left_panda_link5_0") in pairs
    assert ("right_panda_link0_0", "right_panda_link7_0") in pairs


def test_the_panda_has_no_margins_and_the_registered_pairs(dual_panda, setter_model):
    constraint = setter_collision_avoidance(dual_panda, setter_model)
    assert not constraint.margins.any()
    assert {frozenset(p) for p in constraint.pairs} == names_of(
        setter_model, setter_model.collisionPairs
    )


def test_an_fr3_keeps_its_own_links_its_margin_apart(dual_panda, setter_model):
    fr3 = setter_collision_avoidance(dual_panda, setter_model, "fr3", max_pairs=400)
    own = {frozenset(pair) for pair in fr3_self_pairs(setter_model)}
    registered = names_of(setter_model, setter_model.collisionPairs)
    assert {frozenset(p) for p in fr3.pairs} == registered | own  # link0's, 1/4, 4/7 added
    margin = FR3_SELF_COLLISION_MARGIN + FR3_GEOMETRY_ALLOWANCE
    for pair, value in zip(fr3.pairs, fr3.margins, strict=True):
        assert value == (margin if frozenset(pair) in own else 0.0), pair
    # a folded arm: every own pair within d_i + margin has a row, bounded on d - margin
    rng = np.random.default_rng(3)
    brought_in = 0
    for _ in range(6):
        config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
        _, bounds = fr3.compute_inequalities(config, 0.01)
        kept = fr3.pair_distances(config)
        exact = {
            frozenset((m.first, m.second)): m.distance
            for m in min_pair_distances(dual_panda.model, setter_model, list(fr3.pairs),
                                        config.q[None])
        }  # fmt: skip
        near = {p for p, d in exact.items() if p in own and d < fr3.influence_distance + margin}
        assert near == {frozenset((p.first, p.second)) for p in kept} & own
        brought_in += sum(1 for p in near if exact[p] >= fr3.influence_distance)
        rate = fr3.xi / (fr3.influence_distance - fr3.safety_distance)
        expected = [rate * (p.distance - p.margin - fr3.safety_distance) for p in kept]
        np.testing.assert_allclose(bounds, expected, atol=1e-12)
    assert brought_in > 0  # the margin did add rows the Panda would not have


def test_an_fr3_at_home_has_no_rows(dual_panda, setter_model):
    fr3 = setter_collision_avoidance(dual_panda, setter_model, "fr3")
    rows, _ = fr3.compute_inequalities(Configuration(dual_panda.model, dual_panda.q_home), 0.01)
    assert rows.shape == (0, 14)


def test_an_unknown_robot_model_is_refused(dual_panda, setter_model):
    with pytest.raises(InvalidArgumentError, match="valid models are: panda, fr3"):
        setter_collision_avoidance(dual_panda, setter_model, "ur5")
