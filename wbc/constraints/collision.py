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
from typing import Any
from weakref import WeakKeyDictionary

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError, ModelMismatchError
from ..placements import placement_copy, placement_view
from ..validation import as_positive
from . import front
from .distances import CoalDistances, PairDistance, UpdateReport
from .front import collision_front, damper_bounds, keep_pairs
from .geometry import GeometryPair, pair_bounds, pair_model, resolve_margins, resolve_pairs
from .levers import has_lever_bounds, pair_levers

__all__ = ["CollisionAvoidance", "PairDistance", "UpdateReport"]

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
        self._margins = resolve_margins(geometry_model, indices, margins)
        #: Per pair (P,): its margin (m), subtracted from its distance for its bound.
        self.margins: NDArray[np.float64] = self._margins.view()
        self.margins.setflags(write=False)
        self.max_rows = min(int(max_pairs), len(indices))
        if not isinstance(coherence, (bool, np.bool_)):
            raise InvalidArgumentError(f"coherence must be True or False, got {coherence!r}")
        self._coherence = bool(coherence) and has_lever_bounds(model)
        self._first = np.array([a for a, _ in indices], dtype=np.int64)
        self._second = np.array([b for _, b in indices], dtype=np.int64)
        parents = [geometry.parentJoint for geometry in geometry_model.geometryObjects]
        self._joint_first = np.array([parents[a] for a, _ in indices], dtype=np.int64)
        self._joint_second = np.array([parents[b] for _, b in indices], dtype=np.int64)
        self._parents = np.array(parents, dtype=np.int64)
        count, geometries = len(indices), len(parents)
        #: Per pair: a lower bound (m) of its distance less d_i, at the configuration
        #: ``_measured_at`` it was last measured (-inf: never measured).
        self._slack = np.full(count, -np.inf)
        self._measured_at = np.zeros((count, model.nq))
        self._levers = np.zeros((count, model.nq))
        self._local = np.zeros((geometries, 12))
        self._centres, self._half_extents = np.zeros((geometries, 3)), np.zeros((geometries, 3))
        self._reach = np.zeros((count, 3))
        self._candidates = np.zeros(count, dtype=np.int64)
        self._table = np.zeros((count, front.TABLE_COLUMNS))
        self._kept_pairs = np.zeros(self.max_rows, dtype=np.int64)
        self._values = np.zeros((self.max_rows, front.KEPT_COLUMNS))
        self._rows = np.zeros((self.max_rows, model.nv))
        self._unresolved = np.zeros(count, dtype=np.int64)
        self._state = np.zeros(front.STATE_FIELDS, dtype=np.int64)
        self._state[front.COHERENCE] = self._coherence
        self._state[front.MAX_ROWS] = self.max_rows
        self._parameters = np.zeros(front.PARAMETER_FIELDS)
        self._parameters[front.INFLUENCE] = self._influence_distance
        self._parameters[front.SAFETY] = self._safety_distance
        self._parameters[front.XI] = self.xi
        self._parameters[front.COHERENCE_MARGIN] = COHERENCE_MARGIN
        self._parameters[front.NORMAL_FROM_POINTS] = NORMAL_FROM_POINTS
        self._parameters[front.FAILED_DEPTH] = FAILED_DEPTH
        self._cached: tuple[Configuration, int] | None = None
        #: The rows compute_inequalities gave for the update ``_cached`` names (read-only).
        self._given: tuple[object, NDArray[np.float64]] | None = None
        self._last: UpdateReport | None = UpdateReport(0, ())
        self._reported: Configuration | None = None
        self._reports: WeakKeyDictionary[Configuration, UpdateReport] = WeakKeyDictionary()
        self._attach_data()
        self._read_geometry()

    def _attach_data(self) -> None:
        """Coal's side: the placements the compiled update writes (a writable view of the
        geometry data's ``oMg`` when it can be viewed, else an array of the constraint's own)
        and one distance functor per pair (:class:`~wbc.constraints.distances.CoalDistances`)."""
        view = placement_view(self._geometry_data.oMg, writeable=True)
        self._placements = (
            view if view is not None else placement_copy(self._geometry_data.oMg)
        )
        self._distances = CoalDistances(self._geometry_model, self._geometry_data)

    def _read_geometry(self) -> None:
        """The geometry model's placements, the broad phase's bounds and the levers, written
        into the constraint's arrays, and the compiled update's arguments gathered."""
        model, geometry_model = self.model, self._geometry_model
        self._local[:] = placement_copy([g.placement for g in geometry_model.geometryObjects])
        bounds = pair_bounds(
            geometry_model, self._first, self._second, self._reach_distances(), BOX_MARGIN
        )
        self._centres[:], self._half_extents[:], self._reach[:] = (
            bounds.centres, bounds.half_extents, bounds.reach
        )
        if self._coherence:
            self._levers[:] = pair_levers(model, geometry_model, self._first, self._second)
        self._front = (
            (self._first, self._second), (self._levers, self._measured_at, self._slack),
            (self._centres, self._half_extents, self._reach),
            (self._local, self._parents, self._placements), self._candidates, self._state,
            self._parameters,
        )  # fmt: skip
        self._kept = (self._kept_pairs, self._values, self._rows, self._unresolved)

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without coal's data (its placements and results, rebuilt on load: every
        update sets them afresh), its functors and the compiled update's argument tuples;
        the reports as a list. The geometry model is pickled as it is: coal's convex shapes
        have no pickling of their own, so a model that has them needs a pickler that can
        rebuild it (e.g. by naming the model it copies: :func:`pair_model`)."""
        self._settle_report()
        state = self.__dict__.copy()
        requests = self._geometry_data.distanceRequests
        state["_tolerances"] = [(r.gjk_tolerance, r.epa_tolerance) for r in requests]
        state["_reports"] = list(self._reports.items())
        for name in ("_geometry_data", "_placements", "_distances", "_front", "_kept", "margins"):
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
        self.margins = self._margins.view()
        self.margins.setflags(write=False)
        self._reports = WeakKeyDictionary(reports)
        self._attach_data()
        self._read_geometry()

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
        return self._settle_report().pairs_examined

    @property
    def unresolved_pairs(self) -> tuple[tuple[str, str], ...]:
        """Pairs within ``d_i`` at the last update that got no row (see Notes); per
        configuration in :meth:`last_update`."""
        return self._settle_report().unresolved_pairs

    def last_update(self, config: Configuration) -> UpdateReport:
        """What the last update at ``config`` did (:class:`UpdateReport`); before the first
        one, nothing examined."""
        self._settle_report()
        return self._reports.get(config, UpdateReport(0, ()))

    def invalidate(self) -> None:
        """Forget what coherence remembers: the next update measures every pair again.

        Coherence follows the motion that ``q`` drives; call this after any other change to
        the geometry: an obstacle moved (a placement in :attr:`geometry_model`), a geometry
        changed. The geometries' placements, the broad phase's bounds, the levers and coal's
        functors are read afresh from :attr:`geometry_model`.
        """
        self._distances = CoalDistances(self._geometry_model, self._geometry_data)
        self._read_geometry()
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
        count = int(self._state[front.KEPT_COUNT])
        given = self._given
        if given is not None and given[0] is self._cached:
            rows = given[1]  # the same array for the same update
        else:
            rows = self._rows[:count].copy()
            rows.setflags(write=False)
            self._given = (self._cached, rows)
        bounds = np.empty(count)
        damper_bounds(self._values, count, self._parameters, step, bounds)
        return rows, bounds

    def pair_distances(self, config: Configuration) -> list[PairDistance]:
        """The kept pairs at ``config`` (closest first): names, distances, points, normals."""
        self._update(config)
        values = self._values
        D, A, B, N = front.DISTANCE, front.POINT_FIRST, front.POINT_SECOND, front.NORMAL
        return [
            PairDistance(
                *self.pairs[k], float(values[r, D]), values[r, A : A + 3].copy(),
                values[r, B : B + 3].copy(), values[r, N : N + 3].copy(),
                float(self.margins[k]),
            )
            for r, k in enumerate(self._kept_pairs[: self._state[front.KEPT_COUNT]].tolist())
        ]  # fmt: skip

    def is_current(self, config: Configuration) -> bool:
        """Whether the kept pairs are ``config``'s at its current revision (no update to run);
        raises :class:`~wbc.exceptions.ModelMismatchError` for another model's configuration."""
        if config.model is not self.model:
            raise ModelMismatchError(
                f"{self.name} was built for another model than the configuration's"
            )
        return self._cached is not None and self._cached == (config, config.revision)

    def tick_arguments(self, config: Configuration) -> tuple[Any, ...]:
        """The compiled update's arguments at ``config`` (:func:`~wbc.constraints.tick.
        collision_tick`'s ``contact``): the configuration's arrays, then the constraint's own,
        by reference. Sets the update's stage: to run, or current (:meth:`is_current`)."""
        if self._last is None and self._reported is not config:
            self._settle_report()  # another configuration's: its state is overwritten now
        self._state[front.STAGE] = front.KEPT if self.is_current(config) else front.START
        return (
            config.q, config.joint_placements, config.joint_jacobians, config.joint_supports,
            self._front, self._table, self._margins, (self._joint_first, self._joint_second),
            self._kept,
        )  # fmt: skip

    def measure(self) -> None:
        """Coal's distances of the candidates the compiled update listed, into its table."""
        count = int(self._state[front.CANDIDATES])
        self._distances.measure(self._placements, self._candidates, count, self._table)

    def updated(self, config: Configuration) -> None:
        """The compiled update ran at ``config``: its kept pairs are current, its report is
        read from the state when asked for."""
        self._cached = (config, config.revision)
        self._last = None
        self._reported = config

    def kept_rows(self) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
        """The kept pairs' rows (R, nv) and values (R, 11) (:data:`~wbc.constraints.front.
        KEPT_COLUMNS`) of the last update, and how many there are."""
        return self._rows, self._values, int(self._state[front.KEPT_COUNT])

    def _update(self, config: Configuration) -> None:
        if self.is_current(config):
            return
        if self._last is None and self._reported is not config:
            self._settle_report()  # another configuration's: its state is overwritten now
        state, q = self._state, config.q
        if collision_front(q, config.joint_placements, *self._front):
            self.measure()
            keep_pairs(
                self._table, self._candidates, self._margins, self._slack,
                (config.joint_jacobians, config.joint_supports, self._joint_first,
                 self._joint_second),
                self._kept, state, self._parameters,
            )  # fmt: skip
        self.updated(config)

    def _settle_report(self) -> UpdateReport:
        """The last update's report, read from the state once (the compiled tick leaves it
        there) and remembered for its configuration."""
        report = self._last
        if report is None:
            state = self._state
            unresolved = self._unresolved[: state[front.UNRESOLVED]].tolist()
            report = self._last = UpdateReport(
                int(state[front.EXAMINED]), tuple(self.pairs[k] for k in unresolved)
            )
            if self._reported is not None:
                self._reports[self._reported] = report
        return report
