"""The dual Panda's collision model for the setter: convex links, the paddle, the table, the
pairs to watch, and world obstacles.

Geometry names: ``{left,right}_panda_link{0..7}_0``, ``..._hand_0`` and the finger boxes
``..._{left,right}finger_{0..3}`` (example-robot-data's collision meshes, replaced here by their
convex hulls), ``paddle_disk`` (the 1 cm thick disk at the paddle frame, as a 32-gon prism), ``table`` (a box),
and any ``obstacle*`` added by :func:`add_obstacle`.
"""

from __future__ import annotations

import re

import coal
import numpy as np
import pinocchio as pin

from wbc import InvalidArgumentError
from wbc.constraints import CollisionAvoidance, convex_geometry_model, convex_hull
from wbc.models import register_pairs

from .dual_panda import DualPanda
from .panda_limits import FRANKA_TABLES

PADDLE = "paddle_disk"
TABLE = "table"
OBSTACLE_PREFIX = "obstacle"
ARMS = ("left_", "right_")
#: Link numbers of the pair sets; the hand is 8, every finger box 9.
HAND, FINGER = 8, 9
PRISM_SIDES = 32
#: The FR3's self-collision margin (m): how close two links of one arm may come before its
#: controller stops the motion with ``self_collision_avoidance_violation``. Franka publishes
#: no figure (Control checks coarse collision volumes inflated around each link: libfranka's
#: ``Errors``, franka_description's coarse meshes). This is the FCI emulator's:
#: ``franka_sim.mujoco_franka_sim.SELF_COLLISION_MARGIN`` (franka-sim 1.1.7, on the FR3's
#: ``linkN_collision`` hulls), and a run against it stopped with link1/link5 at 48.7 mm.
FR3_SELF_COLLISION_MARGIN = 0.05
#: The pairs that margin applies to: links 0-7 of one arm at least this many links apart in
#: the chain (``franka_sim.mujoco_franka_sim.SELF_COLLISION_MIN_LINK_SEPARATION``); the hand
#: and fingers are not checked (``SELF_COLLISION_LINKS``).
FR3_SELF_COLLISION_SEPARATION = 3
#: How much farther apart (m) our links (example-robot-data's Panda hulls) can be than the
#: FR3's (franky-sim's ``fr3.urdf`` / ``fr3.xml`` collision hulls) at the same joint angles,
#: on the pairs above: 9.0 mm at most, 4.6 mm at the 99th percentile (the FR3's pair 0-150 mm
#: apart, 3000 uniform configurations within both arms' limits: ``bench/fr3_self_collision.py``).
FR3_GEOMETRY_ALLOWANCE = 0.01
_LINK = re.compile(r"^(left_|right_)panda_(link(\d)|hand|leftfinger|rightfinger)_\d+$")


def link_number(name: str) -> tuple[str, int] | None:
    """``(arm prefix, link number)`` of an arm geometry (hand 8, fingers 9), else None."""
    match = _LINK.match(name)
    if match is None:
        return None
    if match.group(3) is not None:
        return match.group(1), int(match.group(3))
    return match.group(1), HAND if match.group(2) == "hand" else FINGER


def setter_pairs(geometry_model: pin.GeometryModel) -> list[tuple[str, str]]:
    """The pairs watched while setting the ball, by geometry name:

    * each arm's geometries vs the other arm's (but not the two fixed bases);
    * the table vs each arm's link 3 down to the fingers;
    * the paddle vs both arms' links 1-6, and vs the table (the hands and fingers hold the
      paddle by design, and link 7 carries it: those pairs are left out);
    * each arm's links 1-3 vs its links 5-7;
    * every ``obstacle*`` vs all moving geometries of both arms (link 1 to the fingers) and
      the paddle (obstacles are fixed in the world, like the table and the bases).
    """
    names = [geometry.name for geometry in geometry_model.geometryObjects]
    links = {name: number for name in names if (number := link_number(name)) is not None}

    def arm(prefix: str, low: int = 0, high: int = FINGER) -> list[str]:
        return [n for n, (p, k) in links.items() if p == prefix and low <= k <= high]

    pairs = [(a, b) for a in arm("left_") for b in arm("right_") if links[a][1] or links[b][1]]
    for prefix in ARMS:
        if TABLE in names:
            pairs += [(TABLE, name) for name in arm(prefix, 3)]
        if PADDLE in names:
            pairs += [(PADDLE, name) for name in arm(prefix, 1, 6)]
        pairs += [(a, b) for a in arm(prefix, 1, 3) for b in arm(prefix, 5, 7)]
    if PADDLE in names and TABLE in names:
        pairs.append((PADDLE, TABLE))
    for obstacle in (name for name in names if name.startswith(OBSTACLE_PREFIX)):
        pairs += [(obstacle, name) for name in [*arm("left_", 1), *arm("right_", 1)]]
        if PADDLE in names:
            pairs.append((obstacle, PADDLE))
    return pairs


def fr3_self_pairs(geometry_model: pin.GeometryModel) -> list[tuple[str, str]]:
    """The pairs of each arm's own links (0-7, by geometry name) that an FR3's self-collision
    avoidance keeps :data:`FR3_SELF_COLLISION_MARGIN` apart: those at least
    :data:`FR3_SELF_COLLISION_SEPARATION` links apart (15 per arm)."""
    names = [geometry.name for geometry in geometry_model.geometryObjects]
    links = {name: number for name in names if (number := link_number(name)) is not None}
    return [
        (a, b)
        for a, (arm_a, k_a) in links.items()
        for b, (arm_b, k_b) in links.items()
        if arm_a == arm_b and k_b <= 7 and k_b - k_a >= FR3_SELF_COLLISION_SEPARATION
    ]


def prism(radius: float, thickness: float, sides: int = PRISM_SIDES) -> coal.ConvexBase:
    """A regular ``sides``-gon prism around the z axis enclosing the cylinder of ``radius`` and
    ``thickness`` (m): its polygon circumscribes the circle (at most 0.5 % larger)."""
    angles = np.arange(sides) * 2.0 * np.pi / sides
    corner = radius / np.cos(np.pi / sides)
    ring = np.column_stack([corner * np.cos(angles), corner * np.sin(angles)])
    points = [np.append(xy, z) for z in (-thickness / 2, thickness / 2) for xy in ring]
    return convex_hull(np.array(points))


def setter_collision_model(robot: DualPanda) -> pin.GeometryModel:
    """A convex copy of ``robot.collision_model`` with :func:`setter_pairs` registered (the
    SRDF's 376 pairs are removed). The paddle cylinder becomes a :func:`prism`: coal's
    cylinder-box EPA can fail in penetration (it returns -DBL_MAX)."""
    geometry_model = convex_geometry_model(robot.collision_model)
    paddle = geometry_model.geometryObjects[geometry_model.getGeometryId(PADDLE)]
    cylinder = paddle.geometry
    paddle.geometry = prism(cylinder.radius, 2.0 * cylinder.halfLength)
    register_pairs(geometry_model, setter_pairs(geometry_model))
    return geometry_model


def add_obstacle(
    collision_model: pin.GeometryModel,
    visual_model: pin.GeometryModel,
    name: str,
    shape: coal.ShapeBase,
    placement: pin.SE3,
    rgba: tuple[float, float, float, float] = (0.4, 0.4, 0.45, 1.0),
) -> None:
    """Add a fixed world obstacle (``placement``: shape frame in the world) to both models and
    re-register :func:`setter_pairs` in ``collision_model`` (the obstacle vs both arms and the
    paddle). ``name`` must start with ``"obstacle"`` and be new in both models. Add obstacles
    before building the :class:`~wbc.constraints.CollisionAvoidance` and the viewer.
    """
    if not name.startswith(OBSTACLE_PREFIX):
        raise InvalidArgumentError(f"obstacle names start with {OBSTACLE_PREFIX!r}, got {name!r}")
    for model in (collision_model, visual_model):
        if model.existGeometryName(name):
            raise InvalidArgumentError(f"a geometry called {name!r} exists already")
    if not isinstance(shape, coal.ShapeBase):
        raise InvalidArgumentError(f"shape must be a coal shape, got {type(shape).__name__}")
    for model in (collision_model, visual_model):
        geometry = pin.GeometryObject(name, 0, 0, pin.SE3(placement), shape)
        geometry.meshColor = np.array(rgba)
        model.addGeometryObject(geometry)
    register_pairs(collision_model, setter_pairs(collision_model))


def setter_collision_avoidance(
    robot: DualPanda,
    collision_model: pin.GeometryModel | None = None,
    robot_model: str = "panda",
    **options: float,
) -> CollisionAvoidance:
    """:class:`~wbc.constraints.CollisionAvoidance` over the registered pairs of
    ``collision_model`` (default :func:`setter_collision_model`); ``options`` go to it.

    ``robot_model`` ``"fr3"`` adds the arms' :func:`fr3_self_pairs` not registered and gives
    them the margin :data:`FR3_SELF_COLLISION_MARGIN` + :data:`FR3_GEOMETRY_ALLOWANCE`, so that
    the dampers stop short of the FR3's own self-collision reflex; ``"panda"`` (default): the
    registered pairs, no margins."""
    if robot_model not in FRANKA_TABLES:
        raise InvalidArgumentError(
            f"unknown robot model {robot_model!r}; valid models are: {', '.join(FRANKA_TABLES)}"
        )
    geometry_model = setter_collision_model(robot) if collision_model is None else collision_model
    if robot_model != "fr3":
        return CollisionAvoidance(robot.model, geometry_model, None, **options)  # type: ignore[arg-type]
    names = [geometry.name for geometry in geometry_model.geometryObjects]
    pairs = [(names[p.first], names[p.second]) for p in geometry_model.collisionPairs]
    registered = {frozenset(pair) for pair in pairs}
    own = fr3_self_pairs(geometry_model)
    pairs += [pair for pair in own if frozenset(pair) not in registered]
    margin = FR3_SELF_COLLISION_MARGIN + FR3_GEOMETRY_ALLOWANCE
    return CollisionAvoidance(
        robot.model, geometry_model, pairs, margins=dict.fromkeys(own, margin), **options,  # type: ignore[arg-type]
    )  # fmt: skip
