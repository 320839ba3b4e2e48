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
from ..exceptions import InvalidArgumentError
from ..validation import as_positive
from . import front
from .distances import CoalDistances, PairDistance, UpdateReport
from .front import damper_bounds
from .geometry import GeometryPair, pair_model, resolve_margins, resolve_pairs
from .levers import has_lever_bounds
from .update import BOX_MARGIN, COHERENCE_MARGIN, FAILED_DEPTH, NORMAL_FROM_POINTS, CompiledUpdate

__all__ = [
    "BOX_MARGIN", "COHERENCE_MARGIN", "FAILED_DEPTH", "NORMAL_FROM_POINTS", "CollisionAvoidance",
    "PairDistance", "UpdateReport",
]  # fmt: skip


class CollisionAvoidance(CompiledUpdate):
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

    Cost per call (once per ``config.revision``), in two compiled calls around coal
    (:mod:`wbc.constraints.front`): the first finds, with :attr:`coherence`, the pairs that may
    have come near since they were last measured (none: no rows, nothing else to do), writes
    the geometry placements from the joints' (``data.oMi``) and runs a broad phase over those
    pairs (bounding spheres, and each sphere centre against the other geometry's placed
    bounding box); coal measures only the pairs both bounds leave within ``d_i``; the second
    keeps the closest and writes their rows from the joint Jacobians
    :meth:`~wbc.Configuration.update` computed. No Pinocchio call. In a controller's tick both
    run inside the solver's compiled call (:mod:`wbc.constraints.tick`).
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
        self._xi = as_positive(xi, "xi")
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
        first = np.array([a for a, _ in indices], dtype=np.int64)
        second = np.array([b for _, b in indices], dtype=np.int64)
        self._allocate_update(first, second, geometry_model)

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
    def xi(self) -> float:
        """The approach speed ``xi`` (m/s) allowed at ``d = d_i``, > 0 (settable)."""
        return self._xi

    @xi.setter
    def xi(self, value: float) -> None:
        self._xi = as_positive(value, "xi")
        self._parameters[front.XI] = self._xi

    @property
    def coherence(self) -> bool:
        """Whether an update skips the pairs still provably beyond the influence distance
        (read-only)."""
        return self._coherence

    def invalidate(self) -> None:
        """Forget what coherence remembers: the next update measures every pair again.

        Coherence follows the motion that ``q`` drives; call this after any other change to
        the geometry: an obstacle moved (a placement in :attr:`geometry_model`), a geometry
        changed. The geometries' placements, the broad phase's bounds, the levers and coal's
        functors are read afresh from :attr:`geometry_model`.
        """
        self._distances = CoalDistances(self._geometry_model, self._geometry_data, self._placements)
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
        found = []
        for r, k in enumerate(self._kept_pairs[: self._state[front.KEPT_COUNT]].tolist()):
            first, second = self.pairs[k]
            points = values[r, A : A + 3].copy(), values[r, B : B + 3].copy()
            normal = values[r, N : N + 3].copy()
            distance, margin = float(values[r, D]), float(self.margins[k])
            found.append(PairDistance(first, second, distance, *points, normal, margin))
        return found
