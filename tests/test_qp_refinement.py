"""Tests of the exact refinements of a QP answer (wbc/solver/qp_refinement.py)."""

from __future__ import annotations

import numpy as np

from tests.helpers import exact_qp_solution as _exact
from tests.helpers import random_qp as _random_qp
from wbc.solver.qp_refinement import interior_minimiser, polish_solution


def test_polish_recovers_the_exact_optimum_from_a_rough_answer(rng):
    """ProxQP alone (eps_abs 1e-9: x off by up to ~1e-7 here), then the polish: exact to ~1e-15.

    (From ProxQP's default 1e-5 the polish usually declines: the rough point's objective is
    then below the optimum's by more than its 1e-9 tolerance, as it is slightly infeasible.)
    """
    from wbc.solver.backends import ProxQPBackend

    rough_solver = ProxQPBackend(polish=False)
    polished_count = 0
    for slot in range(40):
        H, g, C, lower, upper = _random_qp(rng)
        exact = _exact(H, g, C, lower, upper)
        rough = rough_solver.solve(slot, H, g, C, lower, upper, None, None)
        assert rough.solved and rough.duals is not None
        if not np.abs(rough.duals).max() > 1e-3:
            continue  # no active bound: nothing to polish
        polished = polish_solution(H, g, C, lower, upper, rough.z, rough.duals)
        assert polished is not None
        assert np.abs(polished - exact).max() <= 1e-12
        polished_count += 1
    assert polished_count >= 10


def test_polish_rejects_a_wrong_active_set(rng):
    """Pinning an inactive row to its bound raises the objective: the QP's answer is kept."""
    H, g = np.eye(2), np.array([-0.2, -0.3])  # optimum (0.2, 0.3), inside the box
    C = np.eye(2)
    lower, upper = -np.ones(2), np.ones(2)
    z = np.array([0.2, 0.3])
    assert polish_solution(H, g, C, lower, upper, z, np.array([1.0, 0.0])) is None


def test_interior_minimiser_is_the_unconstrained_optimum_when_feasible(rng):
    H, g, C, lower, upper = _random_qp(rng)
    small_g = 1e-3 * g
    z = interior_minimiser(H, small_g, C, lower, upper, 1e-9)
    assert z is not None
    np.testing.assert_allclose(H @ z, -small_g, atol=1e-12)


def test_interior_minimiser_declines_infeasible_indefinite_or_nan(rng):
    H, g, C, lower, upper = _random_qp(rng)
    assert interior_minimiser(H, 1e4 * g, C, lower, upper, 1e-9) is None  # a bound is in the way
    assert interior_minimiser(-H, g, C, lower, upper, 1e-9) is None  # not positive definite
    assert interior_minimiser(H, np.full_like(g, np.nan), C, lower, upper, 1e-9) is None
