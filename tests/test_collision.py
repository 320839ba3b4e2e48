"""CollisionAvoidance: the velocity-damper rows against finite differences of coal's distance,
the influence distance, the N closest pairs, penetration, validation; the offline checker."""

from __future__ import annotations

import itertools

import coal
import numpy as np
import pinocchio as pin
import pytest

from robots.collision import setter_collision_model
from tests.helpers import random_configuration
from wbc import Configuration, InvalidArgumentError, ModelMismatchError, UnknownNameError
from wbc.checks import min_pair_distances
from wbc.constraints import CollisionAvoidance, InequalityConstraint
from wbc.constraints.distances import CoalDistances

RADIUS = 0.1
WALL = 0.3  # the fixed sphere's centre on x (m)


@pytest.fixture(scope="module")
def slider():
    """A sphere on a prismatic x joint and a fixed sphere at x = WALL: d = WALL - q - 2 RADIUS."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "x")
    model.lowerPositionLimit[:] = -1.0
    model.upperPositionLimit[:] = 1.0
    geometry_model = pin.GeometryModel()
    for name, parent, x in (("ball", joint, 0.0), ("wall", 0, WALL)):
        placement = pin.SE3(np.eye(3), np.array([x, 0.0, 0.0]))
        geometry_model.addGeometryObject(
            pin.GeometryObject(name, parent, 0, placement, coal.Sphere(RADIUS))
        )
    geometry_model.addGeometryObject(
        pin.GeometryObject("shell", joint, 0, pin.SE3.Identity(), coal.Sphere(0.05))
    )
    return model, geometry_model


@pytest.fixture(scope="module")
def setter_model(dual_panda):
    return setter_collision_model(dual_panda)


def slider_rows(slider, distance, dt=0.01, **options):
    model, geometry_model = slider
    constraint = CollisionAvoidance(model, geometry_model, [("ball", "wall")], **options)
    config = Configuration(model, [WALL - 2 * RADIUS - distance])
    return constraint, config, *constraint.compute_inequalities(config, dt)


@pytest.mark.parametrize(
    "distance", [0.045, 0.03, 0.01, 0.0005, -0.02], ids=["near_di", "mid", "at_ds", "touch", "pen"]
)
def test_slider_row_is_the_velocity_damper(slider, distance):
    constraint, _, rows, bounds = slider_rows(slider, distance)
    # moving the ball towards the wall (+x) shrinks d at 1 m/s per m/s
    np.testing.assert_allclose(rows, [[1.0]], atol=1e-9)
    rate = 0.5 / (0.05 - 0.01)
    np.testing.assert_allclose(bounds, [rate * (distance - 0.01)], atol=1e-8)
    assert constraint.max_rows == 1 and constraint.unresolved_pairs == ()


def test_penetration_asks_to_separate(slider):
    constraint, config, rows, bounds = slider_rows(slider, -0.03)
    (pair,) = constraint.pair_distances(config)
    assert pair.distance == pytest.approx(-0.03, abs=1e-9)
    np.testing.assert_allclose(pair.normal, [1.0, 0.0, 0.0], atol=1e-9)
    # q_dot <= negative bound: the ball must move away (-x) at >= rate (d_s - d)
    assert bounds[0] < 0.0 and rows[0, 0] > 0.0


@pytest.mark.parametrize("distance", [0.05, 0.2], ids=["at_di", "far"])
def test_pairs_beyond_influence_give_no_row(slider, distance):
    _, _, rows, bounds = slider_rows(slider, distance)
    assert rows.shape == (0, 1) and bounds.shape == (0,)


def test_large_step_caps_the_rate(slider):
    _, _, _, bounds = slider_rows(slider, 0.03, dt=0.5)
    assert bounds[0] == pytest.approx((0.03 - 0.01) / 0.5)


def test_follows_the_protocol_and_caches_per_revision(slider):
    constraint, config, rows, _ = slider_rows(slider, 0.03)
    assert isinstance(constraint, InequalityConstraint)
    assert constraint.model is slider[0] and constraint.name == "collision"
    again, _ = constraint.compute_inequalities(config, 0.01)
    assert again is rows and not rows.flags.writeable
    config.update([WALL - 2 * RADIUS - 0.2])
    assert constraint.compute_inequalities(config, 0.01)[0].shape == (0, 1)


@pytest.mark.parametrize("seed", range(6), ids=lambda s: f"seed{s}")
def test_rows_match_finite_differences_on_the_dual_panda(dual_panda, setter_model, seed):
    rng = np.random.default_rng(seed)
    constraint = CollisionAvoidance(
        dual_panda.model, setter_model, influence_distance=0.3, max_pairs=400, tolerance=1e-10
    )
    config = Configuration(dual_panda.model)
    q = random_configuration(dual_panda, rng)
    config.update(q)
    rows, _ = constraint.compute_inequalities(config, 0.01)
    pairs = constraint.pair_distances(config)
    assert rows.shape == (len(pairs), 14) and len(pairs) >= 3
    v = rng.standard_normal(14)
    eps = 1e-6
    shifted = []
    for sign in (1.0, -1.0):
        config.update(pin.integrate(dual_panda.model, q, sign * eps * v))
        shifted.append({(p.first, p.second): p.distance for p in constraint.pair_distances(config)})
    checked = 0
    for row, pair in zip(rows, pairs, strict=True):
        key = (pair.first, pair.second)
        if pair.distance <= 0.0 or key not in shifted[0] or key not in shifted[1]:
            continue  # penetration depth (EPA) is not smooth; a pair leaving the set is skipped
        rate = (shifted[0][key] - shifted[1][key]) / (2 * eps)
        assert -row @ v == pytest.approx(rate, rel=1e-5, abs=1e-6), key
        checked += 1
    assert checked >= 3


@pytest.mark.parametrize("seed", range(3), ids=lambda s: f"seed{s}")
def test_rows_are_the_closest_pairs_within_influence(dual_panda, setter_model, seed):
    rng = np.random.default_rng(100 + seed)
    q = random_configuration(dual_panda, rng)
    config = Configuration(dual_panda.model, q)
    exact = {
        (m.first, m.second): m.distance
        for m in min_pair_distances(dual_panda.model, setter_model, None, q[None])
    }
    influence = 0.25
    within = sorted(d for d in exact.values() if d < influence)
    wide = CollisionAvoidance(
        dual_panda.model, setter_model, influence_distance=influence, max_pairs=400
    )
    found = wide.pair_distances(config)
    # the broad phase drops no pair within d_i
    assert len(found) == len(within)
    np.testing.assert_allclose([p.distance for p in found], within, atol=1e-5)
    narrow = CollisionAvoidance(
        dual_panda.model, setter_model, influence_distance=influence, max_pairs=3
    )
    rows, _ = narrow.compute_inequalities(config, 0.01)
    assert rows.shape == (min(3, len(within)), 14) and narrow.max_rows == 3
    kept = narrow.pair_distances(config)
    assert [(p.first, p.second) for p in kept] == [(p.first, p.second) for p in found[:3]]


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"safety_distance": 0.0}, "safety_distance must be a finite number > 0"),
        ({"safety_distance": float("nan")}, "safety_distance must be a finite number > 0"),
        ({"influence_distance": 0.01}, "must exceed safety_distance"),
        ({"xi": -1.0}, "xi must be a finite number > 0"),
        ({"max_pairs": 0}, "max_pairs must be an integer >= 1"),
        ({"max_pairs": 2.5}, "max_pairs must be an integer >= 1"),
        ({"pairs": []}, "at least one pair"),
        ({"pairs": [("ball", "ball")]}, "pairs a geometry with itself"),
        ({"pairs": [("ball", "wall"), ("wall", "ball")]}, "listed twice"),
        ({"pairs": [("ball", "shell")]}, "distance never changes"),
        ({"pairs": [(0, 7)]}, r"valid indices 0\.\.2"),
        ({"pairs": [("ball",)]}, "a pair has two geometries"),
    ],
    ids=["ds0", "dsnan", "di_le_ds", "xi", "n0", "nfloat", "empty", "self", "twice",
         "same_joint", "index", "single"],
)  # fmt: skip
def test_invalid_arguments_say_what_is_valid(slider, options, message):
    model, geometry_model = slider
    options = {"pairs": [("ball", "wall")], **options}
    with pytest.raises(InvalidArgumentError, match=message):
        CollisionAvoidance(model, geometry_model, **options)


def test_unknown_geometry_lists_the_names(slider):
    with pytest.raises(UnknownNameError, match="valid geometries are: ball, shell, wall"):
        CollisionAvoidance(*slider, [("ball", "floor")])


def test_other_model_is_refused(slider, dual_panda):
    constraint = CollisionAvoidance(*slider, [("ball", "wall")])
    with pytest.raises(ModelMismatchError):
        constraint.compute_inequalities(Configuration(dual_panda.model), 0.01)
    with pytest.raises(InvalidArgumentError, match="dt must be"):
        constraint.compute_inequalities(Configuration(slider[0]), 0.0)


def box_mesh(half: float) -> coal.BVHModelOBBRSS:
    """A cube of half-side ``half`` (m) as a triangle mesh (a BVH model, not a convex)."""
    mesh = coal.BVHModelOBBRSS()
    corners = [[x, y, z] for x in (-half, half) for y in (-half, half) for z in (-half, half)]
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]  # fmt: skip
    mesh.beginModel(len(faces), len(corners))
    mesh.addVertices(np.array(corners, dtype=float))
    mesh.addTriangles(np.array(faces))
    mesh.endModel()
    return mesh


def test_contact_without_normal_is_unresolved_and_the_next_pair_takes_its_row(slider):
    """A BVH mesh pair in contact (d = 0, no normal) gets no row: the next closest pair gets it;
    a touching sphere pair (|d| ~ 0) gets coal's normal."""
    model, spheres = slider
    geometry_model = spheres.copy()
    for name, parent, x, shape in (("mesh", 1, 0.0, box_mesh(0.05)),
                                   ("block", 0, 0.09, box_mesh(0.05)),
                                   ("touch", 0, -0.13, coal.Sphere(RADIUS))):  # fmt: skip
        placement = pin.SE3(np.eye(3), np.array([x, 0.0, 0.0]))
        geometry_model.addGeometryObject(pin.GeometryObject(name, parent, 0, placement, shape))
    pairs = [("mesh", "block"), ("ball", "wall"), ("ball", "touch")]
    constraint = CollisionAvoidance(model, geometry_model, pairs, max_pairs=2)
    config = Configuration(model, [0.07])  # ball at 0.07: 3 cm off the wall, touching "touch"
    rows, bounds = constraint.compute_inequalities(config, 0.01)
    assert constraint.unresolved_pairs == (("mesh", "block"),)
    kept = constraint.pair_distances(config)
    assert [(p.first, p.second) for p in kept] == [("ball", "touch"), ("ball", "wall")]
    np.testing.assert_allclose([p.distance for p in kept], [0.0, 0.03], atol=1e-9)
    np.testing.assert_allclose(kept[0].normal, [-1.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(rows, [[-1.0], [1.0]], atol=1e-9)
    np.testing.assert_allclose(bounds, 12.5 * (np.array([0.0, 0.03]) - 0.01), atol=1e-8)


@pytest.mark.parametrize("influence", [0.05, 0.2], ids=["di5cm", "di20cm"])
def test_coherence_gives_the_same_rows_along_a_motion(
    dual_panda, setter_model, influence, monkeypatch
):
    """Temporal coherence skips pairs, never rows: along a motion that brings pairs within the
    influence distance and out again, the rows with it equal the rows without it, bit for bit."""
    rng = np.random.default_rng(7)
    options = {"influence_distance": influence, "max_pairs": 20}
    coherent = CollisionAvoidance(dual_panda.model, setter_model, **options)
    every = CollisionAvoidance(dual_panda.model, setter_model, coherence=False, **options)
    assert coherent.coherence and not every.coherence
    measured = {"count": 0}
    measure = CoalDistances.measure

    def counted(self, candidates, count, table):
        measured["count"] += count  # coal's distances, one per candidate
        return measure(self, candidates, count, table)

    monkeypatch.setattr(CoalDistances, "measure", counted)
    config = Configuration(dual_panda.model)
    waypoints = [random_configuration(dual_panda, rng) for _ in range(4)]
    rows_seen = 0
    coal_calls = [0, 0]
    for start, end in itertools.pairwise(waypoints):
        for s in np.linspace(0.0, 1.0, 150):
            config.update(start + s * (end - start))
            before = measured["count"]
            rows, bounds = coherent.compute_inequalities(config, 0.002)
            middle = measured["count"]
            expected_rows, expected_bounds = every.compute_inequalities(config, 0.002)
            coal_calls[0] += middle - before
            coal_calls[1] += measured["count"] - middle
            assert every.pairs_examined == len(every.pairs) >= coherent.pairs_examined
            np.testing.assert_array_equal(rows, expected_rows)
            np.testing.assert_array_equal(bounds, expected_bounds)
            assert coherent.unresolved_pairs == every.unresolved_pairs
            rows_seen += len(rows)
    assert rows_seen > 0  # the motion did bring pairs near
    assert coal_calls[0] < coal_calls[1]  # and coherence measured fewer pairs


def test_coherence_must_be_a_bool(slider):
    model, geometry_model = slider
    with pytest.raises(InvalidArgumentError, match="coherence must be True or False"):
        CollisionAvoidance(model, geometry_model, [("ball", "wall")], coherence="yes")


def _ball_and_wall(slider, **options):
    model, geometry_model = slider
    return CollisionAvoidance(model, geometry_model, pairs=[("ball", "wall")], **options)


def test_the_distances_coherence_depends_on_are_read_only(slider):
    constraint = _ball_and_wall(slider)
    for name in ("influence_distance", "safety_distance", "coherence"):
        with pytest.raises(AttributeError):
            setattr(constraint, name, 0.2)
    assert constraint.influence_distance == 0.05 and constraint.coherence


def test_a_moved_obstacle_is_stale_until_invalidate_then_seen(slider):
    model, _ = slider
    constraint = _ball_and_wall(slider)
    config = Configuration(model, np.array([-0.5]))  # d = WALL + 0.5 - 2 RADIUS = 0.6 m
    assert constraint.compute_inequalities(config, 0.01)[0].shape[0] == 0
    wall = constraint.geometry_model.getGeometryId("wall")
    placement = pin.SE3(np.eye(3), np.array([-0.5 + 2 * RADIUS + 0.03, 0.0, 0.0]))
    constraint.geometry_model.geometryObjects[wall].placement = placement  # d = 0.03 m now
    config.update(config.q)  # q did not move: coherence does not look at the pair again
    assert constraint.compute_inequalities(config, 0.01)[0].shape[0] == 0
    constraint.invalidate()
    rows = constraint.compute_inequalities(config, 0.01)[0]
    assert rows.shape == (1, 1) and constraint.pairs_examined == 1
    assert constraint.pair_distances(config)[0].distance == pytest.approx(0.03, abs=1e-6)


def test_a_shared_constraint_reports_each_configuration_s_own_update(slider):
    model, _ = slider
    constraint = _ball_and_wall(slider)
    near = Configuration(model, np.array([0.07]))  # d = 0.03 m: measured, one row
    far = Configuration(model, np.array([-0.5]))  # d = 0.6 m
    assert constraint.last_update(near).pairs_examined == 0  # nothing yet
    assert constraint.compute_inequalities(near, 0.01)[0].shape[0] == 1
    constraint.compute_inequalities(far, 0.01)  # measured again: near's slack says it may be near
    far.update(np.array([-0.5 + 1e-4]))
    constraint.compute_inequalities(far, 0.01)  # provably still far: nothing examined
    assert constraint.last_update(far).pairs_examined == 0 == constraint.pairs_examined
    assert constraint.last_update(near).pairs_examined == 1  # not overwritten by far's
    assert constraint.last_update(near).unresolved_pairs == ()


def test_a_pickled_constraint_goes_on_as_the_original(slider):
    """Pickled mid-motion (with its configuration, as a checkpoint does), the copy rebuilds
    coal's data and its view of the placements, keeps the tolerance, the coherence slack and
    the reports, and gives the original's rows at every later step."""
    import pickle

    model, _ = slider
    constraint = _ball_and_wall(slider, tolerance=1e-7)
    config = Configuration(model, np.array([0.05]))
    constraint.compute_inequalities(config, 0.01)
    copy, copy_config = pickle.loads(pickle.dumps((constraint, config)))
    assert copy.geometry_data.distanceRequests[0].gjk_tolerance == 1e-7
    assert copy.last_update(copy_config).pairs_examined == 1
    for q in (0.06, 0.08, -0.4, -0.4 + 1e-4, 0.09):  # near, in contact, far, still far, near
        config.update(np.array([q]))
        copy_config.update(np.array([q]))
        rows, bounds = constraint.compute_inequalities(config, 0.01)
        copy_rows, copy_bounds = copy.compute_inequalities(copy_config, 0.01)
        assert np.array_equal(rows, copy_rows) and np.array_equal(bounds, copy_bounds), q
        assert copy.pairs_examined == constraint.pairs_examined, q
