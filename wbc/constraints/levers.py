"""How far a geometry can move when one joint moves: the lever bounds of temporal coherence.

For a chain of 1-DoF revolute and prismatic joints, a point ``p`` fixed to joint ``i`` moves with
``dp/dq_j = a_j x (p - o_j)`` for a revolute supporting joint ``j`` (axis ``a_j`` through its
origin ``o_j``) and ``dp/dq_j = a_j`` for a prismatic one. ``|p - o_j|`` is at most the sum of the
translations of the joint placements from ``j`` down to ``i``, each prismatic joint's largest
travel, and the point's offset in its joint's frame, whatever the configuration. So along the
straight line between two configurations ``q0`` and ``q1`` every point of a geometry moves by at
most ``sum_j lever_j |q1_j - q0_j|`` (m), and a pair's distance changes by at most the sum of its
two geometries' movements: :func:`~wbc.constraints.proximity.moved_pairs` reads these bounds.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .geometry import bounding_volumes

#: Joint types whose lever bounds are known: 1-DoF revolute (rad) and prismatic (m) joints,
#: with ``nq = nv = 1``.
REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def has_lever_bounds(model: pin.Model) -> bool:
    """Whether every joint of ``model`` is a 1-DoF revolute or prismatic joint (then
    ``nq == nv`` and :func:`pair_levers` applies)."""
    return all(model.joints[j].shortname() in REVOLUTE + PRISMATIC for j in range(1, model.njoints))


def _travel(model: pin.Model, joint: int) -> float:
    """The largest distance (m) a prismatic joint's child frame can be from its origin."""
    index = model.joints[joint].idx_q
    lower, upper = model.lowerPositionLimit[index], model.upperPositionLimit[index]
    return float(max(abs(lower), abs(upper)))  # inf when unbounded


def geometry_levers(model: pin.Model, geometry_model: pin.GeometryModel) -> NDArray[np.float64]:
    """``(n, nq)``: for geometry ``g`` and joint coordinate ``j``, how far (m) any point of
    ``g``'s bounding sphere moves per unit of ``q_j`` (rad or m), at most; 0 for the joints that
    do not support ``g`` (and for geometries fixed to the world). Requires
    :func:`has_lever_bounds`."""
    centres, radii, _, _ = bounding_volumes(geometry_model)
    levers = np.zeros((len(geometry_model.geometryObjects), model.nq))
    for g, geometry in enumerate(geometry_model.geometryObjects):
        offset = geometry.placement.act(centres[g])
        reach = float(np.linalg.norm(offset)) + float(radii[g])  # from the parent joint's origin
        joint = geometry.parentJoint
        while joint > 0:  # up the chain: joint's lever is the reach from its own origin
            index = model.joints[joint].idx_q
            if model.joints[joint].shortname() in PRISMATIC:
                levers[g, index] = 1.0
                reach += _travel(model, joint)
            else:
                levers[g, index] = reach
            reach += float(np.linalg.norm(model.jointPlacements[joint].translation))
            joint = model.parents[joint]
    return levers


def pair_levers(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    first: NDArray[np.int64],
    second: NDArray[np.int64],
) -> NDArray[np.float64]:
    """``(P, nq)``: how fast (m per rad or m of each joint coordinate) the distance of each pair
    ``(first[k], second[k])`` can change, at most: the sum of its two geometries' levers."""
    levers = geometry_levers(model, geometry_model)
    return levers[first] + levers[second]
