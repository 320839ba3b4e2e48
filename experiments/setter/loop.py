"""The one episode loop: the ticks (:mod:`experiments.setter.tick`) run in one order until the
episode ends, then the braking.

After each control tick's row, a reflex of the world (the robot stopped itself) ends the
episode there, without braking; an interruption (``interrupt``: Ctrl-C or SIGTERM,
:class:`~experiments.setter.interruption.Interruption`) or the episode's stop rule ends the
control ticks there, and the braking follows. A world that halts in its step
(:class:`~experiments.setter.errors.EpisodeHaltedError`: a real arm's abort, a signal on a pair)
ends them at that tick, without braking: its arms stop themselves. ``log.ended`` says which.

A world with its own clock (:class:`~experiments.setter.physics.world.RobotClock`: a real
pair) sets each tick's ``t``: a late tick finds the robots moved on, and the loop runs until
their clock has passed the episode's duration; every other world's tick ``k`` is at ``k dt``.

With a Franka's published limits (``--limits panda`` or ``fr3``), braking ticks follow the last
control tick until the arms are at rest: the same tick in its braking mode.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from experiments.setter.act.braking import MAX_BRAKING_TICKS
from experiments.setter.act.setter import BallSetter
from experiments.setter.errors import EpisodeHaltedError
from experiments.setter.physics.ball import BallState
from experiments.setter.physics.world import World, command_lead, tick_time
from experiments.setter.record.episode_log import EpisodeLog, braking_rows
from experiments.setter.sense.belief import BallBelief
from experiments.setter.tick import Braking, Control, Observer, Tick
from wbc import PositionLimit

#: Called after every control tick with the log and the ball; True ends the control ticks.
StopRule = Callable[[EpisodeLog, BallState], bool]


class EpisodeLoop:
    """An episode's loop, from the world's current state: up to ``n_ticks`` control ticks (then,
    with the Panda's limits, the braking ticks), filling ``log`` (its arrays have ``n_ticks``
    rows). ``restitution`` is the setter's model of the ball-paddle restitution (its belief
    reflects the estimate at an impact with it); the world's own contact physics makes the
    impacts.

    Its state is kept between two control ticks, so that a long episode can run in parts
    (:meth:`run` up to a tick, again and again) and be checkpointed between them (every
    attribute is plain data or a picklable episode object; ``observer``, ``stop`` and
    ``interrupt`` must be picklable too for that). :meth:`finish` runs the ticks left, brakes
    and closes the log: ``EpisodeLoop(...).finish()`` runs a whole episode."""

    def __init__(
        self,
        setter: BallSetter,
        belief: BallBelief,
        world: World,
        log: EpisodeLog,
        n_ticks: int,
        restitution: float,
        observer: Observer | None = None,
        stop: StopRule | None = None,
        interrupt: Callable[[], bool] | None = None,
    ) -> None:
        start = time.perf_counter()
        self.setter, self.world, self.log, self.n_ticks = setter, world, log, n_ticks
        self.stop, self.interrupt = stop, interrupt
        self.ball = world.ball()
        belief.sense(0.0, self.ball, (setter.paddle_center(), setter.paddle_normal()), restitution)
        lead, _ = command_lead(world)  # a pair's arms play commands this late
        self.control = Control(setter, belief, log, restitution, lead)
        self.tick = Tick(setter, world, observer)
        #: The next control tick, and the control ticks run once they are over (else None).
        self.k = 0
        self.ran: int | None = None
        #: Whether the world halted in its step (:class:`EpisodeHaltedError`): no braking.
        self.halted = False
        #: Seconds spent in :meth:`run` and :meth:`finish` (the log's ``wall_time``).
        self.wall_time = time.perf_counter() - start

    @property
    def over(self) -> bool:
        """Whether the control ticks are over (the duration run, or the episode ended)."""
        return self.ran is not None

    def run(self, until: int | None = None) -> None:
        """Run the control ticks up to tick ``until`` (excluded; None: the last), or until the
        episode ends (a reflex, an interruption, the stop rule, the robots' clock)."""
        start = time.perf_counter()
        log, world, tick, control = self.log, self.world, self.tick, self.control
        end = self.n_ticks if until is None else min(int(until), self.n_ticks)
        while self.ran is None and self.k < end:
            k = self.k
            t = tick_time(world, k)
            if t >= self.n_ticks * world.dt - 1e-9:  # the robots' clock ran past the episode
                self.ran = k
                break
            try:
                self.ball = tick.run(control, log.arrays, k, t, self.ball)
            except EpisodeHaltedError as halt:  # the world stopped its robots: the tick is lost
                log.ended, self.halted, self.ran = halt.ending, True, k
                break
            self.k = k + 1
            if tick.reflex is not None:  # the robot stopped itself: the episode is over
                log.reflex, log.ended = tick.reflex.as_dict(), "reflex"
            elif self.interrupt is not None and self.interrupt():
                log.ended = "interrupted"
            elif self.stop is not None and self.stop(log, self.ball):
                log.ended = "stopped"
            if log.ended != "completed":
                self.ran = k + 1
        if self.ran is None and self.k >= self.n_ticks:
            self.ran = self.n_ticks
        self.wall_time += time.perf_counter() - start

    def finish(self) -> None:
        """The control ticks left (:meth:`run` to the end), then the log cut to the ticks that
        ran, the braking ticks (with the Panda's limits, unless a reflex stopped the robot), the
        joint limit violations and the wall time."""
        self.run()
        start = time.perf_counter()
        setter, log, world = self.setter, self.log, self.world
        ran = self.n_ticks if self.ran is None else self.ran  # run() to the end sets it
        if self.control.conditions is not None:
            self.control.conditions.flush()
        if ran < self.n_ticks:
            log.arrays = {name: array[:ran] for name, array in log.arrays.items()}
        if setter.settings.published_limits and log.reflex is None and not self.halted:
            brake(self.tick, Braking(setter, log, world.dt), log, tick_time(world, ran), self.ball)
        limits = PositionLimit(setter.robot.model)
        log.arrays["joint_limit_violation"] = limits.violations(log.arrays["q"])
        log.wall_time = self.wall_time + time.perf_counter() - start


def brake(tick: Tick, braking: Braking, log: EpisodeLog, t: float, ball: BallState) -> int:
    """Append braking ticks (``tick`` in the ``braking`` mode) from time ``t`` (s) and
    ``ball`` until the arms are at rest; returns their number. Each row is logged like a
    control tick's, with ``braking`` True."""
    rows = braking_rows(log.arrays, MAX_BRAKING_TICKS)
    k = 0
    while not braking.brake.at_rest and k < MAX_BRAKING_TICKS:
        ball = tick.run(braking, rows, k, t + k * tick.world.dt, ball)
        k += 1
    log.arrays = {
        name: np.concatenate([array, rows[name][:k]]) for name, array in log.arrays.items()
    }
    return k
