"""The episode loop drives any World: the log records what the world reports."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.ball import BallState, BallWorld
from experiments.setter.episode import run_episode
from experiments.setter.errors import ScenarioError
from experiments.setter.scenarios import make_throw
from experiments.setter.setter import SetterSettings
from experiments.setter.world import Impact, KinematicWorld, WorldStep

DT = 0.002


class RecordingWorld:
    """A world in plain Python: the kinematic world, plus a per-tick signal and a record of the
    commands it received and the impacts it reported."""

    def __init__(self, robot, ball_world: BallWorld) -> None:
        self.inner = KinematicWorld(robot, ball_world, DT)
        self.dt = DT
        self.commands: list[np.ndarray] = []
        self.impacts: list[Impact] = []

    def reset(self, q: np.ndarray, ball: BallState) -> None:
        self.inner.reset(q, ball)

    def joint_positions(self) -> np.ndarray:
        return self.inner.joint_positions()

    def desired_positions(self) -> np.ndarray:
        return self.inner.desired_positions()

    def ball(self) -> BallState:
        return self.inner.ball()

    def step(self, t: float, q_dot: np.ndarray) -> WorldStep:
        self.commands.append(np.array(q_dot))
        step = self.inner.step(t, q_dot)
        self.impacts.extend(step.impacts)
        effort = np.full(3, float(len(self.commands)))
        return WorldStep(step.impacts, {"effort": effort})


@pytest.fixture(scope="module")
def recorded(dual_panda):
    world = RecordingWorld(dual_panda, BallWorld())
    log = run_episode(dual_panda, make_throw("report"), duration=1.6, simulator=world)
    return world, log


def test_every_command_goes_through_the_world_braking_included(recorded):
    world, log = recorded
    assert log.ticks == 800 and log.braking_ticks >= 1
    assert len(world.commands) == log.ticks + log.braking_ticks
    np.testing.assert_array_equal(np.array(world.commands), log.arrays["q_dot"])
    assert not np.any(world.commands[-1])  # the motion ends at rest


def test_the_log_records_the_world_s_impacts_and_signals(recorded):
    world, log = recorded
    assert len(world.impacts) == 1  # the report throw meets the paddle at t ~ 1.41 s
    entry, impact = log.impacts[0], world.impacts[0]
    assert entry["t"] == impact.t
    assert entry["velocity_after"] == impact.velocity_after.tolist()
    assert entry["paddle_velocity"] == impact.paddle_velocity.tolist()
    effort = log.arrays["effort"]
    assert effort.shape == (log.ticks + log.braking_ticks, 3)
    np.testing.assert_array_equal(effort[:, 0], np.arange(1, effort.shape[0] + 1))


def test_a_world_with_another_period_is_refused(dual_panda):
    world = KinematicWorld(dual_panda, BallWorld(), 0.001)
    with pytest.raises(ScenarioError, match="period"):
        run_episode(
            dual_panda, make_throw("report"), SetterSettings(), duration=0.1, simulator=world
        )


class LateWorld(RecordingWorld):
    """A world whose robots keep their own time (``robot_time``, as a real pair's): every third
    step the setter is late, and the robots' clock has moved on by three periods."""

    def __init__(self, robot, ball_world: BallWorld) -> None:
        super().__init__(robot, ball_world)
        self.clock = 0.0

    def robot_time(self) -> float:
        return self.clock

    def step(self, t: float, q_dot: np.ndarray) -> WorldStep:
        self.clock += DT * (3 if len(self.commands) % 3 == 2 else 1)
        return super().step(t, q_dot)


def test_a_world_with_its_own_clock_sets_each_tick_s_time_and_the_episode_s_end(dual_panda):
    world = LateWorld(dual_panda, BallWorld())
    log = run_episode(dual_panda, make_throw("report"), duration=0.5, simulator=world)
    t = log.arrays["t"][~log.arrays["braking"]]
    steps = np.round(np.diff(t) / DT).astype(int)
    assert set(steps.tolist()) == {1, 3}  # late ticks skip the periods the robots played
    assert t[-1] < 0.5 <= t[-1] + DT * steps.max() and log.ticks < 250
