"""wbc/tick_results.py: a tick's times read lazily from its solution, kept by pickle and copy."""

from __future__ import annotations

import copy
import pickle

import pytest

from tests.helpers import random_configuration
from wbc import Configuration, Controller, NormalTask, PositionTask, PostureTask, TickTimings
from wbc.exceptions import InvalidArgumentError

DT = 0.002


def test_tick_timings_read_the_levels_times_from_the_solution_when_asked(dual_panda, rng):
    """``TickTimings.solve_per_level`` is the solution's ``solve_times`` (read once, lazily);
    a pickled or copied tick keeps them; a timing cannot be rebound; equal timings compare
    equal."""
    config = Configuration(dual_panda.model, dual_panda.q_home)
    chain = dual_panda.make_closed_chain_task(config)
    normal = NormalTask(config, dual_panda.paddle_frame)
    position = PositionTask(config, dual_panda.paddle_frame)
    controller = Controller(config, [chain, normal, position, PostureTask(config)])
    config.update(random_configuration(dual_panda, rng, margin=0.0))
    position.set_target(rng.uniform((-0.5, -0.8, 1.0), (0.8, 0.8, 2.2)))
    timings = controller.compute_velocity(config, DT).timings
    expected = controller.compute_velocity(config, DT).solution.solve_times  # another tick's
    tick = controller.compute_velocity(config, DT)
    assert tick.timings.solve_per_level == tick.solution.solve_times
    assert len(tick.timings.solve_per_level) == 4 and len(expected) == 4
    assert tick.timings.solve >= sum(tick.timings.solve_per_level) * 0.999
    for clone in (pickle.loads(pickle.dumps(timings)), copy.deepcopy(timings)):
        assert clone == timings and hash(clone) == hash(timings)
        assert clone.solve_per_level == timings.solve_per_level
    assert timings != tick.timings
    with pytest.raises(AttributeError):
        timings.solve = 0.0  # type: ignore[misc]


def test_given_times_need_no_solution_and_none_is_refused():
    given = TickTimings(1e-6, 2e-6, (1e-6,))
    assert given.solve_per_level == (1e-6,) and "solve_per_level=(1e-06,)" in repr(given)
    assert given.assembly == 1e-6 and given.solve == 2e-6
    with pytest.raises(InvalidArgumentError, match="solve_per_level or the solution"):
        TickTimings(1e-6, 2e-6)
