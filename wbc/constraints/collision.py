"""Collision avoidance as inequality rows: a velocity damper on the distance of geometry pairs.

For each pair ``(a, b)`` of a Pinocchio ``GeometryModel`` closer than the influence distance
``d_i``, the distance ``d`` (m, signed) may shrink no faster than

    d_dot >= -xi (d - d_s) / (d_i - d_s)                (Faverjon & Tournassoud 1987;
                                                         Kanehiro et al. 2008)

with ``d_s`` the safety distance. With the witness points ``p_a``, ``p_b`` and the unit normal
``n`` from a to b (``p_b - p_a = d n``), ``d_dot = n^T (J_b(p_b) - J_a(p_a)) q_dot``, where
``J(p)`` (3, nv) is the translational Jacobian of the point ``p`` fixed to the geometry's parent
joint (world axes: the joint's ``LOCAL_WORLD_ALIGNED`` frame Jacobian shifted to ``p``). Each
pair gives the row

    -n^T (J_b - J_a) q_dot <= rate (d - d_s),   rate = min(xi / (d_i - d_s), 1 / dt)  (1/s).

``xi`` (m/s) is the largest approach speed allowed at ``d = d_i``; it falls linearly to 0 at
``d = d_s``, so ``d`` converges to ``d_s`` no faster than ``exp(-rate t)``. The cap ``1 / dt``
keeps one explicit-Euler step from crossing ``d_s`` (first order) for any ``dt``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..configuration import Configuration
from ..exceptions import InvalidArgumentError, ModelMismatchError
from ..validation import as_positive
from .geometry import GeometryPair, bounding_spheres, pair_model, resolve_pairs

#: Below this |d| (m) the normal comes from coal rather than from the witness points.
NORMAL_FROM_POINTS = 1e-9
#: Coal reports a failed penetration depth (EPA) as about -DBL_MAX: deeper than this (m).
FAILED_DEPTH = 1e3


@dataclass(frozen=True)
class PairDistance:
    """One pair within the influence distance: geometry names, signed distance ``distance``
    (m), witness points ``point_first``/``point_second`` (3,) in the world (m), and the unit
    ``normal`` (3,) from the first geometry to the second."""

    first: str
    second: str
    distance: float
    point_first: NDArray[np.float64]
    point_second: NDArray[np.float64]
    normal: NDArray[np.float64]


class CollisionAvoidance:
    """Velocity-damper rows keeping geometry pairs at least ``safety_distance`` apart.

        Parameters
        ----------
        model:
            The robot's Pinocchio model (the :class:`~wbc.Configuration`'s).
        geometry_model:
            Its collision geometries. Convex shapes and primitives are best (fast, smooth, signed
            distance): see :func:`convex_geometry_model`. The constraint keeps its own copy.
        pairs:
            Pairs of geometries (names or indices); None: ``geometry_model``'s collision pairs.
            Self, robot-robot and environment pairs alike; not two geometries on the same joint.
        safety_distance:
            ``d_s`` (m), > 0: the distance the damper converges to.
        influence_distance:
            ``d_i`` (m), > ``d_s``: pairs farther apart contribute no row.
        xi:
            Approach speed (m/s), > 0, allowed at ``d = d_i``; 0.5 m/s by default (rate
            ``xi / (d_i - d_s)`` = 12.5 1/s with the default distances).
        max_pairs:
            At most this many rows: the closest pairs within ``d_i`` (ties: pair order).
        tolerance:
            Coal's GJK/EPA tolerance (m) for each distance.

        Notes
        -----
        Penetration (``d < 0``, or ``d < d_s``): the bound ``rate (d - d_s)`` is negative, so the row
        asks the pair to separate at ``rate (d_s - d)`` m/s or more, along coal's normal (for convex
        shapes and primitives EPA gives the depth and a normal from a to b). A BVH mesh in contact
        gives ``d = 0`` without a normal, and coal's EPA may fail for some primitive pairs deep in
    penetration (``d`` about -DBL_MAX, e.g. cylinder-box): such pairs contribute no row and are
    listed in :attr:`unresolved_pairs` until the next update. The rows of the penetrating
        pairs may conflict with other rows: how a level resolves that is the solver's business.

        Cost per call: the geometry placements and a bounding-sphere broad phase (all pairs, one
        NumPy pass) run once per ``config.revision``; coal runs only for the pairs whose spheres
        are within ``d_i``, and Jacobians only for the kept pairs.
    """

    def __init__(
        self,
        model: pin.Model,
        geometry_model: pin.GeometryModel,
        pairs: Sequence[GeometryPair] | None = None,
        safety_distance: float = 0.01,
        influence_distance: float = 0.05,
        xi: float = 0.5,
        max_pairs: int = 10,
        tolerance: float = 1e-6,
        name: str = "collision",
    ) -> None:
        if not isinstance(model, pin.Model):
            raise InvalidArgumentError(f"model must be a pinocchio.Model, got {type(model)}")
        if not isinstance(geometry_model, pin.GeometryModel):
            raise InvalidArgumentError(
                f"geometry_model must be a pinocchio.GeometryModel, got {type(geometry_model)}"
            )
        self.safety_distance = as_positive(safety_distance, "safety_distance")
        self.influence_distance = as_positive(influence_distance, "influence_distance")
        if self.influence_distance <= self.safety_distance:
            raise InvalidArgumentError(
                f"influence_distance ({influence_distance} m) must exceed safety_distance "
                f"({safety_distance} m)"
            )
        self.xi = as_positive(xi, "xi")
        if isinstance(max_pairs, bool) or not isinstance(max_pairs, (int, np.integer)):
            raise InvalidArgumentError(f"max_pairs must be an integer >= 1, got {max_pairs!r}")
        if max_pairs < 1:
            raise InvalidArgumentError(f"max_pairs must be an integer >= 1, got {max_pairs}")
        tolerance = as_positive(tolerance, "tolerance")
        self.name = name
        self.model = model
        indices = resolve_pairs(model, geometry_model, pairs)
        self.geometry_model = pair_model(geometry_model, indices)
        self.geometry_data = pin.GeometryData(self.geometry_model)
        for request in self.geometry_data.distanceRequests:
            request.gjk_tolerance = tolerance
            request.epa_tolerance = tolerance
        names = [geometry.name for geometry in geometry_model.geometryObjects]
        self.pairs: tuple[tuple[str, str], ...] = tuple((names[a], names[b]) for a, b in indices)
        self.max_rows = min(int(max_pairs), len(indices))
        self._first = np.array([a for a, _ in indices])
        self._second = np.array([b for _, b in indices])
        parents = [geometry.parentJoint for geometry in geometry_model.geometryObjects]
        self._joints = [(parents[a], parents[b]) for a, b in indices]
        self._centres, radii = bounding_spheres(geometry_model)
        self._reach = radii[self._first] + radii[self._second] + self.influence_distance
        self._cached: tuple[Configuration, int] | None = None
        self._rows = np.zeros((0, model.nv))
        self._distances = np.zeros(0)
        self._active: list[PairDistance] = []
        #: Pairs within ``d_i`` at the last update that got no row (see Notes).
        self.unresolved_pairs: tuple[tuple[str, str], ...] = ()

    def compute_inequalities(
        self, config: Configuration, dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(C, d)``, shapes ``(k, nv)`` (m/s per joint velocity unit) and ``(k,)`` (m/s), one
        row per kept pair, closest first; ``k <= max_rows``. ``C`` is read-only."""
        step = as_positive(dt, "dt")
        self._update(config)
        rate = min(self.xi / (self.influence_distance - self.safety_distance), 1.0 / step)
        return self._rows, rate * (self._distances - self.safety_distance)

    def pair_distances(self, config: Configuration) -> list[PairDistance]:
        """The kept pairs at ``config`` (closest first): names, distances, points, normals."""
        self._update(config)
        return list(self._active)

    def _update(self, config: Configuration) -> None:
        if config.model is not self.model:
            raise ModelMismatchError(
                f"{self.name} was built for another model than the configuration's"
            )
        if self._cached is not None and self._cached == (config, config.revision):
            return
        data = config.data
        pin.updateGeometryPlacements(self.model, data, self.geometry_model, self.geometry_data)
        placements = np.array(self.geometry_data.oMg.tolist())
        world = np.einsum("nij,nj->ni", placements[:, :3, :3], self._centres)
        world += placements[:, :3, 3]
        gaps = np.linalg.norm(world[self._first] - world[self._second], axis=1)
        found: list[tuple[float, int, pin.DistanceResult]] = []
        unresolved: list[tuple[str, str]] = []
        for k in np.flatnonzero(gaps < self._reach).tolist():
            result = pin.computeDistance(self.geometry_model, self.geometry_data, k)
            gap = float(result.min_distance)
            if not gap > -FAILED_DEPTH:  # also NaN
                unresolved.append(self.pairs[k])
            elif gap < self.influence_distance:
                found.append((gap, k, result))
        found.sort(key=lambda item: (item[0], item[1]))
        rows: list[NDArray[np.float64]] = []
        active: list[PairDistance] = []
        for distance, k, result in found:
            if len(rows) == self.max_rows:
                break
            point_a = np.array(result.getNearestPoint1())
            point_b = np.array(result.getNearestPoint2())
            if not np.isfinite(point_a).all() or not np.isfinite(point_b).all():
                unresolved.append(self.pairs[k])
                continue
            if abs(distance) > NORMAL_FROM_POINTS:
                normal = (point_b - point_a) / distance
            else:
                normal = np.array(result.normal)
            norm = float(np.linalg.norm(normal))
            if not np.isfinite(norm) or abs(norm - 1.0) > 1e-3:
                unresolved.append(self.pairs[k])  # no normal (a BVH mesh in contact)
                continue
            normal /= norm
            joint_a, joint_b = self._joints[k]
            rate_row = self._normal_rate(data, joint_b, point_b, normal)
            rate_row -= self._normal_rate(data, joint_a, point_a, normal)
            rows.append(-rate_row)
            names = self.pairs[k]
            active.append(PairDistance(names[0], names[1], distance, point_a, point_b, normal))
        self._rows = np.array(rows) if rows else np.zeros((0, self.model.nv))
        self._rows.setflags(write=False)
        self._distances = np.array([pair.distance for pair in active])
        self._active = active
        self.unresolved_pairs = tuple(unresolved)
        self._cached = (config, config.revision)

    def _normal_rate(
        self, data: pin.Data, joint: int, point: NDArray[np.float64], normal: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``n^T J(p)`` (nv,): the rate of the point ``p`` on ``joint`` along ``n`` (m/s)."""
        if joint == 0:
            return np.zeros(self.model.nv)
        # WORLD Jacobian: v(p) = v_O + w x p, so n^T v(p) = n^T J_lin + (p x n)^T J_ang.
        jacobian = pin.getJointJacobian(self.model, data, joint, pin.ReferenceFrame.WORLD)
        return np.asarray(normal @ jacobian[:3] + np.cross(point, normal) @ jacobian[3:])
