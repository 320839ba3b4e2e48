"""Inequality constraints: rows ``C q_dot <= d`` on the next joint-velocity command.

:class:`InequalityConstraint` is the protocol a level's inequality source follows;
:class:`CollisionAvoidance` is a velocity damper on the distances of geometry pairs (coal
through Pinocchio). The offline checkers of a logged motion's distances are in :mod:`wbc.checks`.
"""

from .collision import CollisionAvoidance, PairDistance
from .constraint import InequalityConstraint, no_inequalities
from .geometry import (
    BoundingVolumes,
    GeometryPair,
    bounding_spheres,
    bounding_volumes,
    convex_geometry_model,
    convex_hull,
    resolve_pairs,
)

__all__ = [
    "BoundingVolumes",
    "CollisionAvoidance",
    "GeometryPair",
    "InequalityConstraint",
    "PairDistance",
    "bounding_spheres",
    "bounding_volumes",
    "convex_geometry_model",
    "convex_hull",
    "no_inequalities",
    "resolve_pairs",
]
