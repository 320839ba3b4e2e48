"""throw_problem: implausible throws are refused with what is possible; the setter's throws pass."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import SCENARIOS, Throw, make_throw
from experiments.setter.plan.plausible import MAX_APEX_ABOVE_TABLE, MAX_THROW_SPEED, throw_problem


@pytest.mark.parametrize("gravity", [1.0, 9.81])
@pytest.mark.parametrize("seed", range(20))
def test_random_throws_are_plausible(gravity, seed):
    throw = make_throw("random", gravity, seed)
    assert throw_problem(throw, BallWorld(gravity=gravity)) is None, throw.as_dict()


@pytest.mark.parametrize("scenario", [s for s in SCENARIOS if s != "random"])
def test_named_throws_are_plausible(scenario):
    assert throw_problem(make_throw(scenario), BallWorld()) is None


@pytest.mark.parametrize(
    ("v0", "needle"),
    [
        ((0.0, 0.0, 1e9), "speed 1e+09 m/s"),
        ((0.0, 0.0, MAX_THROW_SPEED * 1.001), "speed"),
        ((0.0, 0.0, 3.0), "rises to z = 6"),  # 1.5 + 9 / 2 m at g = 1: 5 m above the table
    ],
)
def test_implausible_throws_say_what_is_possible(v0, needle):
    problem = throw_problem(Throw(np.array([1.5, 0.0, 1.5]), np.array(v0)), BallWorld())
    assert problem is not None and needle in problem, problem
    assert f"<= {MAX_THROW_SPEED:g} m/s" in problem and "\n" not in problem


def test_the_apex_bound_is_met_exactly():
    """A throw rising to the bound passes; one a hair higher does not."""
    world = BallWorld(gravity=1.0)
    rise = world.table_top + MAX_APEX_ABOVE_TABLE - 1.5
    v_top = np.sqrt(2.0 * rise)
    assert throw_problem(Throw([1.5, 0, 1.5], [0, 0, v_top * (1 - 1e-9)]), world) is None
    assert "rises" in (throw_problem(Throw([1.5, 0, 1.5], [0, 0, v_top * 1.001]), world) or "")


@pytest.mark.parametrize("p0", [(1.5, 0.0, 0.5), (1.5, 0.0, 1.0), (9.0, 0.0, 1.5)])
def test_a_start_under_the_table_top_or_out_of_the_room_is_refused(p0):
    problem = throw_problem(Throw(np.array(p0), np.zeros(3)), BallWorld())
    assert problem is not None and "starts at" in problem
