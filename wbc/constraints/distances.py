"""Coal's distances of the candidate pairs, and what an update reports about them.

:class:`CoalDistances` asks coal for the distance of each candidate pair from the placements
compiled code wrote (:func:`~wbc.constraints.front.place_geometries`), as
``pinocchio.computeDistance`` does: one ``coal.ComputeDistance`` per pair, the geometry data's
request and result of that pair. Coal's GJK keeps state from one call to the next (a pair's
witness points may move by up to 2 cm between two calls on the same input when its faces are
parallel), so each pair keeps its own functor for its whole life, as Pinocchio's data does.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray


@dataclass(frozen=True)
class UpdateReport:
    """What one update of :class:`CollisionAvoidance` did for a configuration: how many pairs
    it looked at again (all of them without coherence) and which pairs within the influence
    distance got no row (see :class:`CollisionAvoidance`'s Notes)."""

    pairs_examined: int
    unresolved_pairs: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class PairDistance:
    """One pair within the influence distance: geometry names, signed distance ``distance``
    (m), witness points ``point_first``/``point_second`` (3,) in the world (m), and the unit
    ``normal`` (3,) from the first geometry to the second; ``margin`` (m) is the pair's margin,
    so its row's bound uses ``distance - margin``."""

    first: str
    second: str
    distance: float
    point_first: NDArray[np.float64]
    point_second: NDArray[np.float64]
    normal: NDArray[np.float64]
    margin: float = 0.0


class CoalDistances:
    """Coal's signed distance, witness points and normal of each pair of ``geometry_model``
    (its collision pairs, in order), with ``geometry_data``'s requests and results, for the
    geometries placed by ``placements`` (n, 12), an array compiled code writes in place: one
    ``coal.Transform3s`` per geometry, set from its row when a pair of it is measured."""

    def __init__(
        self,
        geometry_model: pin.GeometryModel,
        geometry_data: pin.GeometryData,
        placements: NDArray[np.float64],
    ) -> None:
        objects = geometry_model.geometryObjects
        self._pairs = [(pair.first, pair.second) for pair in geometry_model.collisionPairs]
        self._functors = [
            coal.ComputeDistance(objects[a].geometry, objects[b].geometry) for a, b in self._pairs
        ]
        self._requests = list(geometry_data.distanceRequests)
        self._results = list(geometry_data.distanceResults)
        #: Per geometry: its rotation (3, 3) and translation (3,) as views of its row.
        self._rows = [(row[:9].reshape(3, 3).T, row[9:]) for row in placements]
        self._transforms = [coal.Transform3s() for _ in self._rows]

    def measure(
        self, candidates: NDArray[np.int64], count: int, table: NDArray[np.float64]
    ) -> None:
        """Row ``r`` of ``table`` (>= count, 10) for pair ``candidates[r]``, ``r < count``:
        its distance (m), witness points on the first and second geometry (m, world) and
        coal's normal, at the placements' current values."""
        rows, transforms = self._rows, self._transforms
        for r, k in enumerate(candidates[:count].tolist()):
            a, b = self._pairs[k]
            first, second = transforms[a], transforms[b]
            first.setTransform(*rows[a])
            second.setTransform(*rows[b])
            result = self._results[k]
            result.clear()
            self._functors[k](first, second, self._requests[k], result)
            row = table[r]
            row[0] = result.min_distance
            row[1:4] = result.getNearestPoint1()
            row[4:7] = result.getNearestPoint2()
            row[7:10] = result.normal
