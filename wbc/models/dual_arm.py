"""Two arms of any make at chosen base placements, holding one rigid object, composed into one
Pinocchio model with its closed-chain task and collision pairs.

See :func:`compose_dual_arm` for the composition and its collision pairs.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_dataclass
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError, UnknownNameError
from ..tasks import RelativePoseTask
from ..validation import as_finite_vector
from .pairs import (
    NamePair,
    PairFilter,
    filtered,
    pairs_between,
    register_pairs,
    registered_pairs,
    srdf_pairs,
)
from .parts import Arm, HeldObject

#: The kinds of collision pairs :func:`compose_dual_arm` can register (module docstring).
PAIR_KINDS = ("self", "between", "object")


@checked_dataclass
@dataclass(frozen=True)
class DualArm:
    """Two arms and their held object as one robot.

    Attributes
    ----------
    model:
        The composed model (nv = the two arms' nv; the object is a frame, no joint).
    collision_model, visual_model:
        The composed geometry models (``visual_model`` None when the arms had none); the
        collision model holds the chosen pairs.
    arms:
        The two arms as given.
    held_object:
        The object as given; its frame is ``held_object.name``.
    pairs:
        The registered collision pairs by kind (geometry names, after the filter).
    """

    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel | None
    arms: tuple[Arm, Arm]
    held_object: HeldObject
    pairs: Mapping[str, tuple[NamePair, ...]]

    @property
    def arm_joints(self) -> tuple[slice, slice]:
        """Velocity coordinates of the first and of the second arm."""
        split = self.arms[0].model.nv
        return slice(0, split), slice(split, split + self.arms[1].model.nv)

    def configuration(self, q_first: ArrayLike, q_second: ArrayLike) -> NDArray[np.float64]:
        """The composed configuration (nq,) from each arm's own (its nq,)."""
        return np.concatenate([
            as_finite_vector(q_first, self.arms[0].model.nq, "q_first"),
            as_finite_vector(q_second, self.arms[1].model.nq, "q_second"),
        ])  # fmt: skip

    def closed_chain_task(
        self, config: Configuration, gain: float = 20.0, name: str = "closed_chain"
    ) -> RelativePoseTask:
        """The closed chain (6 rows, m and rad): ``held_by`` at ``grip`` in the object frame."""
        held = self.held_object
        return RelativePoseTask(config, held.held_by, held.name, target=held.grip, gain=gain,
                                name=name)  # fmt: skip


def _prefixed(arm: Arm) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel | None]:
    """Copies of the arm's models with every joint, frame and geometry name prefixed."""
    model = pin.Model(arm.model)
    for index in range(1, len(model.names)):
        model.names[index] = arm.prefix + model.names[index]
    for index in range(1, len(model.frames)):
        frame = model.frames[index]
        frame.name = arm.prefix + frame.name
        model.frames[index] = frame
    collision = _prefixed_geometry(arm.collision_model, arm.prefix)
    visual = None if arm.visual_model is None else _prefixed_geometry(arm.visual_model, arm.prefix)
    return model, collision, visual


def _prefixed_geometry(geometry_model: pin.GeometryModel, prefix: str) -> pin.GeometryModel:
    copy = geometry_model.copy()
    for geometry in copy.geometryObjects:
        geometry.name = prefix + geometry.name
    return copy


def _own_pairs(arm: Arm) -> list[NamePair]:
    """The arm's own pairs (prefixed names): from its SRDF, or as registered."""
    if arm.srdf is not None:
        pairs = srdf_pairs(arm.model, arm.collision_model, arm.srdf)
    else:
        pairs = registered_pairs(arm.collision_model)
    return [(arm.prefix + a, arm.prefix + b) for a, b in pairs]


def _check_arms(first: Arm, second: Arm) -> None:
    if not (isinstance(first, Arm) and isinstance(second, Arm)):
        raise InvalidArgumentError("first and second must be wbc.models.Arm instances")
    if first.prefix == second.prefix:
        raise InvalidArgumentError(
            f"the two arms need different prefixes, both are {first.prefix!r}"
        )
    if (first.visual_model is None) != (second.visual_model is None):
        raise InvalidArgumentError("give a visual_model for both arms or for neither")
    for kind, names in (
        ("joint", lambda arm: [arm.prefix + n for n in list(arm.model.names)[1:]]),
        ("frame", Arm.frame_names),
        (
            "geometry",
            lambda arm: [arm.prefix + g.name for g in arm.collision_model.geometryObjects],
        ),
    ):
        clash = sorted(set(names(first)) & set(names(second)))
        if clash:
            raise InvalidArgumentError(
                f"after the prefixes, both arms have the {kind} names {clash[:5]}: choose "
                f"prefixes that keep the names apart"
            )


def _frame_owner(arms: tuple[Arm, Arm], frame: str, role: str) -> int:
    """Which arm (0 or 1) has ``frame`` (a composed name)."""
    for index, arm in enumerate(arms):
        if frame in arm.frame_names():
            return index
    raise UnknownNameError(f"frame for HeldObject.{role}", frame,
                           arms[0].frame_names() + arms[1].frame_names())  # fmt: skip


def compose_dual_arm(
    first: Arm,
    second: Arm,
    held_object: HeldObject,
    pair_kinds: Collection[str] = PAIR_KINDS,
    keep: PairFilter | None = None,
    close_at: ArrayLike | None = None,
) -> DualArm:
    """Compose ``first`` and ``second`` holding ``held_object`` into one :class:`DualArm`.

    Parameters
    ----------
    first, second:
        The two arms (their models are copied, not changed).
    held_object:
        Fixed to a frame of one arm (``fixed_to``), held by a frame of the other (``held_by``).
    pair_kinds:
        Which kinds of collision pairs to register, from :data:`PAIR_KINDS`.
    keep:
        Filter ``(first, second) -> bool`` on geometry names; None keeps every pair.
    close_at:
        A composed configuration (nq,), e.g. ``DualArm.configuration(q_first, q_second)`` of
        the start: the grip is taken from the hands' placements there (``held_by`` in the
        object frame at ``close_at``), replacing ``held_object.grip``, so the chain is closed
        at that configuration. None keeps ``held_object.grip``.

    Notes
    -----
    The model is built with :func:`pinocchio.appendModel`: the first arm's joints, frames and
    geometries, then the second's, each name behind its arm's prefix; then the object's frame
    (on ``HeldObject.fixed_to``) and its shapes. Velocity coordinates: the first arm's
    ``0 .. nv1 - 1``, then the second's.

    Collision pairs, by kind (:data:`PAIR_KINDS`), registered in this order:

    * ``"self"``: each arm's own pairs, from its SRDF when :attr:`Arm.srdf` is given (all pairs
      on different joints minus the disabled ones), else those registered in its collision
      model;
    * ``"between"``: every geometry of the first arm with every geometry of the second, except
      the two bases when both are fixed to the world (their distance never changes);
    * ``"object"``: every object shape with every arm geometry, except those on the joint the
      object is fixed to (rigid with it) and on the holding frame's joint (the grip touches
      the object by design).

    ``keep(first, second)`` then filters every pair (e.g. to drop the links near the bases).
    """
    _check_arms(first, second)
    arms = (first, second)
    if not isinstance(held_object, HeldObject):
        raise InvalidArgumentError("held_object must be a wbc.models.HeldObject")
    if isinstance(pair_kinds, str):
        raise InvalidArgumentError(
            f"pair_kinds is a collection of kinds, e.g. ({pair_kinds!r},), from {PAIR_KINDS}"
        )
    unknown = [kind for kind in pair_kinds if kind not in PAIR_KINDS]
    if unknown:
        raise UnknownNameError("pair kind", unknown[0], PAIR_KINDS)
    filtered([], keep)  # checks that keep is a function or None
    owner = _frame_owner(arms, held_object.fixed_to, "fixed_to")
    if _frame_owner(arms, held_object.held_by, "held_by") == owner:
        raise InvalidArgumentError(
            f"HeldObject.held_by {held_object.held_by!r} must be a frame of the other arm than "
            f"fixed_to {held_object.fixed_to!r} (prefix {arms[1 - owner].prefix!r})"
        )

    model = pin.Model()
    collision = pin.GeometryModel()
    visual = None if first.visual_model is None else pin.GeometryModel()
    names: list[list[str]] = []  # each arm's geometry names in the composed model
    for arm in arms:
        arm_model, arm_collision, arm_visual = _prefixed(arm)
        names.append([geometry.name for geometry in arm_collision.geometryObjects])
        # appendModel merges one geometry model at a time: the model from both calls is the same.
        appended, collision = pin.appendModel(
            model, arm_model, collision, arm_collision, 0, arm.base
        )
        if visual is not None and arm_visual is not None:
            appended, visual = pin.appendModel(model, arm_model, visual, arm_visual, 0, arm.base)
        model = appended
    _add_object(model, collision, visual, held_object)

    holding = {model.frames[model.getFrameId(frame)].parentJoint
               for frame in (held_object.fixed_to, held_object.held_by)}  # fmt: skip
    shapes = [shape.name for shape in held_object.shapes]
    candidates = {
        "self": _own_pairs(first) + _own_pairs(second),
        "between": pairs_between(collision, names[0], names[1]),
        "object": [
            (shape, name) for shape in shapes for name in names[0] + names[1]
            if collision.geometryObjects[collision.getGeometryId(name)].parentJoint not in holding
        ],
    }  # fmt: skip
    chosen = {kind: tuple(filtered(candidates[kind], keep)) for kind in PAIR_KINDS
              if kind in pair_kinds}  # fmt: skip
    register_pairs(collision, [pair for kind in PAIR_KINDS for pair in chosen.get(kind, ())])
    if close_at is not None:
        held_object = replace(held_object, grip=grip_at(model, held_object, close_at))
    return DualArm(model, collision, visual, arms, held_object, chosen)


def grip_at(model: pin.Model, held_object: HeldObject, q: ArrayLike) -> pin.SE3:
    """The placement of ``held_object.held_by`` in the object frame at the composed
    configuration ``q`` (nq,): the grip that closes the chain there."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, as_finite_vector(q, model.nq, "close_at"))
    placement = data.oMf[model.getFrameId(held_object.name)]
    return placement.actInv(data.oMf[model.getFrameId(held_object.held_by)])


def _add_object(
    model: pin.Model,
    collision: pin.GeometryModel,
    visual: pin.GeometryModel | None,
    held_object: HeldObject,
) -> None:
    """Add the object's frame and shapes to the composed models (in place)."""
    existing = [frame.name for frame in model.frames]
    if held_object.name in existing:
        raise InvalidArgumentError(f"HeldObject.name {held_object.name!r} is already a frame name")
    taken = {geometry.name for geometry in collision.geometryObjects}
    repeated = [shape.name for shape in held_object.shapes if shape.name in taken]
    if repeated:
        raise InvalidArgumentError(f"object shape names {repeated} are already geometry names")
    parent_id = model.getFrameId(held_object.fixed_to)
    parent = model.frames[parent_id]
    placement = parent.placement * held_object.placement
    frame_id = model.addFrame(pin.Frame(held_object.name, parent.parentJoint, parent_id, placement,
                                        pin.FrameType.OP_FRAME))  # fmt: skip
    for shape in held_object.shapes:
        for geometry_model in (collision,) if visual is None else (collision, visual):
            geometry = pin.GeometryObject(shape.name, parent.parentJoint, frame_id,
                                          placement * shape.placement, shape.shape)  # fmt: skip
            geometry.meshColor = np.array(shape.rgba, dtype=float)
            geometry_model.addGeometryObject(geometry)
