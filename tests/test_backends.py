"""Tests of the per-level QP backends (wbc/solver/backends.py)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import exact_qp_solution as _exact
from tests.helpers import random_qp as _random_qp
from wbc import UnknownNameError
from wbc.solver.backends import ProxQPBackend, QpsolversBackend, make_backend


def test_proxqp_matches_an_exact_active_set_solver(rng):
    backend = ProxQPBackend()
    for slot in range(20):
        H, g, C, lower, upper = _random_qp(rng)
        outcome = backend.solve(slot % 3, H, g, C, lower, upper, None, None)
        assert outcome.solved, outcome.status
        np.testing.assert_allclose(outcome.z, _exact(H, g, C, lower, upper), atol=1e-8)


def test_interior_optimum_is_returned_without_iterations(rng):
    H, g, C, lower, upper = _random_qp(rng)
    outcome = ProxQPBackend().solve(0, H, 1e-3 * g, C, lower, upper, None, None)
    assert outcome.solved and outcome.interior and outcome.iterations == 0
    assert ProxQPBackend().accepts_closed_form
    assert not ProxQPBackend(polish=False).accepts_closed_form


def test_warm_start_gives_the_same_answer(rng):
    H, g, C, lower, upper = _random_qp(rng)
    backend = ProxQPBackend()
    first = backend.solve(0, H, g, C, lower, upper, None, None)
    again = backend.solve(0, H, g, C, lower, upper, first.z, first.duals)
    assert again.solved
    np.testing.assert_allclose(again.z, first.z, atol=1e-9)


def test_a_solver_exception_is_a_failed_outcome(rng):
    H, g, C, lower, upper = _random_qp(rng)
    outcome = ProxQPBackend().solve(0, H, g, C[:, :3], lower, upper, None, None)  # bad shapes
    assert not outcome.solved and outcome.status.startswith("exception")


def test_qpsolvers_backend_agrees_and_unknown_names_are_listed(rng):
    H, g, C, lower, upper = _random_qp(rng)
    outcome = make_backend("daqp").solve(0, H, g, C, lower, upper, None, None)
    assert isinstance(make_backend("daqp"), QpsolversBackend) and outcome.solved
    np.testing.assert_allclose(outcome.z, _exact(H, g, C, lower, upper), atol=1e-8)
    with pytest.raises(UnknownNameError, match="daqp"):
        make_backend("no-such-solver")
