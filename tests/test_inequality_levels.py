"""Inequality rows in the strict hierarchy (wbc/solver/lexicographic.py with (A, b, C, d) levels),
against an independent reference: the literal slack formulation solved level by level by an
interior-point solver (Clarabel through qpsolvers)."""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers

from wbc import LevelStatus, solve_lexicographic

N = 8
#: How far the reference may leave the higher levels' optima (their literal constraints).
RELAX = 1e-10


def objective(level, x):
    """Level k's objective ``||A x - b||^2 + ||max(C x - d, 0)||^2``."""
    A, b, C, d = level
    return float(np.sum((A @ x - b) ** 2) + np.sum(np.maximum(C @ x - d, 0.0) ** 2))


def reference(levels, lower, upper):
    """Each level's optimal objective by the slack formulation (variables ``y`` and ``w``).

    The higher levels' equalities are kept by searching ``x = x_prev + N y`` with ``N`` a basis of
    their null space (numpy's SVD), their inequality rows ``C_i x <= d_i + w_i*`` as rows (within
    RELAX), the level's own rows as ``C_k x - w <= d_k``; each level solved by Clarabel (an
    interior-point method; quadprog, a dual active-set method, if Clarabel stops short).
    """
    n = lower.shape[0]
    equalities = np.zeros((0, n))
    held_C = np.zeros((0, n))
    held_d = np.zeros(0)
    optima = []
    x = np.clip(np.zeros(n), lower, upper)
    for A, b, C, d in levels:
        if equalities.shape[0]:
            _, s, vh = np.linalg.svd(equalities)
            rank = int(np.sum(s > 1e-9 * s[0]))
            basis = vh[rank:].T
        else:
            basis = np.eye(n)
        r, q = basis.shape[1], C.shape[0]
        M = A @ basis
        P = np.zeros((r + q, r + q))
        P[:r, :r] = 2.0 * M.T @ M + 1e-10 * np.eye(r)
        P[r:, r:] = 2.0 * np.eye(q)
        c = np.zeros(r + q)
        c[:r] = -2.0 * M.T @ (b - A @ x)
        G = np.vstack([
            np.hstack([C @ basis, -np.eye(q)]),
            np.hstack([held_C @ basis, np.zeros((held_C.shape[0], q))]),
            np.hstack([basis, np.zeros((n, q))]),
            np.hstack([-basis, np.zeros((n, q))]),
        ])  # fmt: skip
        keep = np.concatenate([held_d - held_C @ x, upper - x, x - lower])  # >= 0 up to RELAX
        h = np.concatenate([d - C @ x, np.maximum(keep + RELAX, 0.0)])
        solution = qpsolvers.solve_problem(
            qpsolvers.Problem(P, c, G, h), solver="clarabel", tol_gap_abs=1e-11,
            tol_gap_rel=1e-11, tol_feas=1e-11, max_iter=400,
        )  # fmt: skip
        # Clarabel's "almost solved" (its reduced accuracy, ~1e-8) is accurate enough here; where
        # it stalls on a degenerate level, quadprog (a dual active-set method) decides
        if str(solution.extras.get("status")) in ("Solved", "AlmostSolved"):
            y = solution.x
        else:
            y = qpsolvers.solve_qp(P + 1e-9 * np.eye(r + q), c, G, h, solver="quadprog")
        assert y is not None, "the reference found no solution"
        x = x + basis @ y[:r]
        optima.append(objective((A, b, C, d), x))
        equalities = np.vstack([equalities, A])
        held_C = np.vstack([held_C, C])
        held_d = np.concatenate([held_d, np.maximum(d, C @ x)])
    return optima


def random_level(rng, rows, inequalities, rank=None):
    A = rng.normal(size=(rows, N))
    if rank is not None and rows:
        A = rng.normal(size=(rows, rank)) @ rng.normal(size=(rank, N))
    C = rng.normal(size=(inequalities, N))
    return A, rng.normal(size=rows) * 2.0, C, rng.normal(size=inequalities) - 0.5


def random_problem(rng, kind):
    if kind == "inequality-top":  # only inequalities on top, then equalities
        return [random_level(rng, 0, 4), random_level(rng, 3, 0), random_level(rng, N, 0)]
    if kind == "infeasible-top":  # inequality rows that the box cannot meet
        top = random_level(rng, 0, 3)
        top = (top[0], top[1], top[2], top[3] - 20.0)
        return [top, random_level(rng, 2, 1), random_level(rng, N, 0)]
    if kind == "rank-deficient":
        return [
            random_level(rng, 4, 0, rank=2),
            random_level(rng, 3, 2, rank=1),
            random_level(rng, N, 1),
        ]
    # mixed: each level's inequalities conflict with its equalities
    first = random_level(rng, 2, 2)
    first = (
        first[0],
        first[1],
        np.vstack([first[0][0], -first[0][1]]),
        np.array([first[1][0] - 1.0, -first[1][1] - 1.0]),
    )
    return [first, random_level(rng, 3, 3), random_level(rng, N, 2)]


KINDS = ["inequality-top", "infeasible-top", "rank-deficient", "mixed"]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", range(30), ids=lambda seed: f"seed-{seed}")
def test_lexicographically_optimal_against_the_slack_reference(kind, seed):
    rng = np.random.default_rng(1000 + seed)
    levels = random_problem(rng, kind)
    bound = rng.uniform(0.3, 2.0, size=N)
    lower, upper = -bound, bound
    result = solve_lexicographic(levels, lower, upper)
    assert result.solved, result.status
    assert np.all(result.x >= lower - 1e-9) and np.all(result.x <= upper + 1e-9)
    expected = reference(levels, lower, upper)
    for index, (level, optimum) in enumerate(zip(levels, expected, strict=True)):
        achieved = objective(level, result.x)
        assert achieved <= optimum + 1e-6 * max(1.0, optimum), (index, achieved, optimum)
        assert achieved >= optimum - 1e-6 * max(1.0, optimum), (index, achieved, optimum)
        A, b, C, d = level
        assert result.levels[index].residual == pytest.approx(
            np.linalg.norm(A @ result.x - b), abs=1e-12
        )
        violation = np.linalg.norm(np.maximum(C @ result.x - d, 0.0))
        assert result.levels[index].violation == pytest.approx(violation, abs=1e-12)


def sharp_vertex_problem(rng):
    """A top level of two rows whose half-spaces leave a thin wedge (angle 1e-4 to 1e-1 rad)
    through a point inside the box, then a mixed level and a posture-like level."""
    normal = rng.normal(size=N)
    normal /= np.linalg.norm(normal)
    side = rng.normal(size=N)
    side -= (side @ normal) * normal
    side /= np.linalg.norm(side)
    angle = 10.0 ** rng.uniform(-4.0, -1.0)
    rows = np.vstack([normal + angle * side, -normal + angle * side])
    top = (np.zeros((0, N)), np.zeros(0), rows, rows @ (rng.normal(size=N) * 0.2))
    return [top, random_level(rng, 3, 2), random_level(rng, N, 1)]


@pytest.mark.parametrize("seed", range(12), ids=lambda seed: f"seed-{seed}")
def test_a_thin_wedge_is_never_lexicographically_worse_than_the_reference(seed):
    """Where the top level leaves a thin feasible set, each level that reports solved is, at the
    first level whose objective differs from the reference's by more than 1e-6 (relative), the
    better one: never worse first. (It may be better below: the Tikhonov term leaves the top
    level ~rho |x| / angle outside the wedge, ~1e-6, an objective of ~1e-12, and the lower levels
    gain from that sliver; see bench/NOTES.md, step 17.)"""
    rng = np.random.default_rng(3000 + seed)
    levels = sharp_vertex_problem(rng)
    bound = rng.uniform(0.3, 2.0, size=N)
    result = solve_lexicographic(levels, -bound, bound)
    assert result.solved, result.status
    expected = reference(levels, -bound, bound)
    for level, optimum in zip(levels, expected, strict=True):
        achieved = objective(level, result.x)
        if abs(achieved - optimum) > 1e-6 * max(1.0, optimum):
            assert achieved < optimum, (achieved, optimum)
            break
    top = levels[0]
    assert np.max(top[2] @ result.x - top[3]) < 1e-5  # the sliver stays a sliver


@pytest.mark.parametrize("seed", range(20), ids=lambda seed: f"seed-{seed}")
def test_a_lower_level_never_changes_a_higher_levels_objective(seed):
    rng = np.random.default_rng(2000 + seed)
    levels = random_problem(rng, KINDS[seed % len(KINDS)])
    lower, upper = -np.ones(N), np.ones(N)
    for depth in range(1, len(levels)):
        short = solve_lexicographic(levels[:depth], lower, upper)
        full = solve_lexicographic(levels, lower, upper)
        for index in range(depth):
            before = objective(levels[index], short.x)
            after = objective(levels[index], full.x)
            assert after <= before + 1e-7 * max(1.0, before)


def test_an_inequality_level_met_where_it_stands_needs_no_qp():
    levels = [
        (np.zeros((0, 2)), np.zeros(0), np.array([[1.0, 1.0]]), np.array([0.5])),
        (np.eye(2), np.array([0.1, 0.1])),
    ]
    result = solve_lexicographic(levels, -np.ones(2), np.ones(2))
    assert result.statuses == (LevelStatus.SOLVED_INTERIOR, LevelStatus.SOLVED_INTERIOR)
    np.testing.assert_allclose(result.x, [0.1, 0.1], atol=1e-8)


def test_an_unmeetable_top_level_is_met_as_closely_as_possible():
    # x0 <= -10 inside the box [-1, 1]: the closest is x0 = -1, and the posture keeps x1
    levels = [
        (np.zeros((0, 2)), np.zeros(0), np.array([[1.0, 0.0]]), np.array([-10.0])),
        (np.eye(2), np.array([0.5, 0.5])),
    ]
    result = solve_lexicographic(levels, -np.ones(2), np.ones(2))
    assert result.solved
    np.testing.assert_allclose(result.x, [-1.0, 0.5], atol=1e-7)
    assert result.violations[0] == pytest.approx(9.0, abs=1e-7)


@pytest.mark.parametrize(
    ("level", "message"),
    [
        ((np.eye(2), np.zeros(2), np.eye(2)), "(A, b) or (A, b, C, d)"),
        ((np.eye(2), np.zeros(2), np.eye(3), np.zeros(3)), "C of level 0"),
        ((np.eye(2), np.zeros(2), np.eye(2), np.zeros(3)), "d of level 0"),
        ((np.eye(2), np.zeros(2), np.eye(2), np.array([np.nan, 0.0])), "d of level 0"),
        ((np.eye(2), np.zeros(2), np.eye(2), np.array([-np.inf, 0.0])), "d of level 0"),
    ],
    ids=["three-items", "C-columns", "d-shape", "d-nan", "d-minus-inf"],
)
def test_malformed_inequality_levels_are_refused(level, message):
    from wbc import InvalidArgumentError

    with pytest.raises(InvalidArgumentError, match=message.replace("(", r"\(").replace(")", r"\)")):
        solve_lexicographic([level], -np.ones(2), np.ones(2))


def _null_space(E, n):
    if E.shape[0] == 0:
        return np.eye(n)
    _, s, vh = np.linalg.svd(E)
    return vh[int(np.sum(s > 1e-12 * s[0])) :].T


def _least_squares_on(A, b, E, e, n):
    """A minimiser of ``||A x - b||`` on ``E x = e`` (numpy's least squares, no QP) and the
    directions it may still move along without changing ``A x``."""
    x0 = np.linalg.lstsq(E, e, rcond=None)[0] if E.shape[0] else np.zeros(n)
    Z = _null_space(E, n)
    x = x0 + Z @ np.linalg.lstsq(A @ Z, b - A @ x0, rcond=None)[0]
    return x, Z @ _null_space(A @ Z, Z.shape[1])


def slab_reference(levels, c, low, high):
    """Each equality level's optimum on the slab ``low <= c x <= high`` (no box), by its KKT
    cases: the slab's rows inactive (the minimisers, moved into the slab along the directions
    that keep ``A x``, when they reach it) or one of them active (an equality-constrained least
    squares); the best case is the level's optimum, and its ``A x`` is kept below."""
    n = c.shape[0]
    E, e, optima = np.zeros((0, n)), np.zeros(0), []
    for A, b in levels:
        x, free = _least_squares_on(A, b, E, e, n)
        along, value = c @ free, c @ x
        cases = [_least_squares_on(A, b, np.vstack([E, c]), np.append(e, side), n)[0]
                 for side in (low, high)]  # fmt: skip
        if low <= value <= high or np.linalg.norm(along) > 1e-9:
            shift = min(max(value, low), high) - value
            cases.append(x if shift == 0.0 else x + free @ (along * shift / (along @ along)))
        objectives = [float(np.sum((A @ case - b) ** 2)) for case in cases]
        best = cases[int(np.argmin(objectives))]
        optima.append(min(objectives))
        E, e = np.vstack([E, A]), np.append(e, A @ best)
    return optima


@pytest.mark.parametrize("seed", range(40), ids=lambda seed: f"seed-{seed}")
def test_a_sliver_of_a_feasible_set_is_kept_and_the_lower_levels_are_optimal_on_it(seed):
    """Level 0: two inequality rows leaving a slab 1e-8 thick away from x = 0; three equality
    levels below (3 + 3 rows, then a posture: 1 free direction left along the slab). wbc stays
    inside the slab to a fraction of its thickness, and at the first level whose objective
    differs from the KKT reference's (on the slab widened to where wbc ends) by more than 1e-6
    (relative), wbc is the better one: lexicographically optimal to 1e-6."""
    rng = np.random.default_rng(seed)
    c = rng.normal(size=N)
    c /= np.linalg.norm(c)
    high = rng.uniform(0.5, 1.5) * rng.choice([-1.0, 1.0])
    low = high - 1e-8
    lower_levels = [(rng.normal(size=(3, N)), 3.0 * rng.normal(size=3)),
                    (rng.normal(size=(3, N)), 3.0 * rng.normal(size=3)),
                    (np.eye(N), rng.normal(size=N))]  # fmt: skip
    top = (np.zeros((0, N)), np.zeros(0), np.vstack([c, -c]), np.array([high, -low]))
    result = solve_lexicographic([top, *lower_levels], -1e4 * np.ones(N), 1e4 * np.ones(N))
    assert result.solved
    along = float(c @ result.x)
    assert low - 5e-9 <= along <= high + 5e-9  # measured: at most 3.0e-9 outside
    optima = slab_reference(lower_levels, c, min(low, along), max(high, along))
    for (A, b), optimum in zip(lower_levels, optima, strict=True):
        difference = (float(np.sum((A @ result.x - b) ** 2)) - optimum) / (1.0 + optimum)
        if abs(difference) > 1e-6:
            assert difference < 0.0, (optima, difference)
            break


#: Draws beyond the 30 seeds above (seeds 30-99 of each kind) where wbc and the reference differ
#: by more than 1e-6 at some level: in each, wbc's higher level ends a second-order sliver from
#: its optimum (its objective within 1e-11), and the levels below gain from it.
SLIVER_CASES = [("inequality-top", 57, 1), ("rank-deficient", 33, 1), ("mixed", 80, 2)]


@pytest.mark.parametrize(("kind", "seed", "gaining"), SLIVER_CASES, ids=lambda v: str(v))
def test_where_wbc_differs_from_the_reference_a_higher_level_left_a_second_order_sliver(
    kind, seed, gaining
):
    """The level's Tikhonov term ``rho ||x||^2`` (rho ~1e-9 of the level's size) moves its
    solution by O(rho) off the exact optimum; the level's objective changes only to second order
    (<= 1e-11 here), but the levels below may use the O(rho) freedom (1e-6 to 6e-4 here). wbc is
    then lexicographically better than the reference at the first level that differs by 1e-6,
    and worse only by that second-order amount above it: a degenerate tie, not a wrong active
    set (see the next test; bench/NOTES.md, step 17, the sharp vertex)."""
    rng = np.random.default_rng(1000 + seed)
    levels = random_problem(rng, kind)
    bound = rng.uniform(0.3, 2.0, size=N)
    result = solve_lexicographic(levels, -bound, bound)
    expected = reference(levels, -bound, bound)
    differences = [
        objective(level, result.x) - optimum
        for level, optimum in zip(levels, expected, strict=True)
    ]
    assert all(abs(d) <= 1e-11 for d in differences[:gaining]), differences
    assert differences[gaining] < -1e-6 * max(1.0, expected[gaining]), differences


def test_on_its_own_face_the_exact_step_meets_the_reference():
    """rank-deficient seed 33: level 0 (4 equality rows of rank 2, 6 of 8 variables on the box)
    ends 2e-6 off the reference's A x (its objective 4e-12 above); the unregularised least
    squares on wbc's own final face (the box rows it holds) meets the reference's optimum: the
    active set is right, the gap is the Tikhonov term. (The fix, in wbc/solver: one exact step
    on a level's final face before it is handed down.)"""
    rng = np.random.default_rng(1000 + 33)
    levels = random_problem(rng, "rank-deficient")
    bound = rng.uniform(0.3, 2.0, size=N)
    top = levels[0]
    x = solve_lexicographic(levels[:1], -bound, bound).x
    optimum = reference(levels[:1], -bound, bound)[0]
    assert 1e-13 < objective(top, x) - optimum < 1e-10
    free = np.abs(np.abs(x) - bound) > 1e-9
    A, b = top[0], top[1]
    exact = x.copy()
    exact[free] = np.linalg.lstsq(A[:, free], b - A[:, ~free] @ x[~free], rcond=None)[0]
    assert np.all(np.abs(exact) <= bound)
    assert abs(objective(top, exact) - optimum) < 1e-13
