"""Coal's distances asked directly (wbc/constraints/distances.py) equal Pinocchio's
``computeDistance`` bit for bit when each pair's calls come in the same order (coal's solver
keeps state from one call to the next)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from robots.collision import setter_collision_model, setter_pairs
from tests.helpers import random_configuration
from wbc.constraints.distances import CoalDistances
from wbc.constraints.geometry import pair_model, resolve_pairs
from wbc.placements import placement_copy


def test_the_table_equals_pinocchios_distances(dual_panda):
    model = dual_panda.model
    full = setter_collision_model(dual_panda)
    geometry_model = pair_model(full, resolve_pairs(model, full, setter_pairs(full)))
    theirs, ours = pin.GeometryData(geometry_model), pin.GeometryData(geometry_model)
    placements = np.zeros((len(geometry_model.geometryObjects), 12))
    distances = CoalDistances(geometry_model, ours, placements)
    data = model.createData()
    rng = np.random.default_rng(5)
    pairs = len(geometry_model.collisionPairs)
    table = np.zeros((pairs, 10))
    for sample in range(60):
        q = random_configuration(dual_panda, rng)
        pin.updateGeometryPlacements(model, data, geometry_model, theirs, q)
        candidates = np.flatnonzero(rng.random(pairs) < 0.5).astype(np.int64)
        placements[:] = placement_copy(theirs.oMg)
        distances.measure(candidates, len(candidates), table)
        for r, k in enumerate(candidates.tolist()):
            result = pin.computeDistance(geometry_model, theirs, k)
            expected = [result.min_distance, *result.getNearestPoint1(),
                        *result.getNearestPoint2(), *result.normal]  # fmt: skip
            np.testing.assert_array_equal(table[r], expected, f"sample {sample}, pair {k}")
