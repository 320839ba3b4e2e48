"""One ball-setting episode: ball and robot stepped together, everything recorded.

With the Panda's limits (the default) the episode is one motion a real Panda accepts: the
controller starts at rest (``reset()``), and after the last control tick a braking phase
(:class:`~experiments.setter.act.braking.ChainAwareBrake`, logged with ``braking`` True) brings the
arms to rest, so the last logged command is exactly zero. The ticks are run by
:class:`~experiments.setter.loop.EpisodeLoop`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import pinocchio as pin

from experiments.setter.act.setter import BallSetter, SetterSettings
from experiments.setter.physics.ball import BallState, BallWorld
from experiments.setter.physics.scenarios import Throw
from experiments.setter.physics.world import World, start_world
from experiments.setter.record.episode_log import EpisodeLog, allocate_arrays, checker_limits
from experiments.setter.sense.belief import BallBelief
from robots import DualPanda

from .loop import EpisodeLoop, StopRule
from .tick import Observer


@dataclass(frozen=True)
class EarlyStop:
    """A sweep's early stop (a picklable :data:`~experiments.setter.loop.StopRule`): after the
    ``after_impacts``-th impact, or once the ball is below ``below`` m (None: not that one)."""

    after_impacts: int | None = None
    below: float | None = None

    def __call__(self, log: EpisodeLog, ball: BallState) -> bool:
        if self.after_impacts is not None and len(log.impacts) >= self.after_impacts:
            return True
        return self.below is not None and float(ball.position[2]) < self.below


def stop_rule(stop_after_impacts: int | None, stop_below: float | None) -> StopRule | None:
    """The early stop of a sweep: after the N-th impact, or once the ball is below ``h`` m."""
    if stop_after_impacts is None and stop_below is None:
        return None
    return EarlyStop(stop_after_impacts, stop_below)


def run_episode(
    robot: DualPanda,
    throw: Throw,
    settings: SetterSettings | None = None,
    world: BallWorld | None = None,
    duration: float = 20.0,
    observer: Observer | None = None,
    *,
    stop_after_impacts: int | None = None,
    stop_below: float | None = None,
    record_conditions: bool = False,
    collision_model: pin.GeometryModel | None = None,
    simulator: World | None = None,
    interrupt: Callable[[], bool] | None = None,
) -> EpisodeLog:
    """Throw the ball and run the setter for ``duration`` seconds (at ``settings.dt``), then
    (Panda limits) brake to rest.

    ``observer(t, setter, ball)`` is called after every tick (e.g. a viewer). Returns the log.

    Early stops, for sweeps (off by default): ``stop_after_impacts=N`` ends the episode on the
    tick of the N-th paddle impact; ``stop_below=h`` ends it on the first tick the ball is below
    height ``h`` (m), e.g. the table top: the run of consecutive bounces is over.
    ``record_conditions=True`` records the per-tick condition numbers (SVDs, in batches of
    :data:`~experiments.setter.record.episode_log.CONDITION_BATCH` ticks; else the condition
    columns stay NaN). The log then holds only the ticks that ran (and the braking ticks).
    ``collision_model``: the setter's collision geometries (e.g. with obstacles added by
    :func:`robots.add_obstacle`); :func:`robots.setter_collision_model` when omitted.
    ``simulator``: the world that moves the robot and the ball (its contact physics makes the
    impacts); a :class:`~experiments.setter.physics.world.KinematicWorld` of ``world`` when omitted.
    ``interrupt``: asked after each control tick; True ends the episode through the braking
    (:class:`~experiments.setter.interruption.Interruption`).
    """
    settings = settings or SetterSettings()
    world = world or BallWorld()
    n_ticks = max(1, round(duration / settings.dt))
    setter = BallSetter(robot, settings, world.gravity, collision_model)
    setter.controller.reset()  # a motion starts at rest
    arrays = allocate_arrays(n_ticks, robot.model.nq, len(setter.controller.levels))
    log = EpisodeLog(
        settings, throw, world, arrays, robot.q_home.copy(), checker_limits(setter),
        envelope=setter.motion_limit.envelope,
    )  # fmt: skip
    log.record_conditions = record_conditions
    plant = start_world(robot, throw, world, settings.dt, simulator)
    belief = BallBelief(world.gravity)
    stop = stop_rule(stop_after_impacts, stop_below)
    EpisodeLoop(
        setter, belief, plant, log, n_ticks, world.restitution, observer, stop, interrupt
    ).finish()
    return log
