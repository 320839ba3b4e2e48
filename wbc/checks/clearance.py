"""The closest approach of a logged motion: the pair and sample of the smallest distance.

:func:`closest_pair` answers what :func:`~wbc.checks.min_pair_distances` answers when only
the overall minimum is wanted, without coal's distance for every pair at every sample: a broad
phase (:func:`~wbc.constraints.proximity.broad_phase`: bounding spheres and boxes, the collision
constraint's) drops each pair whose lower bound is no closer than the smallest distance found
so far, so only the pairs that could still beat it are measured. The answer is exact: a dropped
pair's distance is at least its bound.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..constraints.collision import BOX_MARGIN
from ..constraints.geometry import GeometryPair, pair_bounds
from ..constraints.proximity import broad_phase
from ..exceptions import InvalidArgumentError
from ..placements import placement_copy, placement_view
from .pair_distances import PairMinimum, log_check

#: Reach (m) of the broad phase before any distance is known: every pair is measured.
_UNBOUNDED = 1e9


def closest_pair(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    pairs: Sequence[GeometryPair] | None,
    q_log: ArrayLike,
) -> PairMinimum:
    """The pair of ``pairs`` (None: the registered ones) with the smallest signed distance (m)
    over the configurations ``q_log`` (T, nq), and the first sample (row) where it occurs.

    Among pairs at the same smallest distance, the first sample wins, then the first pair.
    """
    log, indices, checked, geometry_data, data = log_check(model, geometry_model, pairs, q_log)
    first = np.array([a for a, _ in indices], dtype=np.int64)
    second = np.array([b for _, b in indices], dtype=np.int64)
    bounds = pair_bounds(geometry_model, first, second, 0.0, BOX_MARGIN)
    view = placement_view(geometry_data.oMg)
    every_pair = np.arange(len(indices), dtype=np.int64)
    slack = np.empty(len(indices))
    best, best_sample, best_pair = np.inf, 0, 0
    for sample, q in enumerate(log):
        pin.updateGeometryPlacements(model, data, checked, geometry_data, q)
        placements = view if view is not None else placement_copy(geometry_data.oMg)
        reach = bounds.reach + (best if np.isfinite(best) else _UNBOUNDED)
        candidates = broad_phase(
            placements, bounds.centres, bounds.half_extents, first, second, reach, every_pair, slack
        )
        for k in candidates.tolist():
            distance = pin.computeDistance(checked, geometry_data, k).min_distance
            if distance < best:
                best, best_sample, best_pair = distance, sample, k
    if not np.isfinite(best):  # every pair dropped at once: cannot happen with finite shapes
        raise InvalidArgumentError("no pair could be measured (unbounded shapes only?)")
    names = [geometry.name for geometry in geometry_model.geometryObjects]
    a, b = indices[best_pair]
    return PairMinimum(names[a], names[b], float(best), int(best_sample))
