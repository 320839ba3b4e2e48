"""The controller's tick with the collision constraint inside its compiled call
(wbc/constraints/tick.py): the tick's rows equal the constraint's own update's, tick by tick,
whether coal was asked (two calls) or not (one), and the constraint reports the tick's pairs."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.act.setter import BallSetter, SetterSettings
from robots import load_dual_panda, setter_collision_avoidance
from robots.collision import setter_collision_model, setter_pairs
from tests.helpers import random_configuration
from wbc import Configuration, Controller, PostureTask
from wbc.constraints import CollisionAvoidance
from wbc.constraints.tick import CollisionRows, compiled_collision


@pytest.fixture(scope="module")
def setter():
    return BallSetter(load_dual_panda(), SetterSettings(), gravity=9.81)


def _wide(robot):
    """The setter's pairs with a 30 cm influence distance: rows on most ticks."""
    collision = setter_collision_model(robot)
    return CollisionAvoidance(robot.model, collision, setter_pairs(collision), 0.01, 0.3)


def test_the_ticks_rows_are_the_constraints_own(setter):
    robot = setter.robot
    config, shadow = Configuration(robot.model, setter.config.q), Configuration(robot.model)
    constraint, twin = _wide(robot), _wide(robot)  # twin: updated on its own
    posture = PostureTask(config, gain=2.0)
    posture.set_target(random_configuration(robot, np.random.default_rng(4)))
    controller = Controller(config, [constraint, posture])
    assert isinstance(controller._assembly.collision, CollisionRows)
    rows_seen = 0
    for tick in range(150):
        result = controller.compute_velocity(config, 0.002)
        shadow.update(config.q)
        C, d = twin.compute_inequalities(shadow, 0.002)
        level_C, level_d = result.problem.inequalities(0)
        np.testing.assert_array_equal(level_C, C, f"tick {tick}")
        np.testing.assert_array_equal(level_d, d, f"tick {tick}")
        assert constraint.pairs_examined == twin.pairs_examined
        assert constraint.unresolved_pairs == twin.unresolved_pairs
        assert [p.distance for p in constraint.pair_distances(config)] == [
            p.distance for p in twin.pair_distances(shadow)
        ]
        rows_seen += C.shape[0]
        config.update(config.integrate(result.q_dot, 0.002))
    assert rows_seen > 0  # quiet ticks: tests/test_bench_dispatches.py and the episodes


def test_an_update_already_made_at_the_revision_is_not_repeated(setter):
    config, controller, constraint = setter.config, setter.controller, setter.avoidance
    before = constraint.pair_distances(config)  # the constraint's own update, this revision
    result = controller.compute_velocity(config, 0.002)
    assert constraint.pair_distances(config) == before or [
        p.distance for p in constraint.pair_distances(config)
    ] == [p.distance for p in before]
    assert result.problem.inequalities(0)[0].shape[0] == len(before)


class OwnRows(CollisionAvoidance):
    def compute_inequalities(self, config, dt):
        return super().compute_inequalities(config, dt)


def test_a_subclass_with_its_own_rows_or_two_constraints_stay_pythons(setter):
    robot = setter.robot
    config = Configuration(robot.model)
    plain = setter_collision_avoidance(robot)
    names = ("top", "posture")
    assert compiled_collision(((plain,), ()), (0, 14), names) is not None
    assert compiled_collision(((plain,), (plain,)), (0, 14), names) is None
    own = OwnRows(robot.model, plain.geometry_model, max_pairs=3)
    assert compiled_collision(((own,), ()), (0, 14), names) is None
    controller = Controller(config, [own, PostureTask(config)])
    assert controller._assembly.collision is None
    controller.compute_velocity(config, 0.002)
