"""The compiled update's halves (wbc/constraints/front.py): the geometry placements equal
Pinocchio's bit for bit, and the kept pairs follow the constraint's rules (failed depths and
pairs without a row unresolved, closest first, ties in pair order, at most max_rows)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robots.collision import setter_collision_model
from tests.helpers import random_configuration
from wbc.constraints import front
from wbc.constraints.front import keep_pairs, place_geometries
from wbc.placements import placement_copy


@pytest.fixture(scope="module")
def setter_model(dual_panda):
    return setter_collision_model(dual_panda)


def test_placements_equal_pinocchios_bit_for_bit(dual_panda, setter_model):
    model = dual_panda.model
    data, geometry_data = model.createData(), pin.GeometryData(setter_model)
    objects = setter_model.geometryObjects
    local = placement_copy([geometry.placement for geometry in objects])
    parents = np.array([geometry.parentJoint for geometry in objects], dtype=np.int64)
    placements = np.zeros_like(local)
    rng = np.random.default_rng(3)
    for sample in range(200):
        q = random_configuration(dual_panda, rng)
        pin.updateGeometryPlacements(model, data, setter_model, geometry_data, q)
        place_geometries(placement_copy(data.oMi), local, parents, placements)
        np.testing.assert_array_equal(placements, placement_copy(geometry_data.oMg), f"{sample}")
    assert (parents == 0).any()  # the setter's obstacles stay where their model puts them


def _table(rows):
    """Coal's table (c, 10) from (distance, normal along x) rows: points 0 and d along x."""
    table = np.zeros((len(rows), front.TABLE_COLUMNS))
    for r, (distance, valid) in enumerate(rows):
        table[r, 0] = distance
        table[r, 4] = distance if valid else np.nan  # no witness point: no row
        table[r, 7] = 1.0
    return table


def test_kept_pairs_are_the_closest_valid_ones_and_the_rest_unresolved():
    # pairs 0..5 as candidates: a failed depth, two ties, a far one, one without a point
    table = _table([(0.02, True), (-1e300, True), (0.01, True), (0.01, True), (0.2, True),
                    (0.005, False)])  # fmt: skip
    count, nv = table.shape[0], 2
    candidates = np.arange(count, dtype=np.int64)
    margins, slack = np.zeros(count), np.zeros(count)
    jacobian = np.zeros((6, nv))
    jacobian[0, 0] = 1.0
    support = np.array([[False, False], [True, True]])  # pairs of the universe and joint 1
    joints = np.zeros(count, dtype=np.int64), np.ones(count, dtype=np.int64)
    kept = (np.zeros(2, dtype=np.int64), np.zeros((2, front.KEPT_COLUMNS)), np.zeros((2, nv)),
            np.zeros(count, dtype=np.int64))  # fmt: skip
    state = np.zeros(front.STATE_FIELDS, dtype=np.int64)
    state[front.CANDIDATES], state[front.MAX_ROWS] = count, 2
    parameters = np.zeros(front.PARAMETER_FIELDS)
    parameters[front.INFLUENCE], parameters[front.FAILED_DEPTH] = 0.05, 1e3
    parameters[front.NORMAL_FROM_POINTS] = 1e-9
    assert keep_pairs(table, candidates, margins, slack, (jacobian, support, *joints), kept,
                      state, parameters) == 2  # fmt: skip
    assert kept[0].tolist() == [2, 3]  # the tie in pair order; 5 (closer, no row) unresolved
    assert kept[3][: state[front.UNRESOLVED]].tolist() == [1, 5]
    assert slack[1] == -np.inf and slack[4] == pytest.approx(0.15)
    np.testing.assert_array_equal(kept[1][:, front.SHIFTED], [0.01, 0.01])
    np.testing.assert_array_equal(kept[2][:, 0], [-1.0, -1.0])  # -n^T (J_b - J_a), J_a = 0
