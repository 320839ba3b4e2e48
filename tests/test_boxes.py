"""The limits' compiled kernel (wbc/limits/boxes.py): each kind of row against its formula
written out here, and the rows intersected in priority order against a NumPy reference."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.limits.boxes import BLOCK_WIDTHS, LimitKind, limit_boxes
from wbc.limits.viability import state_excess

N = 9
DT = 0.01


def _evaluate(rows, q, velocity=None, acceleration=None, dt=DT):
    """The kernel on ``rows`` [(kind, block)]: (lower, upper)."""
    table = np.zeros((len(rows), 2), dtype=np.int64)
    offset = 0
    for k, (kind, block) in enumerate(rows):
        assert block.shape == (BLOCK_WIDTHS[kind] * N,)
        table[k] = int(kind), offset
        offset += block.shape[0]
    parameters = np.concatenate([block for _, block in rows]) if rows else np.zeros(0)
    lower, upper = np.full(N, np.nan), np.full(N, np.nan)
    velocity = np.zeros(N) if velocity is None else velocity
    acceleration = np.zeros(N) if acceleration is None else acceleration
    limit_boxes(table, parameters, q, velocity, acceleration, dt, lower, upper)
    return lower, upper


def _box_row(lower, upper):
    return LimitKind.BOX, np.concatenate([lower, upper])


def _reference_intersection(boxes):
    """Each box projected into the intersection of those before it (NumPy)."""
    lower, upper = boxes[0]
    for new_lower, new_upper in boxes[1:]:
        lower, upper = np.clip(new_lower, lower, upper), np.clip(new_upper, lower, upper)
    return lower, upper


def test_no_rows_is_the_unbounded_box():
    lower, upper = _evaluate([], np.zeros(N))
    assert np.all(lower == -np.inf) and np.all(upper == np.inf)


def test_a_position_row_is_the_step_to_each_limit_of_its_coordinate(rng):
    position = rng.normal(size=N)
    q_min, q_max = -1.0 + 0.3 * rng.normal(size=N), 1.0 + 0.3 * rng.normal(size=N)
    q_min[0], q_max[1] = -np.inf, np.inf
    index = np.arange(N)[::-1]  # q holds the coordinates in the other order
    block = np.concatenate([index.astype(float), q_min, q_max])
    lower, upper = _evaluate([(LimitKind.POSITION, block)], position[::-1].copy())
    np.testing.assert_array_equal(lower, (q_min - position) / DT)
    np.testing.assert_array_equal(upper, (q_max - position) / DT)


@pytest.mark.parametrize("seed", range(5))
def test_rows_are_intersected_in_priority_order_the_earlier_winning(seed):
    rng = np.random.default_rng(seed)
    boxes = []
    for _ in range(4):
        centre, half = rng.normal(size=N), rng.uniform(0.0, 1.0, size=N)
        boxes.append((centre - half, centre + half))
    lower, upper = _evaluate([_box_row(*box) for box in boxes], np.zeros(N))
    expected = _reference_intersection(boxes)
    np.testing.assert_array_equal(lower, expected[0])
    np.testing.assert_array_equal(upper, expected[1])
    assert np.all(lower <= upper)
    first = boxes[0]
    assert np.all((first[0] <= lower) & (upper <= first[1]))  # never outside the first box


def _motion_block(index):
    """A Panda-like motion row (no envelope on the first joints, one on the others)."""
    v_max, a_max, j_max = np.full(N, 2.0), np.full(N, 10.0), np.full(N, 5000.0)
    envelope = (np.full(N, -np.inf), np.full(N, np.inf), np.zeros(N), np.ones(N))
    envelope[0][5:], envelope[1][5:] = -2.5, 2.5
    envelope[2][5:], envelope[3][5:] = 0.3, 8.0
    q_min, q_max = np.full(N, -2.8), np.full(N, 2.8)
    block = np.concatenate([index.astype(float), q_min, q_max, v_max, a_max, j_max, *envelope])
    return block, (q_min, q_max, v_max, a_max, j_max, np.column_stack(envelope))


@pytest.mark.parametrize("seed", range(3))
def test_every_command_of_a_motion_row_leads_to_an_admitted_state(seed):
    rng = np.random.default_rng(seed)
    index = np.arange(N)
    block, limits = _motion_block(index)
    q = rng.uniform(-2.0, 2.0, size=N)
    velocity = rng.uniform(-0.5, 0.5, size=N)  # admitted: slow and far from the ends
    acceleration = np.zeros(N)
    lower, upper = _evaluate([(LimitKind.MOTION, block)], q, velocity, acceleration, 0.001)
    assert np.all(lower <= upper)
    for command in (lower, upper, 0.5 * (lower + upper)):
        after = state_excess(
            q + command * 0.001, index, command, (command - velocity) / 0.001, 0.001, *limits
        )
        assert np.all(after <= 1e-12)


def test_a_motion_row_then_a_box_row_is_the_motion_rows_box_projected(rng):
    index = np.arange(N)
    block, _ = _motion_block(index)
    q = rng.uniform(-2.0, 2.0, size=N)
    velocity = rng.uniform(-0.5, 0.5, size=N)
    motion = _evaluate([(LimitKind.MOTION, block)], q, velocity, np.zeros(N), 0.001)
    cap = (np.full(N, -0.2), np.full(N, 0.2))
    both = _evaluate([(LimitKind.MOTION, block), _box_row(*cap)], q, velocity, np.zeros(N), 0.001)
    expected = _reference_intersection([motion, cap])
    np.testing.assert_array_equal(both[0], expected[0])
    np.testing.assert_array_equal(both[1], expected[1])
