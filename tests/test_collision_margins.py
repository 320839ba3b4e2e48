"""CollisionAvoidance's per-pair margins: a pair with margin m behaves as if its distance were
d - m (the same row and bound as the pair alone with d_s + m and d_i + m), the broad phase and
coherence stay exact with margins, and bad margins are refused naming the pair."""

from __future__ import annotations

import itertools

import coal
import numpy as np
import pinocchio as pin
import pytest

from robots.collision import setter_collision_model
from tests.helpers import random_configuration
from wbc import Configuration, InvalidArgumentError, UnknownNameError, WbcError
from wbc.checks import min_pair_distances
from wbc.constraints import CollisionAvoidance

RADIUS = 0.1
WALL = 0.3  # the fixed sphere's centre on x (m)
SAFETY, INFLUENCE = 0.01, 0.05


@pytest.fixture(scope="module")
def slider():
    """A sphere on a prismatic x joint and a fixed sphere at x = WALL: d = WALL - q - 2 RADIUS."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "x")
    model.lowerPositionLimit[:] = -1.0
    model.upperPositionLimit[:] = 1.0
    geometry_model = pin.GeometryModel()
    for name, parent, x in (("ball", joint, 0.0), ("wall", 0, WALL), ("post", 0, -WALL)):
        placement = pin.SE3(np.eye(3), np.array([x, 0.0, 0.0]))
        geometry_model.addGeometryObject(
            pin.GeometryObject(name, parent, 0, placement, coal.Sphere(RADIUS))
        )
    return model, geometry_model


@pytest.fixture(scope="module")
def setter_model(dual_panda):
    return setter_collision_model(dual_panda)


@pytest.mark.parametrize(
    ("distance", "margin", "has_row"),
    [(0.08, 0.05, True), (0.099, 0.05, True), (0.101, 0.05, False), (0.03, 0.0, True),
     (0.04, 0.05, True), (0.005, 0.02, True)],
    ids=["inside", "just_in", "just_out", "zero", "below_ds", "small_gap"],
)  # fmt: skip
def test_slider_bound_uses_the_shifted_distance(slider, distance, margin, has_row):
    model, geometry_model = slider
    constraint = CollisionAvoidance(
        model, geometry_model, [("ball", "wall")], margins={("wall", "ball"): margin}
    )
    config = Configuration(model, [WALL - 2 * RADIUS - distance])
    rows, bounds = constraint.compute_inequalities(config, 0.01)
    if not has_row:
        assert rows.shape == (0, 1)
        return
    rate = 0.5 / (INFLUENCE - SAFETY)
    np.testing.assert_allclose(rows, [[1.0]], atol=1e-9)  # the physical normal, +x
    np.testing.assert_allclose(bounds, [rate * (distance - margin - SAFETY)], atol=1e-9)
    (pair,) = constraint.pair_distances(config)
    assert pair.distance == pytest.approx(distance, abs=1e-9) and pair.margin == margin
    np.testing.assert_allclose(pair.point_second - pair.point_first, [distance, 0, 0], atol=1e-9)


def reference(dual_panda, setter_model, pair, margin):
    """The pair alone, without margin, with d_s + m and d_i + m, measuring every update."""
    return CollisionAvoidance(
        dual_panda.model, setter_model, [pair], safety_distance=SAFETY + margin,
        influence_distance=INFLUENCE + margin, coherence=False,
    )  # fmt: skip


@pytest.mark.parametrize("seed", range(4), ids=lambda s: f"seed{s}")
def test_a_pair_with_a_margin_is_the_pair_alone_with_shifted_distances(
    dual_panda, setter_model, seed
):
    """Property, over seeded random configurations and margins: every pair with d - m < d_i
    has a row (the broad phase drops none), and each margined pair's row and bound equal its
    reference's (alone, d_s + m, d_i + m)."""
    rng = np.random.default_rng(300 + seed)
    q = random_configuration(dual_panda, rng)
    config = Configuration(dual_panda.model, q)
    exact = {
        (m.first, m.second): m.distance
        for m in min_pair_distances(dual_panda.model, setter_model, None, q[None])
    }
    # margins on the pairs nearest beyond d_i (those they bring in) and a few at random
    order = sorted(exact, key=exact.get)
    near = [p for p in order if exact[p] >= INFLUENCE][:6]
    chosen = near + [order[i] for i in rng.choice(len(order), 6, replace=False)]
    margins = {pair: float(rng.uniform(0.0, 0.08)) for pair in chosen}
    constraint = CollisionAvoidance(
        dual_panda.model, setter_model, max_pairs=400, margins=margins, tolerance=1e-10
    )
    rows, bounds = constraint.compute_inequalities(config, 0.01)
    kept = constraint.pair_distances(config)
    within = {p for p, d in exact.items() if d - margins.get(p, 0.0) < INFLUENCE}
    assert {(p.first, p.second) for p in kept} == within
    assert any(p in within for p in near)  # the margins did bring pairs in
    shifted = [p.distance - p.margin for p in kept]
    assert shifted == sorted(shifted)  # closest by the shifted distance first
    for row, bound, pair in zip(rows, bounds, kept, strict=True):
        key = (pair.first, pair.second)
        alone = reference(dual_panda, setter_model, key, margins.get(key, 0.0))
        expected_rows, expected_bounds = alone.compute_inequalities(config, 0.01)
        np.testing.assert_allclose(row, expected_rows[0], rtol=0, atol=1e-9, err_msg=str(key))
        assert bound == pytest.approx(expected_bounds[0], abs=1e-9), key
        assert pair.margin == margins.get(key, 0.0)


def test_coherence_gives_the_same_rows_with_margins(dual_panda, setter_model):
    """With margins, coherence still skips pairs and never rows, bit for bit, along a motion."""
    rng = np.random.default_rng(11)
    pairs = list(setter_model.collisionPairs)
    names = [g.name for g in setter_model.geometryObjects]
    margins = {
        (names[pairs[k].first], names[pairs[k].second]): float(rng.uniform(0.0, 0.1))
        for k in rng.choice(len(pairs), len(pairs) // 3, replace=False)
    }
    options = {"max_pairs": 20, "margins": margins}
    coherent = CollisionAvoidance(dual_panda.model, setter_model, **options)
    every = CollisionAvoidance(dual_panda.model, setter_model, coherence=False, **options)
    config = Configuration(dual_panda.model)
    waypoints = [random_configuration(dual_panda, rng) for _ in range(4)]
    margined_rows = examined = 0
    for start, end in itertools.pairwise(waypoints):
        for s in np.linspace(0.0, 1.0, 120):
            config.update(start + s * (end - start))
            rows, bounds = coherent.compute_inequalities(config, 0.002)
            expected_rows, expected_bounds = every.compute_inequalities(config, 0.002)
            np.testing.assert_array_equal(rows, expected_rows)
            np.testing.assert_array_equal(bounds, expected_bounds)
            margined_rows += sum(p.margin > 0 for p in coherent.pair_distances(config))
            examined += coherent.pairs_examined
    assert margined_rows > 0
    assert examined < 480 * len(pairs)  # coherence did skip pairs


def test_no_margins_is_margins_of_zero(dual_panda, setter_model):
    rng = np.random.default_rng(5)
    config = Configuration(dual_panda.model, random_configuration(dual_panda, rng))
    plain = CollisionAvoidance(dual_panda.model, setter_model, influence_distance=0.2)
    names = [g.name for g in setter_model.geometryObjects]
    zeros = {(names[p.first], names[p.second]): 0.0 for p in setter_model.collisionPairs}
    zero = CollisionAvoidance(dual_panda.model, setter_model, influence_distance=0.2, margins=zeros)
    for got, expected in zip(
        zero.compute_inequalities(config, 0.01), plain.compute_inequalities(config, 0.01),
        strict=True,
    ):  # fmt: skip
        np.testing.assert_array_equal(got, expected)
    assert not plain.margins.any() and not plain.margins.flags.writeable


@pytest.mark.parametrize(
    ("margins", "error", "message"),
    [
        ({("ball", "wall"): -0.01}, InvalidArgumentError, r"\('ball', 'wall'\) must be finite and >= 0"),
        ({("ball", "wall"): float("inf")}, InvalidArgumentError, "must be finite and >= 0"),
        ({("ball", "wall"): "5cm"}, InvalidArgumentError, "must be a number of metres >= 0"),
        ({("ball", "wall"): True}, InvalidArgumentError, "must be a number of metres >= 0"),
        ({("wall", "post"): 0.01}, InvalidArgumentError, r"\('wall', 'post'\), which is not one"),
        ({("ball", "wall"): 0.01, ("wall", "ball"): 0.02}, InvalidArgumentError, "two margins"),
        ({("ball",): 0.01}, InvalidArgumentError, "key is a pair of two geometries"),
        ({("ball", "floor"): 0.01}, UnknownNameError, "valid geometries are: ball, post, wall"),
        ([0.01], InvalidArgumentError, "margins must map pairs"),
    ],
    ids=["negative", "inf", "text", "bool", "not_a_pair", "twice", "single", "unknown", "list"],
)  # fmt: skip
def test_bad_margins_name_the_pair_and_what_is_valid(slider, margins, error, message):
    model, geometry_model = slider
    with pytest.raises(error, match=message) as raised:
        CollisionAvoidance(
            model, geometry_model, [("ball", "wall"), ("ball", "post")], margins=margins
        )
    assert isinstance(raised.value, WbcError)
