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

A pair given a margin ``m`` (``margins``) is treated as if its distance were ``d - m``: its
bound is ``rate (d - m - d_s)`` and it has a row once ``d - m < d_i`` (e.g. a robot controller
that keeps its own links ``m`` apart); its witness points and normal stay the physical ones.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple
from weakref import WeakKeyDictionary

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError, ModelMismatchError
from ..kinematics import joint_supports
from ..placements import placement_copy, placement_view
from ..validation import as_positive
from .geometry import (
    GeometryPair,
    pair_bounds,
    pair_model,
    resolve_margins,
    resolve_pairs,
)
from .kernels import broad_phase, damper_rows, moved_pairs
from .levers import has_lever_bounds, pair_levers

#: Below this |d| (m) the normal comes from coal rather than from the witness points.
NORMAL_FROM_POINTS = 1e-9
#: Coal reports a failed penetration depth (EPA) as about -DBL_MAX: deeper than this (m).
FAILED_DEPTH = 1e3
#: The broad phase's box test keeps pairs up to this much (m) beyond the influence distance,
#: so that its round-off never drops a pair that coal finds within it.
BOX_MARGIN = 1e-9
#: Temporal coherence measures a pair again once its bound leaves less than this (m) between
#: it and the influence distance: more than coal's distance error and the bounds' round-off.
COHERENCE_MARGIN = 1e-4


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
    coherence:
        Temporal coherence (on by default): a pair is measured again only once it may have
        come within the influence distance since it was last measured (its distance then,
        less how far its geometries can have moved: :mod:`wbc.constraints.levers`). The rows
        are the same as without it. Models with other joints than 1-DoF revolute and
        prismatic ones (a free flyer, a spherical joint) measure every pair every update.
    margins:
        Per-pair margins (m, finite, >= 0) by pair (names or indices, either order): a pair
        with margin ``m`` keeps ``d - m >= d_s`` and has a row once ``d - m < d_i``. Pairs not
        listed have none. None (default): no margins.

    Notes
    -----
    Penetration (``d < 0``, or ``d < d_s``): the bound ``rate (d - d_s)`` is negative, so the row
    asks the pair to separate at ``rate (d_s - d)`` m/s or more, along coal's normal (for convex
    shapes and primitives EPA gives the depth and a normal from a to b). A BVH mesh in contact
    gives ``d = 0`` without a normal, and coal's EPA may fail for some primitive pairs deep in
    penetration (``d`` about -DBL_MAX, e.g. cylinder-box): such pairs contribute no row and are
    listed in :attr:`unresolved_pairs` until the next update. The rows of the penetrating
    pairs may conflict with other rows: how a level resolves that is the solver's business.

    Cost per call (once per ``config.revision``): with :attr:`coherence`, one compiled call
    that finds the pairs that may have come near since they were last measured (none: no
    rows, nothing else to do); then the geometry placements (read in place,
    no copy) and a broad phase over those pairs in one compiled call (bounding spheres, and each
    sphere centre against the other geometry's placed bounding box); coal only for the pairs
    both bounds leave within ``d_i``; the rows of the kept pairs from the joint
    Jacobians :meth:`~wbc.Configuration.update` computed, in one compiled call for all of them.
    """

    @checked_arguments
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
        coherence: bool = True,
        margins: Mapping[GeometryPair, float] | None = None,
    ) -> None:
        if not isinstance(model, pin.Model):
            raise InvalidArgumentError(f"model must be a pinocchio.Model, got {type(model)}")
        if not isinstance(geometry_model, pin.GeometryModel):
            raise InvalidArgumentError(
                f"geometry_model must be a pinocchio.GeometryModel, got {type(geometry_model)}"
            )
        self._safety_distance = as_positive(safety_distance, "safety_distance")
        self._influence_distance = as_positive(influence_distance, "influence_distance")
        if self._influence_distance <= self._safety_distance:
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
        self._geometry_model = pair_model(geometry_model, indices)
        self._geometry_data = pin.GeometryData(self._geometry_model)
        for request in self._geometry_data.distanceRequests:
            request.gjk_tolerance = tolerance
            request.epa_tolerance = tolerance
        names = [geometry.name for geometry in geometry_model.geometryObjects]
        self.pairs: tuple[tuple[str, str], ...] = tuple((names[a], names[b]) for a, b in indices)
        #: Per pair (P,): its margin (m), subtracted from its distance for its bound.
        self.margins: NDArray[np.float64] = resolve_margins(geometry_model, indices, margins)
        self.margins.setflags(write=False)
        self.max_rows = min(int(max_pairs), len(indices))
        self._first = np.array([a for a, _ in indices], dtype=np.int64)
        self._second = np.array([b for _, b in indices], dtype=np.int64)
        parents = [geometry.parentJoint for geometry in geometry_model.geometryObjects]
        self._joint_first = np.array([parents[a] for a, _ in indices], dtype=np.int64)
        self._joint_second = np.array([parents[b] for _, b in indices], dtype=np.int64)
        self._support = joint_supports(model)
        self._bounds = pair_bounds(
            geometry_model, self._first, self._second, self._reach_distances(), BOX_MARGIN
        )
        if not isinstance(coherence, (bool, np.bool_)):
            raise InvalidArgumentError(f"coherence must be True or False, got {coherence!r}")
        self._coherence = bool(coherence) and has_lever_bounds(model)
        self._levers = (
            pair_levers(model, geometry_model, self._first, self._second)
            if self._coherence
            else np.zeros((len(indices), model.nq))
        )
        self._all_pairs = np.arange(len(indices), dtype=np.int64)
        #: Per pair: a lower bound (m) of its distance less d_i, at the configuration
        #: ``_measured_at`` it was last measured (-inf: never measured).
        self._slack = np.full(len(indices), -np.inf)
        self._measured_at = np.zeros((len(indices), model.nq))
        #: Zero-copy view of ``_geometry_data.oMg`` (None: copied after each update).
        self._placements = placement_view(self._geometry_data.oMg)
        self._cached: tuple[Configuration, int] | None = None
        empty = np.zeros((0, 3))
        self._no_rows = self._kept = _Rows(
            [], np.zeros(0), empty, empty, empty, np.zeros((0, model.nv)), np.zeros(0)
        )
        self._last = UpdateReport(0, ())
        self._reports: WeakKeyDictionary[Configuration, UpdateReport] = WeakKeyDictionary()

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without coal's data (its placements and results, rebuilt on load: every
        update sets them afresh) and its zero-copy view; the reports as a list. The geometry
        model is pickled as it is: coal's convex shapes have no pickling of their own, so a
        model that has them needs a pickler that can rebuild it (e.g. by naming the model it
        copies: :func:`pair_model`)."""
        state = self.__dict__.copy()
        requests = self._geometry_data.distanceRequests
        state["_tolerances"] = [(r.gjk_tolerance, r.epa_tolerance) for r in requests]
        state["_reports"] = list(self._reports.items())
        for name in ("_geometry_data", "_placements"):
            del state[name]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """The pickled state, with coal's data, its tolerances and the view rebuilt."""
        tolerances = state.pop("_tolerances")
        reports = state.pop("_reports")
        self.__dict__.update(state)
        self._geometry_data = pin.GeometryData(self._geometry_model)
        for request, (gjk, epa) in zip(
            self._geometry_data.distanceRequests, tolerances, strict=True
        ):
            request.gjk_tolerance = gjk
            request.epa_tolerance = epa
        self._placements = placement_view(self._geometry_data.oMg)
        self._reports = WeakKeyDictionary(reports)

    @property
    def safety_distance(self) -> float:
        """``d_s`` (m), read-only: fixed at construction with the rows' bounds."""
        return self._safety_distance

    @property
    def influence_distance(self) -> float:
        """``d_i`` (m), read-only: the broad phase's bounds and every pair's remembered slack
        are measured against it (build another constraint for another one)."""
        return self._influence_distance

    def _reach_distances(self) -> NDArray[np.float64]:
        """Per pair (P,): the physical distance (m) below which it is within the influence
        distance, ``d_i + m`` (the broad phase's reach)."""
        return self._influence_distance + self.margins

    @property
    def coherence(self) -> bool:
        """Whether an update skips the pairs still provably beyond the influence distance
        (read-only)."""
        return self._coherence

    @property
    def pairs_examined(self) -> int:
        """Pairs the last update looked at again (all of them without :attr:`coherence`), of
        whichever configuration it was: an instance shared by several configurations reports
        each one's in :meth:`last_update`."""
        return self._last.pairs_examined

    @property
    def unresolved_pairs(self) -> tuple[tuple[str, str], ...]:
        """Pairs within ``d_i`` at the last update that got no row (see Notes); per
        configuration in :meth:`last_update`."""
        return self._last.unresolved_pairs

    def last_update(self, config: Configuration) -> UpdateReport:
        """What the last update at ``config`` did (:class:`UpdateReport`); before the first
        one, nothing examined."""
        return self._reports.get(config, UpdateReport(0, ()))

    def invalidate(self) -> None:
        """Forget what coherence remembers: the next update measures every pair again.

        Coherence follows the motion that ``q`` drives; call this after any other change to
        the geometry: an obstacle moved (a placement in :attr:`geometry_model`), a geometry
        changed. The broad phase's bounds and the levers are computed afresh from
        :attr:`geometry_model`.
        """
        self._bounds = pair_bounds(
            self._geometry_model, self._first, self._second, self._reach_distances(),
            BOX_MARGIN,
        )  # fmt: skip
        if self._coherence:
            self._levers = pair_levers(self.model, self._geometry_model, self._first, self._second)
        self._slack[:] = -np.inf
        self._cached = None

    @property
    def geometry_model(self) -> pin.GeometryModel:
        """The constraint's own copy of the geometry model: its collision pairs are ``pairs``."""
        return self._geometry_model

    @property
    def geometry_data(self) -> pin.GeometryData:
        """Its data: the placements and coal results of the last update that measured a pair
        (read them only; with :attr:`coherence` an update may measure none)."""
        return self._geometry_data

    def compute_inequalities(
        self, config: Configuration, dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(C, d)``, shapes ``(k, nv)`` (m/s per joint velocity unit) and ``(k,)`` (m/s), one
        row per kept pair, closest first; ``k <= max_rows``. ``C`` is read-only."""
        step = dt if type(dt) is float and 0.0 < dt < math.inf else as_positive(dt, "dt")
        self._update(config)
        rate = min(self.xi / (self._influence_distance - self._safety_distance), 1.0 / step)
        return self._kept.rows, rate * (self._kept.shifted - self._safety_distance)

    def pair_distances(self, config: Configuration) -> list[PairDistance]:
        """The kept pairs at ``config`` (closest first): names, distances, points, normals."""
        self._update(config)
        kept = self._kept
        return [
            PairDistance(
                *self.pairs[k], float(kept.distances[r]), kept.points_first[r].copy(),
                kept.points_second[r].copy(), kept.normals[r].copy(),
                float(self.margins[k]),
            )
            for r, k in enumerate(kept.pairs)
        ]  # fmt: skip

    def _update(self, config: Configuration) -> None:
        if config.model is not self.model:
            raise ModelMismatchError(
                f"{self.name} was built for another model than the configuration's"
            )
        if self._cached is not None and self._cached == (config, config.revision):
            return
        self._cached = (config, config.revision)
        live = self._all_pairs
        if self._coherence:
            live = moved_pairs(
                config.q, self._measured_at, self._levers, self._slack, COHERENCE_MARGIN
            )
            if live.size == 0:  # every pair still beyond the influence distance
                self._kept = self._no_rows
                self._report(config, UpdateReport(0, ()))
                return
            self._measured_at[live] = config.q
        model, data = self._geometry_model, self._geometry_data
        pin.updateGeometryPlacements(self.model, config.data, model, data)
        placements = self._placements
        if placements is None:
            placements = placement_copy(data.oMg)
        candidates = broad_phase(placements, *self._bounds, live, self._slack)
        found: list[tuple[float, int, pin.DistanceResult]] = []
        unresolved: list[tuple[str, str]] = []
        for k in candidates.tolist():
            result = pin.computeDistance(model, data, k)
            gap = result.min_distance
            if not gap > -FAILED_DEPTH:  # also NaN
                unresolved.append(self.pairs[k])
                self._slack[k] = -np.inf
                continue
            shifted = gap - self.margins[k]  # the distance the bound sees
            self._slack[k] = shifted - self._influence_distance
            if shifted < self._influence_distance:
                found.append((shifted, k, result))
        # by shifted distance, then pair order (k is unique: results are never compared)
        found.sort()
        # (6, nv): the joints' WORLD Jacobian, config.update's (Pinocchio gives (6,) for nv = 1)
        jacobian = config.data.J.reshape(6, -1)
        parts: list[_Rows] = []
        kept = start = 0
        while kept < self.max_rows and start < len(found):  # one pass unless a pair fails
            batch = found[start : start + self.max_rows - kept]
            start += len(batch)
            part = self._rows_of(jacobian, batch)
            if len(part.pairs) < len(batch):  # no witness points or no normal
                unresolved += [self.pairs[k] for _, k, _ in batch if k not in part.pairs]
            parts.append(part)
            kept += len(part.pairs)
        if len(parts) == 1:
            self._kept = parts[0]
        elif parts:
            self._kept = _Rows(
                [k for part in parts for k in part.pairs],
                *(np.concatenate([part[i] for part in parts]) for i in range(1, 7)),
            )
        else:
            self._kept = self._no_rows
        self._kept.rows.setflags(write=False)
        self._report(config, UpdateReport(int(live.size), tuple(unresolved)))

    def _report(self, config: Configuration, report: UpdateReport) -> None:
        self._last = report
        self._reports[config] = report

    def _rows_of(
        self, jacobian: NDArray[np.float64], batch: list[tuple[float, int, pin.DistanceResult]]
    ) -> _Rows:
        """The rows of the pairs of ``batch`` (shifted distance, pair, coal result) that have
        witness points and a normal, in ``batch``'s order; ``jacobian`` (6, nv): the joints'
        ``WORLD`` Jacobian."""
        results = np.empty((len(batch), 10))
        for r, (_, _, result) in enumerate(batch):
            gap = result.min_distance  # physical: it decides the normal
            results[r, 0] = gap
            results[r, 1:4] = result.getNearestPoint1()
            results[r, 4:7] = result.getNearestPoint2()
            if not abs(gap) > NORMAL_FROM_POINTS:  # a contact: the normal is coal's
                results[r, 7:] = result.normal
        pairs = np.array([k for _, k, _ in batch], dtype=np.int64)
        rows, normals, valid = damper_rows(
            results, jacobian, self._support, self._joint_first, self._joint_second, pairs,
            NORMAL_FROM_POINTS,
        )  # fmt: skip
        if not valid.all():  # no witness points, or no normal
            results, pairs = results[valid], pairs[valid]
            rows, normals = rows[valid], normals[valid]
        return _Rows(
            pairs.tolist(), results[:, 0], results[:, 1:4], results[:, 4:7], normals, rows,
            results[:, 0] - self.margins[pairs],
        )  # fmt: skip


class _Rows(NamedTuple):
    """The kept pairs (indices, closest first) with their distances (k,) m, witness points
    (k, 3) m, unit normals (k, 3), rows (k, nv) and distances less their margins (k,) m."""

    pairs: list[int]
    distances: NDArray[np.float64]
    points_first: NDArray[np.float64]
    points_second: NDArray[np.float64]
    normals: NDArray[np.float64]
    rows: NDArray[np.float64]
    shifted: NDArray[np.float64]
