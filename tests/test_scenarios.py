"""Tests of the named and random throws."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.scenarios import DEFAULT_AIM_CENTER, make_throw
from experiments.setter.plan.planner import plan_impact


def test_named_throws_are_the_original_programs():
    report = make_throw("report")
    np.testing.assert_allclose(report.p0, [1.5, 0.0, 1.5])
    np.testing.assert_allclose(report.v0, [-1.0, 0.0, 0.85])
    np.testing.assert_allclose(make_throw("singular").v0, [-0.55, 0.0, 0.85])


@pytest.mark.parametrize("gravity", [1.0, 9.81])
def test_random_throws_are_seeded_and_pass_near_the_paddle(gravity):
    first = make_throw("random", gravity, seed=3)
    again = make_throw("random", gravity, seed=3)
    np.testing.assert_array_equal(first.v0, again.v0)
    assert not np.allclose(first.v0, make_throw("random", gravity, seed=4).v0)
    rng_seeds = range(50)
    for seed in rng_seeds:
        throw = make_throw("random", gravity, seed=seed)
        plan = plan_impact(_state(throw), np.array(DEFAULT_AIM_CENTER), gravity)
        assert plan is not None
        assert np.linalg.norm(plan.point - np.array(DEFAULT_AIM_CENTER)) < 0.35


def _state(throw):
    from experiments.setter.physics.ball import BallState

    return BallState(throw.p0, throw.v0)


def test_unknown_scenario_lists_valid_ones():
    with pytest.raises(ScenarioError, match="report, singular, edge, random"):
        make_throw("nope")
