"""Two arms composed into one model: frames against a hand-built appendModel and against each
arm alone, the object frame and shapes, the closed-chain task, the pair kinds, the errors."""

from __future__ import annotations

import coal
import example_robot_data
import numpy as np
import pinocchio as pin
import pytest
from example_robot_data.robots_loader import UR5Loader

from wbc import Configuration, InvalidArgumentError, UnknownNameError
from wbc.models import PAIR_KINDS, Arm, HeldObject, ObjectShape, compose_dual_arm

SRDF = UR5Loader().srdf_path
BASES = (
    pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.7), np.array([0.3, -0.6, 0.2])),
    pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.3, -2.5), np.array([-0.4, 0.5, 0.1])),
)
OBJECT_PLACEMENT = pin.SE3(pin.rpy.rpyToMatrix(0.3, 0.2, 0.1), np.array([0.05, -0.02, 0.2]))
GRIP = pin.SE3(pin.rpy.rpyToMatrix(np.pi, 0.0, 0.4), np.array([0.0, 0.1, 0.3]))


def ur5_arm(prefix: str, base: pin.SE3, srdf: str | None = SRDF) -> Arm:
    robot = example_robot_data.load("ur5")
    return Arm(robot.model, robot.collision_model, prefix, base, robot.visual_model, srdf)


def bar(name: str = "bar") -> HeldObject:
    shape = ObjectShape(
        "bar_box", coal.Box(0.4, 0.05, 0.05), pin.SE3(np.eye(3), np.array([0, 0, 0.1]))
    )
    return HeldObject(name, "l_tool0", "r_tool0", OBJECT_PLACEMENT, GRIP, (shape,))


@pytest.fixture(scope="module")
def arms():
    return ur5_arm("l_", BASES[0]), ur5_arm("r_", BASES[1])


@pytest.fixture(scope="module")
def dual(arms):
    return compose_dual_arm(*arms, bar())


def hand_built(arms):
    """The same composition written out: rename copies, appendModel both, add the frame."""
    model = pin.Model()
    for arm in arms:
        part = pin.Model(arm.model)
        for i in range(1, part.njoints):
            part.names[i] = arm.prefix + part.names[i]
        for i in range(1, len(part.frames)):
            frame = part.frames[i]
            frame.name = arm.prefix + frame.name
            part.frames[i] = frame
        model = pin.appendModel(model, part, 0, arm.base)
    tool = model.frames[model.getFrameId("l_tool0")]
    model.addFrame(
        pin.Frame(
            "bar", tool.parentJoint, tool.placement * OBJECT_PLACEMENT, pin.FrameType.OP_FRAME
        )
    )
    return model


def test_frames_match_a_hand_built_append_model(dual, arms, rng):
    reference = hand_built(arms)
    assert list(dual.model.names) == list(reference.names)
    assert [f.name for f in dual.model.frames] == [f.name for f in reference.frames]
    data, reference_data = dual.model.createData(), reference.createData()
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, dual.model.nq)
        pin.framesForwardKinematics(dual.model, data, q)
        pin.framesForwardKinematics(reference, reference_data, q)
        for ours, theirs in zip(data.oMf, reference_data.oMf, strict=True):
            np.testing.assert_allclose(ours.homogeneous, theirs.homogeneous, atol=1e-12)


def test_each_arm_moves_as_alone_behind_its_base(dual, arms, rng):
    data = dual.model.createData()
    q_arms = [rng.uniform(-np.pi, np.pi, arm.model.nq) for arm in arms]
    pin.framesForwardKinematics(dual.model, data, dual.configuration(*q_arms))
    for arm, q in zip(arms, q_arms, strict=True):
        alone = arm.model.createData()
        pin.framesForwardKinematics(arm.model, alone, q)
        for index, frame in enumerate(arm.model.frames[1:], start=1):
            placed = data.oMf[dual.model.getFrameId(arm.prefix + frame.name)]
            np.testing.assert_allclose(
                placed.homogeneous, (arm.base * alone.oMf[index]).homogeneous, atol=1e-12
            )
    tool = data.oMf[dual.model.getFrameId("l_tool0")]
    np.testing.assert_allclose(
        data.oMf[dual.model.getFrameId("bar")].homogeneous,
        (tool * OBJECT_PLACEMENT).homogeneous,
        atol=1e-12,
    )
    assert dual.arm_joints == (slice(0, 6), slice(6, 12))


def test_object_shape_rides_on_the_object_frame(dual, rng):
    q = rng.uniform(-np.pi, np.pi, dual.model.nq)
    data, geometry_data = dual.model.createData(), dual.collision_model.createData()
    pin.framesForwardKinematics(dual.model, data, q)
    pin.updateGeometryPlacements(dual.model, data, dual.collision_model, geometry_data)
    box = dual.collision_model.getGeometryId("bar_box")
    expected = data.oMf[dual.model.getFrameId("bar")] * pin.SE3(np.eye(3), np.array([0, 0, 0.1]))
    np.testing.assert_allclose(geometry_data.oMg[box].homogeneous, expected.homogeneous, atol=1e-12)
    assert dual.visual_model is not None and dual.visual_model.existGeometryName("bar_box")


def test_closed_chain_task_holds_the_grip(dual, rng):
    config = Configuration(dual.model, rng.uniform(-np.pi, np.pi, dual.model.nq))
    task = dual.closed_chain_task(config, gain=5.0)
    assert (task.frame, task.reference_frame, task.gain, task.name) == (
        "r_tool0",
        "bar",
        5.0,
        "closed_chain",
    )
    bar_placement = config.data.oMf[dual.model.getFrameId("bar")]
    held = config.data.oMf[dual.model.getFrameId("r_tool0")]
    measured = bar_placement.actInv(held)
    np.testing.assert_allclose(
        task.compute_error(config)[:3], GRIP.translation - measured.translation, atol=1e-12
    )


def test_close_at_takes_the_grip_from_the_hands(arms, rng):
    q = rng.uniform(-np.pi, np.pi, 12)
    closed = compose_dual_arm(*arms, bar(), close_at=q)
    # the independent reference: the hand-built model's placements at q
    model = hand_built(arms)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    expected = data.oMf[model.getFrameId("bar")].actInv(data.oMf[model.getFrameId("r_tool0")])
    np.testing.assert_allclose(closed.held_object.grip.homogeneous, expected.homogeneous,
                               atol=1e-12)  # fmt: skip
    config = Configuration(closed.model, q)
    assert np.abs(closed.closed_chain_task(config).compute_error(config)).max() < 1e-12
    config.update(q + 0.1)  # elsewhere the chain is open
    assert np.abs(closed.closed_chain_task(config).compute_error(config)).max() > 1e-3
    assert closed.held_object.shapes == bar().shapes  # only the grip is replaced


def names(pairs):
    return {frozenset(pair) for pair in pairs}


def test_pair_kinds(dual, arms):
    geometry = dual.collision_model
    joint = {g.name: g.parentJoint for g in geometry.geometryObjects}
    left = [n for n in joint if n.startswith("l_")]
    right = [n for n in joint if n.startswith("r_")]
    assert len(dual.pairs["self"]) == 2 * 17  # the UR5 SRDF keeps 17 of its 27 pairs
    assert all({a[:2], b[:2]} in ({"l_"}, {"r_"}) for a, b in dual.pairs["self"])
    assert names(dual.pairs["between"]) == {
        frozenset((a, b)) for a in left for b in right if (joint[a], joint[b]) != (0, 0)
    }
    assert len(dual.pairs["between"]) == 8 * 8 - 1  # the two bases, fixed to the world, left out
    held = {dual.model.frames[dual.model.getFrameId(f)].parentJoint for f in ("l_tool0", "r_tool0")}
    others = {n for n in left + right if joint[n] not in held}
    assert names(dual.pairs["object"]) == {frozenset(("bar_box", n)) for n in others}
    assert (
        "r_wrist_3_link_0" not in others
        and "l_ee_link_0" not in others
        and "l_wrist_2_link_0" in others
    )
    registered = [
        (geometry.geometryObjects[p.first].name, geometry.geometryObjects[p.second].name)
        for p in geometry.collisionPairs
    ]
    assert registered == [pair for kind in PAIR_KINDS for pair in dual.pairs[kind]]


def test_pair_kinds_and_filter_are_chosen(arms):
    dual = compose_dual_arm(
        *arms, bar(), pair_kinds=("between",), keep=lambda a, b: "base" not in a + b
    )
    assert set(dual.pairs) == {"between"}
    assert dual.pairs["between"] and not any("base" in a + b for a, b in dual.pairs["between"])
    assert len(dual.collision_model.collisionPairs) == len(dual.pairs["between"])


def test_without_srdf_the_registered_pairs_are_kept(arms):
    robot = example_robot_data.load("ur5")
    plain = [
        Arm(robot.model, robot.collision_model, p, b)
        for p, b in (("l_", BASES[0]), ("r_", BASES[1]))
    ]
    dual = compose_dual_arm(*plain, bar(), pair_kinds=("self",))
    objects = robot.collision_model.geometryObjects
    own = {
        frozenset((objects[p.first].name, objects[p.second].name))
        for p in robot.collision_model.collisionPairs
    }
    assert names(dual.pairs["self"]) == {
        frozenset(p + n for n in pair) for p in ("l_", "r_") for pair in own
    }
    assert dual.visual_model is None


def test_a_prefix_may_begin_the_other(arms):
    nested = (ur5_arm("arm_", BASES[0]), ur5_arm("arm_b_", BASES[1]))
    held = HeldObject(
        "bar", "arm_tool0", "arm_b_tool0", shapes=(ObjectShape("box", coal.Sphere(0.1)),)
    )
    dual = compose_dual_arm(*nested, held)
    assert len(dual.pairs["between"]) == 8 * 8 - 1
    assert all(a.startswith("arm_b_") != b.startswith("arm_b_") for a, b in dual.pairs["between"])


def test_inputs_are_not_changed(arms, dual):
    assert arms[0].model.names[1] == "shoulder_pan_joint"
    assert arms[0].collision_model.geometryObjects[0].name == "base_link_0"


@pytest.mark.parametrize(
    ("change", "error", "message"),
    [
        (lambda a, b, h: (a, Arm(b.model, b.collision_model, "l_"), h, {}), InvalidArgumentError, "different prefixes"),
        (lambda a, b, h: (a, Arm(b.model, b.collision_model, "r_"), h, {}), InvalidArgumentError, "visual_model for both"),
        (lambda a, b, h: (a, b, HeldObject("bar", "l_tool9", "r_tool0"), {}), UnknownNameError, "l_tool0"),
        (lambda a, b, h: (a, b, HeldObject("bar", "l_tool0", "l_wrist_1_link"), {}), InvalidArgumentError, "other arm"),
        (lambda a, b, h: (a, b, HeldObject("l_tool0", "l_tool0", "r_tool0"), {}), InvalidArgumentError, "already a frame"),
        (lambda a, b, h: (a, b, HeldObject("bar", "l_tool0", "r_tool0", shapes=(ObjectShape("l_base_link_0", coal.Sphere(0.1)),)), {}), InvalidArgumentError, "already geometry"),
        (lambda a, b, h: (a, b, h, {"pair_kinds": ("self", "world")}), UnknownNameError, "between"),
        (lambda a, b, h: (a, b, h, {"pair_kinds": "self"}), InvalidArgumentError, r"e.g. \('self',\)"),
        (lambda a, b, h: (a, b, h, {"pair_kinds": (), "keep": "base"}), InvalidArgumentError, "keep must be a function"),
        (lambda a, b, h: (a, "arm", h, {}), InvalidArgumentError, "Arm instances"),
        (lambda a, b, h: (a, b, h, {"close_at": np.zeros(6)}), InvalidArgumentError, "close_at"),
    ],
    ids=["same-prefix", "one-visual", "unknown-frame", "same-arm", "frame-name", "shape-name", "pair-kind", "pair-kinds-str", "keep", "not-an-arm", "close-at-shape"],
)  # fmt: skip
def test_bad_compositions_say_what_is_valid(arms, change, error, message):
    first, second, held, options = change(*arms, bar())
    with pytest.raises(error, match=message):
        compose_dual_arm(first, second, held, **options)
