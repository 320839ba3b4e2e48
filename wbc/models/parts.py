"""The parts a two-arm model is composed of: each arm (its model, geometry, base placement and
name prefix) and the rigid object the two arms hold.

All placements are :class:`pinocchio.SE3` (m, rad). Every part is checked at construction; an
error names what was wrong and what is valid.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from ..arguments import checked_dataclass
from ..exceptions import InvalidArgumentError


def _identity() -> pin.SE3:
    return pin.SE3.Identity()


def check_placement(placement: object, name: str) -> pin.SE3:
    """``placement`` as a copy, if it is a finite :class:`pinocchio.SE3` with a rotation."""
    if not isinstance(placement, pin.SE3):
        raise InvalidArgumentError(
            f"{name} must be a pinocchio.SE3, got {type(placement).__name__}"
        )
    rotation = placement.rotation
    if not (np.isfinite(placement.homogeneous).all() and np.allclose(
        rotation.T @ rotation, np.eye(3), atol=1e-9) and np.linalg.det(rotation) > 0.0):  # fmt: skip
        raise InvalidArgumentError(
            f"{name} must be finite with a rotation matrix, got\n{placement}"
        )
    return pin.SE3(placement)


@checked_dataclass
@dataclass(frozen=True)
class Arm:
    """One arm to compose.

    Attributes
    ----------
    model:
        The arm's Pinocchio model, with its own (unprefixed) names, fixed base.
    collision_model:
        Its collision geometries (coal shapes or meshes), built for ``model``.
    prefix:
        Put before every joint, frame and geometry name in the composed model (e.g. ``"left_"``);
        non-empty, and the two arms' prefixes differ.
    base:
        Placement of the arm's universe (its base) in the world.
    visual_model:
        Its visual geometries, or None (the composed model then has no visual geometry).
    srdf:
        Path to the arm's SRDF (``.srdf``). Given: the arm's own collision pairs are all pairs of
        its geometries on different joints minus the SRDF's ``disable_collisions`` (read by
        :func:`pinocchio.removeCollisionPairs`). None: the pairs registered in
        ``collision_model`` are kept (e.g. example-robot-data's, already filtered by its SRDF).
    """

    model: pin.Model
    collision_model: pin.GeometryModel
    prefix: str
    base: pin.SE3 = field(default_factory=_identity)
    visual_model: pin.GeometryModel | None = None
    srdf: str | Path | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.model, pin.Model):
            raise InvalidArgumentError(
                f"Arm.model must be a pinocchio.Model, got {type(self.model).__name__}"
            )
        for name in ("collision_model", "visual_model"):
            value = getattr(self, name)
            if not isinstance(value, pin.GeometryModel) and not (
                name == "visual_model" and value is None
            ):
                raise InvalidArgumentError(
                    f"Arm.{name} must be a pinocchio.GeometryModel, got {type(value).__name__}"
                )
            if value is not None:
                joints = [geometry.parentJoint for geometry in value.geometryObjects]
                if joints and max(joints) >= self.model.njoints:
                    raise InvalidArgumentError(
                        f"Arm.{name} has a geometry on joint {max(joints)}, but the model has "
                        f"{self.model.njoints} joints: was it built for this model?"
                    )
        if not isinstance(self.prefix, str) or not self.prefix:
            raise InvalidArgumentError(f"Arm.prefix must be a non-empty str, got {self.prefix!r}")
        object.__setattr__(self, "base", check_placement(self.base, "Arm.base"))
        if self.srdf is not None:
            path = Path(self.srdf)
            if path.suffix != ".srdf" or not path.is_file():
                raise InvalidArgumentError(
                    f"Arm.srdf must be an existing .srdf file (or None), got {str(self.srdf)!r}"
                )

    def frame_names(self) -> list[str]:
        """The arm's frame names, as in the composed model (prefixed), universe excluded."""
        return [self.prefix + frame.name for frame in self.model.frames[1:]]


@checked_dataclass
@dataclass(frozen=True)
class ObjectShape:
    """One collision (and visual) shape of the held object.

    Attributes
    ----------
    name:
        The geometry's name in the composed model.
    shape:
        A coal shape (e.g. ``coal.Box(0.4, 0.3, 0.02)``, sizes in m).
    placement:
        The shape's frame in the object frame.
    rgba:
        Colour in the viewer, each in [0, 1].
    """

    name: str
    shape: coal.CollisionGeometry
    placement: pin.SE3 = field(default_factory=_identity)
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidArgumentError(
                f"ObjectShape.name must be a non-empty str, got {self.name!r}"
            )
        if not isinstance(self.shape, coal.CollisionGeometry):
            raise InvalidArgumentError(
                f"ObjectShape.shape must be a coal shape, got {type(self.shape).__name__}"
            )
        object.__setattr__(
            self, "placement", check_placement(self.placement, "ObjectShape.placement")
        )
        rgba = np.asarray(self.rgba, dtype=float)
        if rgba.shape != (4,) or not np.all((rgba >= 0.0) & (rgba <= 1.0)):
            raise InvalidArgumentError(
                f"ObjectShape.rgba must be 4 values in [0, 1], got {self.rgba}"
            )


@checked_dataclass
@dataclass(frozen=True)
class HeldObject:
    """A rigid object fixed to one arm's frame and held by the other arm's frame.

    Attributes
    ----------
    name:
        Name of the object's frame in the composed model.
    fixed_to:
        The composed (prefixed) name of the frame of one arm the object is rigidly fixed to.
    placement:
        The object frame in ``fixed_to``.
    held_by:
        The composed name of the other arm's frame that holds the object (the closed chain).
    grip:
        Desired placement of ``held_by`` in the object frame: the closed chain's target.
    shapes:
        The object's geometries (none: a frame only).
    """

    name: str
    fixed_to: str
    held_by: str
    placement: pin.SE3 = field(default_factory=_identity)
    grip: pin.SE3 = field(default_factory=_identity)
    shapes: tuple[ObjectShape, ...] = ()

    def __post_init__(self) -> None:
        for name in ("name", "fixed_to", "held_by"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise InvalidArgumentError(
                    f"HeldObject.{name} must be a non-empty str, got {value!r}"
                )
        object.__setattr__(
            self, "placement", check_placement(self.placement, "HeldObject.placement")
        )
        object.__setattr__(self, "grip", check_placement(self.grip, "HeldObject.grip"))
        shapes = tuple(self.shapes)
        if not all(isinstance(shape, ObjectShape) for shape in shapes):
            raise InvalidArgumentError("HeldObject.shapes must be ObjectShape instances")
        names = [shape.name for shape in shapes]
        if len(set(names)) != len(names):
            raise InvalidArgumentError(f"HeldObject.shapes have repeated names: {names}")
        object.__setattr__(self, "shapes", shapes)
