"""One update of :class:`~wbc.constraints.CollisionAvoidance` in compiled code (numba), in the
two halves that coal's distances separate (docs/extending.md, "Collision in the compiled call"):

* :func:`collision_front`: the pairs that may have come near (temporal coherence), the
  geometry placements (:func:`place_geometries`) and the broad phase over those pairs: the
  candidates coal must measure;
* :func:`keep_pairs`: from coal's distances of the candidates (a table filled in Python), each
  pair's slack, the pairs within the influence distance closest first, and the damper rows of
  the first ``max_rows`` that have them.

Both read and write the constraint's own arrays (its state, :data:`STATE_FIELDS`), so the
controller's compiled tick (:mod:`wbc.constraints.tick`) and the constraint's own update run
the same code. Placements are rows of 12 numbers (:mod:`wbc.placements`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .proximity import broad_phase, damper_row, moved_pairs

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Indices = NDArray[np.int64]

#: Fields of a constraint's ``state`` (int64): where its update stands (:data:`START`,
#: :data:`MEASURING`, :data:`KEPT`), how many candidates coal must measure, how many pairs it
#: keeps, how many it examined, how many are unresolved, whether coherence is on, and the
#: most rows it keeps.
STAGE, CANDIDATES, KEPT_COUNT, EXAMINED, UNRESOLVED, COHERENCE, MAX_ROWS = range(7)
STATE_FIELDS = 7
#: Stages: the update is to run; coal must measure the candidates; the kept pairs are current.
START, MEASURING, KEPT = range(3)
#: Fields of a constraint's ``parameters`` (float64): influence distance ``d_i`` (m), safety
#: distance ``d_s`` (m), approach speed ``xi`` (m/s), the coherence margin (m), the distance
#: below which the normal is coal's (m) and the depth beyond which coal failed (m).
INFLUENCE, SAFETY, XI, COHERENCE_MARGIN, NORMAL_FROM_POINTS, FAILED_DEPTH = range(6)
PARAMETER_FIELDS = 6
#: Columns of the kept pairs' values (k, 11): the signed distance (m), the witness points on
#: the first and second geometry (m, world), the unit normal, the distance less the margin.
DISTANCE, POINT_FIRST, POINT_SECOND, NORMAL, SHIFTED = 0, 1, 4, 7, 10
KEPT_COLUMNS = 11
#: Columns of coal's table of the candidates (c, 10): distance, the two witness points, normal.
TABLE_COLUMNS = 10


@njit(cache=True)
def place_geometries(
    joint_placements: Matrix, local: Matrix, parents: Indices, placements: Matrix
) -> None:
    """Every geometry's placement in the world into ``placements`` (n, 12): its parent joint's
    (``joint_placements`` (njoints, 12), ``data.oMi``) composed with its own ``local`` (n, 12)
    (``parents`` (n,); a geometry on the universe keeps its own).

    With Pinocchio's operations, equal to ``pinocchio.updateGeometryPlacements`` bit for bit
    (tested): Eigen sums the first two rows of a 3 x 3 product left to right (packets of two)
    and the third row's three terms as ``a + (b + c)``.
    """
    for g in range(local.shape[0]):
        j = parents[g]
        if j == 0:
            placements[g, :] = local[g]
            continue
        for column in range(4):  # three rotation columns, then the translation
            first = 3 * column
            for i in range(3):
                a = joint_placements[j, i] * local[g, first]
                b = joint_placements[j, 3 + i] * local[g, first + 1]
                c = joint_placements[j, 6 + i] * local[g, first + 2]
                value = (a + b) + c if i < 2 else a + (b + c)
                placements[g, first + i] = (
                    value if column < 3 else value + joint_placements[j, 9 + i]
                )


@njit(cache=True)
def collision_front(
    q: Vector,
    joint_placements: Matrix,
    pairs: tuple[Indices, Indices],
    coherence: tuple[Matrix, Matrix, Vector],
    bounds: tuple[Matrix, Matrix, Matrix],
    geometries: tuple[Matrix, Indices, Matrix],
    candidates: Indices,
    state: Indices,
    parameters: Vector,
) -> int:
    """The first half of an update at ``q`` (nq,): how many candidates coal must measure,
    listed in ``candidates[:count]`` (pair indices, pair order).

    ``pairs``: each pair's geometries ``(first, second)`` (P,) each; ``coherence``: the levers
    (P, nq), the configurations each pair was last measured at (P, nq, written for the pairs
    examined) and each pair's slack (P,, written by the broad phase); ``bounds``: the broad
    phase's centres (n, 3), half extents (n, 3) and reaches (P, 3); ``geometries``: each
    geometry's own placement (n, 12), parent joint (n,) and the world placements written here
    (n, 12). Without coherence (``state[COHERENCE] == 0``) every pair is examined. Sets the
    state's counts (nothing kept, nothing unresolved yet).
    """
    levers, measured_at, slack = coherence
    state[KEPT_COUNT] = 0
    state[UNRESOLVED] = 0
    state[CANDIDATES] = 0
    if state[COHERENCE]:
        live = moved_pairs(q, measured_at, levers, slack, parameters[COHERENCE_MARGIN])
        state[EXAMINED] = live.shape[0]
        if live.shape[0] == 0:  # every pair still beyond the influence distance
            return 0
        for k in live:
            measured_at[k] = q
    else:
        live = np.arange(slack.shape[0])
        state[EXAMINED] = live.shape[0]
    local, parents, placements = geometries
    place_geometries(joint_placements, local, parents, placements)
    centres, half_extents, reach = bounds
    found = broad_phase(placements, centres, half_extents, pairs[0], pairs[1], reach, live, slack)
    count = found.shape[0]
    candidates[:count] = found
    state[CANDIDATES] = count
    return count


@njit(cache=True)
def keep_pairs(
    table: Matrix,
    candidates: Indices,
    margins: Vector,
    slack: Vector,
    rows_of: tuple[Matrix, NDArray[np.bool_], Indices, Indices],
    kept: tuple[Indices, Matrix, Matrix, Indices],
    state: Indices,
    parameters: Vector,
) -> int:
    """The second half of an update: from coal's ``table`` (c, 10) of the candidates
    ``candidates[:c]`` (``c = state[CANDIDATES]``), the kept pairs; returns how many.

    A candidate whose distance is not above ``-parameters[FAILED_DEPTH]`` (coal's EPA failed,
    or NaN) is unresolved and forgets its slack; the others' slack (P,) becomes their distance
    less their margin (``margins`` (P,)) less ``d_i``. Those within ``d_i`` are taken closest
    first (then in pair order) and kept while they have a damper row (:func:`damper_row`; one
    without is unresolved), at most ``state[MAX_ROWS]``. ``rows_of``: the joints' ``WORLD``
    Jacobian (6, nv), their supports (njoints, nv) and each pair's parent joints (P,) twice.
    ``kept``: the kept pairs' indices (R,), values (R, 11) (:data:`KEPT_COLUMNS`), rows
    (R, nv), and the unresolved pairs (P,): candidates whose depth failed, in candidate order,
    then pairs without a row, closest first.
    """
    count = state[CANDIDATES]
    influence = parameters[INFLUENCE]
    jacobian, support, joint_first, joint_second = rows_of
    kept_pairs, values, rows, unresolved = kept
    order = np.empty(count, np.int64)  # table rows within the influence distance
    shifted = np.empty(count)
    found = 0
    failed = 0
    for r in range(count):
        k = candidates[r]
        gap = table[r, 0]
        if not gap > -parameters[FAILED_DEPTH]:  # also NaN
            unresolved[failed] = k
            failed += 1
            slack[k] = -math.inf
            continue
        distance = gap - margins[k]  # the distance the bound sees
        slack[k] = distance - influence
        if distance < influence:
            # insertion by (distance, pair): the candidates are few
            place = found
            while place > 0 and (
                shifted[place - 1] > distance
                or (shifted[place - 1] == distance and candidates[order[place - 1]] > k)
            ):
                shifted[place] = shifted[place - 1]
                order[place] = order[place - 1]
                place -= 1
            shifted[place] = distance
            order[place] = r
            found += 1
    kept_count = 0
    for f in range(found):
        if kept_count == state[MAX_ROWS]:
            break
        r = order[f]
        k = candidates[r]
        row = values[kept_count]
        if damper_row(
            table[r], jacobian, support, joint_first[k], joint_second[k],
            parameters[NORMAL_FROM_POINTS], rows[kept_count], row[NORMAL : NORMAL + 3],
        ):  # fmt: skip
            kept_pairs[kept_count] = k
            row[:NORMAL] = table[r, :NORMAL]
            row[SHIFTED] = table[r, 0] - margins[k]
            kept_count += 1
        else:  # no witness points, or no normal
            unresolved[failed] = k
            failed += 1
    state[KEPT_COUNT] = kept_count
    state[UNRESOLVED] = failed
    return kept_count


@njit(cache=True)
def damper_bounds(values: Matrix, count: int, parameters: Vector, dt: float, out: Vector) -> None:
    """The bounds ``rate (d - m - d_s)`` (m/s) of the first ``count`` kept pairs (``values``,
    :data:`KEPT_COLUMNS`) into ``out``, ``rate = min(xi / (d_i - d_s), 1 / dt)`` (1/s)."""
    safety = parameters[SAFETY]
    rate = min(parameters[XI] / (parameters[INFLUENCE] - safety), 1.0 / dt)
    for r in range(count):
        out[r] = rate * (values[r, SHIFTED] - safety)
