"""The episode loop drives any World: the log records what the world reports; with a camera the
setter and its belief never read the world's contact data (impacts poisoned for their code) and
the rally still sets."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from experiments.setter.act import set_setter
from experiments.setter.act import setter as setter_module
from experiments.setter.act.set_setter import SetSetter
from experiments.setter.act.setter import SetterSettings
from experiments.setter.episode import run_episode
from experiments.setter.errors import EpisodeHaltedError, ScenarioError
from experiments.setter.physics.ball import BallState, BallWorld
from experiments.setter.physics.scenarios import make_throw
from experiments.setter.physics.world import Impact, KinematicWorld, WorldStep
from experiments.setter.plan.set_plan import SetGoal
from experiments.setter.rally_episode import RallyOptions, start_rally_episode
from experiments.setter.sense import belief as belief_module
from experiments.setter.sense import estimator, impact_finder, restitution
from experiments.setter.sense.ball_sensor import VirtualBallSensor
from experiments.setter.sense.impact_finder import FoundImpact
from experiments.setter.sense.sensing import CameraSettings
from experiments.setter.stats import TABLE_TOP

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


class SignalHaltError(EpisodeHaltedError):
    ending = "interrupted"


class HaltingWorld(RecordingWorld):
    """A world whose robots stop themselves in its ``halt_at``-th step (a real pair's arm
    abort, or a signal), raising ``halt``."""

    def __init__(self, robot, ball_world: BallWorld, halt_at: int, halt) -> None:
        super().__init__(robot, ball_world)
        self.halt_at, self.halt = halt_at, halt

    def step(self, t: float, q_dot: np.ndarray) -> WorldStep:
        if len(self.commands) == self.halt_at:
            raise self.halt
        return super().step(t, q_dot)


@pytest.mark.parametrize(
    ("halt", "ending"),
    [
        (EpisodeHaltedError("the right arm stopped"), "aborted"),
        (SignalHaltError("SIGINT"), "interrupted"),
    ],
)
def test_a_world_that_halts_mid_tick_ends_the_episode_with_its_log_and_no_braking(
    dual_panda, halt, ending
):
    world = HaltingWorld(dual_panda, BallWorld(), 300, halt)
    log = run_episode(dual_panda, make_throw("report"), duration=1.0, simulator=world)
    assert log.ended == ending
    assert log.ticks == 300 and log.braking_ticks == 0  # the halted tick is not a row
    np.testing.assert_array_equal(np.array(world.commands), log.arrays["q_dot"])
    assert log.summary()["ended"] == ending


#: The code of the setter and of its belief: none of it may read the world's contact data.
SETTER_FILES = {
    module.__file__
    for module in (setter_module, set_setter, belief_module, impact_finder, restitution, estimator)
}
#: The mismatch condition's camera (issue 38): 3 mm, 100 Hz, 20 ms late, 5% of frames dropped.
CAMERA = CameraSettings(0.003, 100.0, 0.02, 0.05)


class PoisonedImpact:
    """A world impact the log reads as the impact, and that raises (and is noted in ``reads``)
    when code of the setter or of its belief reads any of its fields."""

    def __init__(self, impact: Impact, reads: list[str]) -> None:
        self._impact, self._reads = impact, reads

    def __getattr__(self, name: str):  # only for the impact's fields
        frame = sys._getframe(1)
        while frame is not None:
            if frame.f_code.co_filename in SETTER_FILES:
                self._reads.append(f"{frame.f_code.co_name} read impact.{name}")
                raise AssertionError(self._reads[-1])
            frame = frame.f_back
        return getattr(self._impact, name)


class ContactHidingWorld(RecordingWorld):
    """The kinematic world whose impacts are poisoned (:class:`PoisonedImpact`)."""

    def __init__(self, robot, ball_world: BallWorld) -> None:
        super().__init__(robot, ball_world)
        self.reads: list[str] = []

    def step(self, t: float, q_dot: np.ndarray) -> WorldStep:
        step = self.inner.step(t, q_dot)
        poisoned = tuple(PoisonedImpact(impact, self.reads) for impact in step.impacts)
        self.impacts.extend(poisoned)  # type: ignore[arg-type]
        return WorldStep(poisoned, step.signals, step.reflex)  # type: ignore[arg-type]


def _rally_in_hiding(robot, monkeypatch, camera: CameraSettings | None, duration: float):
    """A rally in a :class:`ContactHidingWorld`, seen by ``camera`` through a ball sensor (None:
    exact sensing); the world and the impacts the setter was told of."""
    told: list[object] = []
    on_impact = SetSetter.on_impact
    monkeypatch.setattr(
        SetSetter, "on_impact", lambda self, impact: (told.append(impact), on_impact(self, impact))
    )
    world = ContactHidingWorld(robot, BallWorld(9.81, 0.8))
    sensor = None if camera is None else VirtualBallSensor(world.inner.ball, camera, seed=2)
    log = start_rally_episode(
        robot, make_throw("random", 9.81, 2), RallyOptions(SetGoal(height=0.6), camera, 2),
        SetterSettings(), BallWorld(9.81, 0.8), duration, stop_below=TABLE_TOP, simulator=world,
        sensor=sensor,
    ).finish()  # fmt: skip
    return world, log, told


def test_a_camera_setter_never_reads_the_world_s_contact_data_and_still_sets(
    dual_panda, monkeypatch
):
    world, log, told = _rally_in_hiding(dual_panda, monkeypatch, CAMERA, 6.0)
    assert world.reads == []
    world_ids = {id(impact) for impact in world.impacts}
    assert told and not world_ids & {id(impact) for impact in told}  # its own, found ones
    assert all(isinstance(impact, FoundImpact) for impact in told)
    summary = log.summary()
    assert summary["bounces"] == len(world.impacts) >= 8  # the log: the world's contact physics
    assert summary["consecutive_sets"] >= 7 and log.ended == "completed"


def test_the_poison_would_catch_an_exact_setter_told_the_world_s_impacts(dual_panda, monkeypatch):
    """The check above can fail: exact sensing hands the setter the world's impacts."""
    world, _, told = _rally_in_hiding(dual_panda, monkeypatch, None, 1.6)
    assert told and {id(impact) for impact in told} <= {id(impact) for impact in world.impacts}


def test_braking_is_a_mode_of_the_one_tick(dual_panda):
    """The braking ticks run through the same tick: the observer sees every tick, the world's
    signals fill the braking rows too, and only the controller's diagnostics stay empty."""
    seen: list[float] = []
    world = RecordingWorld(dual_panda, BallWorld())
    log = run_episode(
        dual_panda, make_throw("report"), duration=0.4, simulator=world,
        observer=lambda t, setter, ball: seen.append(t),
    )  # fmt: skip
    a, braking = log.arrays, log.arrays["braking"]
    assert braking.sum() == log.braking_ticks >= 1 and not braking[: log.ticks].any()
    np.testing.assert_allclose(seen, a["t"])  # one call a tick, braking included
    np.testing.assert_allclose(np.diff(a["t"]), DT)  # the braking ticks follow on the clock
    assert np.isnan(a["residuals"][braking]).all() and np.isfinite(a["residuals"][~braking]).all()
    assert np.isfinite(a["effort"]).all() and a["solved"].all()
