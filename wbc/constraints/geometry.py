"""Geometry helpers for collision constraints: pair lookup and checks, bounding spheres and
boxes, convex collision models. The offline checkers of a logged motion are in :mod:`wbc.checks`.

Distances are signed (m): > 0 apart, < 0 in penetration (coal's EPA gives the depth for convex
shapes and primitives; for BVH meshes coal reports no depth, see
:func:`convex_geometry_model`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidArgumentError, UnknownNameError

#: A pair of geometries, by name or by index in the geometry model.
GeometryPair = tuple[str | int, str | int]


def _geometry_index(geometry_model: pin.GeometryModel, key: str | int, names: list[str]) -> int:
    if isinstance(key, str):
        if key not in names:
            raise UnknownNameError("geometry", key, names)
        return names.index(key)
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
        if not 0 <= int(key) < len(names):
            raise InvalidArgumentError(
                f"geometry index {key} is out of range: the model has {len(names)} geometries "
                f"(valid indices 0..{len(names) - 1})"
            )
        return int(key)
    raise InvalidArgumentError(
        f"a pair names two geometries by name (str) or index (int), got {key!r}"
    )


def resolve_pairs(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    pairs: Sequence[GeometryPair] | None,
) -> list[tuple[int, int]]:
    """Geometry indices ``(first, second)`` (``first < second``) of ``pairs``, checked.

    ``None`` takes the geometry model's registered collision pairs. Raises
    :class:`~wbc.InvalidArgumentError` for an empty list, a geometry paired with itself, a
    repeated pair, two geometries on the same joint (their distance never changes), or a
    geometry whose parent joint is not in ``model``; :class:`~wbc.UnknownNameError` (listing
    the valid names) for an unknown geometry name.
    """
    names = [geometry.name for geometry in geometry_model.geometryObjects]
    if pairs is None:
        pairs = [(pair.first, pair.second) for pair in geometry_model.collisionPairs]
    resolved: list[tuple[int, int]] = []
    for pair in pairs:
        if len(pair) != 2:
            raise InvalidArgumentError(f"a pair has two geometries, got {pair!r}")
        first, second = sorted(_geometry_index(geometry_model, key, names) for key in pair)
        label = f"({names[first]!r}, {names[second]!r})"
        if first == second:
            raise InvalidArgumentError(f"pair {label} pairs a geometry with itself")
        if (first, second) in resolved:
            raise InvalidArgumentError(f"pair {label} is listed twice")
        joints = [geometry_model.geometryObjects[i].parentJoint for i in (first, second)]
        if max(joints) >= model.njoints:
            raise InvalidArgumentError(
                f"pair {label}: parent joint {max(joints)} is not in the model "
                f"({model.njoints} joints): was the geometry model built for this model?"
            )
        if joints[0] == joints[1]:
            raise InvalidArgumentError(
                f"pair {label}: both geometries hang on joint {model.names[joints[0]]!r}, "
                "so their distance never changes; pair geometries on different joints"
            )
        resolved.append((first, second))
    if not resolved:
        raise InvalidArgumentError("pairs must list at least one pair of geometries")
    return resolved


def resolve_margins(
    geometry_model: pin.GeometryModel,
    pairs: Sequence[tuple[int, int]],
    margins: Mapping[GeometryPair, float] | None,
) -> NDArray[np.float64]:
    """Per pair of ``pairs`` (the resolved indices, ``first < second``): its margin (m) from
    ``margins`` (pair by names or indices, either order; pairs not listed: 0). Raises
    :class:`~wbc.InvalidArgumentError` for a margin that is not a finite number >= 0, a key
    that is not one of ``pairs`` or a pair given twice; :class:`~wbc.UnknownNameError` for
    an unknown geometry name."""
    values = np.zeros(len(pairs))
    if margins is None:
        return values
    if not isinstance(margins, Mapping):
        raise InvalidArgumentError(
            f"margins must map pairs (two geometry names or indices) to metres, got "
            f"{type(margins).__name__}"
        )
    names = [geometry.name for geometry in geometry_model.geometryObjects]
    position = {pair: k for k, pair in enumerate(pairs)}
    given: set[int] = set()
    for key, margin in margins.items():
        if not isinstance(key, tuple) or len(key) != 2:
            raise InvalidArgumentError(f"a margin's key is a pair of two geometries, got {key!r}")
        first, second = sorted(_geometry_index(geometry_model, name, names) for name in key)
        label = f"({names[first]!r}, {names[second]!r})"
        if (first, second) not in position:
            raise InvalidArgumentError(
                f"margin for pair {label}, which is not one of the constraint's {len(pairs)} "
                "pairs: add it to pairs (or register it) first"
            )
        k = position[(first, second)]
        if k in given:
            raise InvalidArgumentError(f"pair {label} has two margins (both orders given)")
        given.add(k)
        if isinstance(margin, bool) or not isinstance(margin, (int, float, np.number)):
            raise InvalidArgumentError(
                f"margin of pair {label} must be a number of metres >= 0, got {margin!r}"
            )
        if not (math.isfinite(float(margin)) and float(margin) >= 0.0):
            raise InvalidArgumentError(
                f"margin of pair {label} must be finite and >= 0 (m), got {margin!r}"
            )
        values[k] = float(margin)
    return values


def pair_model(
    geometry_model: pin.GeometryModel, pairs: Sequence[tuple[int, int]]
) -> pin.GeometryModel:
    """A copy of ``geometry_model`` whose collision pairs are exactly ``pairs``, in order."""
    copy = geometry_model.copy()
    copy.removeAllCollisionPairs()
    for first, second in pairs:
        copy.addCollisionPair(pin.CollisionPair(first, second))
    return copy


class BoundingVolumes(NamedTuple):
    """Each geometry's bounding sphere and box in its own frame, both centred at ``centres``
    (n, 3) m: the sphere's radii (n,) m (its swept-sphere radius included), the box's half
    extents (n, 3) m and the swept-sphere radii (n,) m (the shape is the box's content inflated
    by that radius). Unbounded shapes (planes, half-spaces) get an infinite radius and infinite
    half extents: always candidates."""

    centres: NDArray[np.float64]
    radii: NDArray[np.float64]
    half_extents: NDArray[np.float64]
    swept_radii: NDArray[np.float64]


def bounding_volumes(geometry_model: pin.GeometryModel) -> BoundingVolumes:
    """The :class:`BoundingVolumes` of ``geometry_model``'s geometries (coal's local bounding
    box and sphere of each shape)."""
    count = len(geometry_model.geometryObjects)
    centres = np.zeros((count, 3))
    radii = np.full(count, np.inf)
    half_extents = np.full((count, 3), np.inf)
    swept_radii = np.zeros(count)
    for index, geometry in enumerate(geometry_model.geometryObjects):
        shape = geometry.geometry
        if isinstance(shape, (coal.Plane, coal.Halfspace)):
            continue
        shape.computeLocalAABB()
        swept = getattr(shape, "getSweptSphereRadius", None)  # not on coal 3.0's BVH meshes
        swept_radii[index] = 0.0 if swept is None else float(swept())
        radius = float(shape.aabb_radius)
        if np.isfinite(radius) and radius >= 0.0:
            centres[index] = shape.aabb_center
            radii[index] = radius + swept_radii[index]
        low, high = np.array(shape.aabb_local.min_), np.array(shape.aabb_local.max_)
        if np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(high >= low):
            # about the sphere's centre (coal's is the box's own centre: then this is exact)
            half_extents[index] = np.maximum(high - centres[index], centres[index] - low)
    return BoundingVolumes(centres, radii, half_extents, swept_radii)


def bounding_spheres(
    geometry_model: pin.GeometryModel,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Each geometry's bounding sphere in its own frame: centres (n, 3) m and radii (n,) m
    (see :func:`bounding_volumes`)."""
    volumes = bounding_volumes(geometry_model)
    return volumes.centres, volumes.radii


class PairBounds(NamedTuple):
    """The broad phase's arguments after the placements (see
    :func:`~wbc.constraints.proximity.broad_phase`): the geometries' bounding-volume centres
    (n, 3) and box half extents (n, 3), the pairs' geometries (P,) twice, their reaches (P, 3)
    (m)."""

    centres: NDArray[np.float64]
    half_extents: NDArray[np.float64]
    first: NDArray[np.int64]
    second: NDArray[np.int64]
    reach: NDArray[np.float64]


def pair_bounds(
    geometry_model: pin.GeometryModel,
    first: NDArray[np.int64],
    second: NDArray[np.int64],
    influence_distance: float | NDArray[np.float64],
    box_margin: float,
) -> PairBounds:
    """The broad phase's bounds of the pairs ``(first[k], second[k])`` of ``geometry_model``'s
    geometries: reach ``[r_a + r_b + d_i, r_a + s_b + d_i + margin, r_b + s_a + d_i + margin]``
    per pair (``r`` the sphere radii, ``s`` the swept-sphere radii, ``d_i`` the influence
    distance, one for all or one per pair (P,), ``margin`` for the box tests' round-off)."""
    centres, radii, half_extents, swept = bounding_volumes(geometry_model)
    boxed = influence_distance + box_margin
    reach = np.stack(
        [
            radii[first] + radii[second] + influence_distance,
            radii[first] + swept[second] + boxed,
            radii[second] + swept[first] + boxed,
        ],
        axis=1,
    )
    return PairBounds(centres, half_extents, first, second, reach)


def convex_geometry_model(geometry_model: pin.GeometryModel) -> pin.GeometryModel:
    """A copy of ``geometry_model`` with every BVH mesh replaced by its convex hull.

    Coal's mesh-mesh distance is slow (~0.2 ms a pair for the Panda's meshes), gives no normal
    and no penetration depth; GJK/EPA on convex hulls take about a microsecond and give a signed
    distance with a normal (see :func:`convex_hull`). Primitives (boxes, cylinders...) are kept. The copy shares the
    primitive shapes with the original; the visual model is unaffected.
    """
    copy = geometry_model.copy()
    for geometry in copy.geometryObjects:
        shape = geometry.geometry
        if isinstance(shape, coal.BVHModelBase):
            geometry.geometry = convex_hull(np.asarray(shape.vertices()))
    return copy


def convex_hull(points: ArrayLike) -> coal.ConvexBase:
    """The convex hull (qhull) of ``points`` (n, 3), m, as a coal convex shape.

    (Built from the points rather than with ``BVHModel.buildConvexRepresentation``: in coal
    3.0 the latter's GJK results depend on the previous call, by up to 0.1 mm for the Panda.)
    """
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or array.shape[0] < 4:
        raise InvalidArgumentError(f"points must have shape (n >= 4, 3), got {array.shape}")
    vertices = coal.StdVec_Vec3s()
    for point in array:
        vertices.append(point)
    return coal.Convex.convexHull(vertices, False, "")
