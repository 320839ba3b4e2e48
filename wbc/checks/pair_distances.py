"""The offline check of a logged motion's distances: the minimum distance of each geometry pair.

:func:`min_pair_distances` asks coal for every pair's distance at every sample of a log of
configurations, exactly (no broad phase); :func:`~wbc.checks.clearance.closest_pair` finds only
the overall closest approach, with a broad phase. Distances are signed (m): > 0 apart, < 0 in
penetration (see :func:`~wbc.constraints.convex_geometry_model` for meshes).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..constraints.geometry import GeometryPair, pair_model, resolve_pairs
from ..exceptions import InvalidArgumentError


@dataclass(frozen=True)
class PairMinimum:
    """The smallest signed distance ``distance`` (m) of the pair ``(first, second)`` (geometry
    names) along a log, first reached at sample ``sample`` (row of ``q_log``)."""

    first: str
    second: str
    distance: float
    sample: int


class LogCheck(NamedTuple):
    """What an offline check of a logged motion works on: the log (T, nq), the pairs' geometry
    indices, a geometry model holding only those pairs, its data and the model's data."""

    log: NDArray[np.float64]
    indices: list[tuple[int, int]]
    geometry_model: pin.GeometryModel
    geometry_data: pin.GeometryData
    data: pin.Data


def log_check(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    pairs: Sequence[GeometryPair] | None,
    q_log: ArrayLike,
) -> LogCheck:
    """The validated log ``q_log`` (T >= 1, nq; finite) and the pairs (None: the registered
    ones) set up for coal's distances."""
    log = np.asarray(q_log, dtype=float)
    if log.ndim != 2 or log.shape[0] == 0 or log.shape[1] != model.nq:
        raise InvalidArgumentError(
            f"q_log must have shape (T, {model.nq}) with T >= 1, got {log.shape}"
        )
    if not np.isfinite(log).all():
        raise InvalidArgumentError("q_log must be finite")
    indices = resolve_pairs(model, geometry_model, pairs)
    checked = pair_model(geometry_model, indices)
    return LogCheck(log, indices, checked, pin.GeometryData(checked), model.createData())


def min_pair_distances(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    pairs: Sequence[GeometryPair] | None,
    q_log: ArrayLike,
) -> list[PairMinimum]:
    """The minimum distance of each pair over the configurations ``q_log`` (T, nq), exactly
    (no broad phase), with the sample where it occurs; in the order of ``pairs`` (None: the
    geometry model's registered pairs). Multiply ``sample`` by the log's step to get a time."""
    log, indices, checked, geometry_data, data = log_check(model, geometry_model, pairs, q_log)
    distances = np.empty((log.shape[0], len(indices)))
    for sample, q in enumerate(log):
        pin.updateGeometryPlacements(model, data, checked, geometry_data, q)
        pin.computeDistances(checked, geometry_data)
        distances[sample] = [result.min_distance for result in geometry_data.distanceResults]
    names = [geometry.name for geometry in geometry_model.geometryObjects]
    worst = np.argmin(distances, axis=0)
    return [
        PairMinimum(names[first], names[second], float(distances[worst[k], k]), int(worst[k]))
        for k, (first, second) in enumerate(indices)
    ]
