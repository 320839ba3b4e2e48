"""Collision avoidance inside the strict hierarchy on the dual Panda: targets that pull the arms
into each other never bring a listed pair closer than the safety distance, beyond O(dt^2)."""

from __future__ import annotations

import numpy as np
import pytest

from robots import setter_collision_avoidance, setter_collision_model
from robots.collision import setter_pairs
from wbc import Configuration, Controller, PositionTask, PostureTask
from wbc.checks import min_pair_distances

DT = 0.002
TICKS = 500


@pytest.fixture(scope="module")
def collision_model(dual_panda):
    return setter_collision_model(dual_panda)


@pytest.mark.parametrize("seed", range(3), ids=lambda seed: f"seed-{seed}")
def test_arms_pulled_into_each_other_keep_the_safety_distance(dual_panda, collision_model, seed):
    rng = np.random.default_rng(seed)
    config = Configuration(dual_panda.model, dual_panda.q_home)
    avoidance = setter_collision_avoidance(dual_panda, collision_model)
    # both wrists (and elbows) to points near the middle plane y = 0, where the arms meet
    tasks = []
    for frame in ("left_panda_link7", "right_panda_link7", "left_panda_link4", "right_panda_link4"):
        task = PositionTask(config, frame, gain=5.0, name=frame)
        target = task.compute_position(config)
        target[1] = rng.uniform(-0.05, 0.05)
        target[0] += rng.uniform(-0.1, 0.1)
        task.set_target(target)
        tasks.append(task)
    controller = Controller(config, [avoidance, tasks[:2], tasks[2:], PostureTask(config)])
    log = [np.array(config.q)]
    rows = 0
    for _ in range(TICKS):
        tick = controller.compute_velocity(config, DT)
        assert tick.solution.solved, tick.solution.status
        rows = max(rows, tick.problem.layout.inequality_counts[0])
        config.update(config.integrate(tick.q_dot, DT))
        log.append(np.array(config.q))
    assert rows > 0  # the pull brought pairs within the influence distance
    pairs = setter_pairs(collision_model)
    closest = min(min_pair_distances(dual_panda.model, collision_model, pairs, np.array(log[::5])),
                  key=lambda pair: pair.distance)  # fmt: skip
    assert closest.distance >= avoidance.safety_distance - 2e-4, closest
