"""The compiled update of :class:`~wbc.constraints.CollisionAvoidance`: the arrays it reads
and writes (levers, last distances, slack, placements, coal's table, the kept pairs, its
state), handed by reference to the compiled code (:mod:`wbc.constraints.front`, and the
controller's tick, :mod:`wbc.constraints.tick`), and what an update reports.
"""

from __future__ import annotations

from typing import Any
from weakref import WeakKeyDictionary

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..configuration import Configuration
from ..exceptions import ModelMismatchError
from ..placements import placement_copy, placement_view
from . import front
from .distances import CoalDistances, UpdateReport
from .front import collision_front, keep_pairs
from .geometry import pair_bounds
from .levers import pair_levers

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


class CompiledUpdate:
    """The update of a collision constraint at a configuration, in two compiled calls around
    coal's distances (:func:`~wbc.constraints.front.collision_front`, :meth:`measure`,
    :func:`~wbc.constraints.front.keep_pairs`), on arrays the constraint owns; the
    controller's tick runs the same calls inside its own (:meth:`tick_arguments`)."""

    model: pin.Model
    name: str
    pairs: tuple[tuple[str, str], ...]
    max_rows: int
    _geometry_model: pin.GeometryModel
    _geometry_data: pin.GeometryData
    _margins: NDArray[np.float64]
    _coherence: bool
    _influence_distance: float
    _safety_distance: float
    _xi: float

    def _reach_distances(self) -> NDArray[np.float64]:
        """Per pair (P,): the physical distance (m) below which it is within the influence
        distance (the broad phase's reach)."""
        raise NotImplementedError

    def _allocate_update(
        self, first: NDArray[np.int64], second: NDArray[np.int64], geometry_model: pin.GeometryModel
    ) -> None:
        """The update's arrays for the pairs ``(first[k], second[k])`` of ``geometry_model``'s
        geometries (C-contiguous and writable: one compiled signature), and coal's side."""
        model = self.model
        self._first, self._second = first, second
        indices = list(zip(first.tolist(), second.tolist(), strict=True))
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
        self._parameters[front.XI] = self._xi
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
        self._placements = view if view is not None else placement_copy(self._geometry_data.oMg)
        self._distances = CoalDistances(self._geometry_model, self._geometry_data, self._placements)

    def _read_geometry(self) -> None:
        """The geometry model's placements, the broad phase's bounds and the levers, written
        into the constraint's arrays, and the compiled update's arguments gathered."""
        model, geometry_model = self.model, self._geometry_model
        self._local[:] = placement_copy([g.placement for g in geometry_model.geometryObjects])
        bounds = pair_bounds(
            geometry_model, self._first, self._second, self._reach_distances(), BOX_MARGIN
        )
        self._centres[:], self._half_extents[:], self._reach[:] = (
            bounds.centres,
            bounds.half_extents,
            bounds.reach,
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
        self._distances.measure(self._candidates, count, self._table)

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
