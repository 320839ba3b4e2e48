"""The loop's one tick, at time ``t``, in either of its modes.

In the control mode (:class:`Control`):

1. a plan whose approach is still being rehearsed (a planning budget:
   :meth:`BallSetter.deliberate`) is rehearsed further, its verdict logged once known; if the
   setter wants a plan (none, or the last one missed: :meth:`BallSetter.wants_plan`) and
   none was tried for :data:`REPLAN_PERIOD`, it plans on the belief's estimate of the ball;
2. the setter commands a joint velocity from the measured configuration
   (:meth:`BallSetter.command`);
3. the world runs the command for one period (:meth:`World.step`) and the setter reads back
   the servo's setpoints or the measured joint positions (:class:`~experiments.setter.act.feedback.ReadBack`);
4. each impact the world reports is logged; the belief senses the tick (:meth:`BallBelief.sense`):
   in exact sensing it is told the world's impacts and the true ball at ``t + dt``; with a
   camera it gets the frames that arrived and the setter's paddle pose, and finds the impacts
   itself (the world's contact data is never given to it nor to the setter). The setter learns
   of the impacts the belief reports;
5. after an impact the setter plans the next one at once; otherwise, when the belief has news,
   it may revise its plan (:meth:`BallSetter.revise`);
6. the row of the tick is logged.

In the braking mode (:class:`Braking`) the command comes from
:class:`~experiments.setter.act.braking.ChainAwareBrake` instead of the setter, nothing is planned
or sensed, and the world is stepped, read back and recorded alike. The episode's loop
(:mod:`experiments.setter.loop`) runs the ticks and decides when they end.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from experiments.setter.act.braking import ChainAwareBrake
from experiments.setter.act.feedback import ReadBack
from experiments.setter.act.setter import BallSetter, PlanRecord
from experiments.setter.physics.ball import BallState
from experiments.setter.physics.world import Impact, Reflex, World, robot_clock
from experiments.setter.record.episode_log import (
    ConditionRecorder,
    EpisodeLog,
    record_diagnostics,
    record_signals,
    record_state,
)
from experiments.setter.sense.belief import BallBelief
from experiments.setter.sense.impact_finder import SensedImpact
from wbc import TickResult

#: With no plan, look for one again this often (s): e.g. after a missed ball bounced.
REPLAN_PERIOD = 0.25

#: Called after every tick with the tick's time, the setter and the ball after the tick.
Observer = Callable[[float, BallSetter, BallState], None]
#: A world impact this close (s) to one the setter found is that impact.
SAME_IMPACT = 0.05
#: A log's columns by name, one row per tick.
Rows = dict[str, np.ndarray]


class ImpactPairing:
    """The plan a world impact is logged with: the setter's active plan, unless the setter
    found the impact (camera) a few ticks before the world reported it: then the plan that
    impact ended."""

    def __init__(self) -> None:
        self._logged = -math.inf
        self._ended: tuple[float, PlanRecord | None] | None = None

    def plan_of(self, t: float, active: PlanRecord | None) -> PlanRecord | None:
        """The plan to log the world's impact at ``t`` (s) with."""
        self._logged = t
        if self._ended is not None and abs(t - self._ended[0]) <= SAME_IMPACT:
            active, self._ended = self._ended[1], None
        return active

    def found(self, t: float, active: PlanRecord | None) -> None:
        """The setter learns of an impact at ``t`` (s) while pursuing ``active``."""
        self._ended = None if abs(t - self._logged) <= SAME_IMPACT else (t, active)


@dataclass(frozen=True)
class Command:
    """One tick's joint velocity ``q_dot`` (nq,) (rad/s), the time (s) spent making it, and
    whether it was solved."""

    q_dot: np.ndarray
    compute_time: float
    solved: bool


class Mode(Protocol):
    """What a tick does besides stepping the world, reading it back and recording its row."""

    def command(self, t: float) -> Command:
        """Steps 1-2: the command for the tick at ``t`` (s)."""
        ...

    def world_impacts(self, impacts: tuple[Impact, ...]) -> None:
        """Log the world's impacts of the tick (and, in exact sensing, learn of them)."""
        ...

    def sense(self, t: float, ball: BallState, paddle: tuple[np.ndarray, np.ndarray]) -> None:
        """Steps 4-5 at ``t`` (s), the tick's end: sense, learn and replan."""
        ...

    def record(self, rows: Rows, k: int, command: Command) -> None:
        """Row ``k``'s columns of the mode (the controller's diagnostics, ``braking``)."""
        ...


class Control:
    """The control ticks: the setter plans, commands, senses and learns (steps 1-5)."""

    def __init__(
        self, setter: BallSetter, belief: BallBelief, log: EpisodeLog, restitution: float,
        lead: float,
    ) -> None:  # fmt: skip
        self.setter = setter
        self.belief = belief
        self.log = log
        self.restitution = restitution
        self.lead = lead
        self.pairing = ImpactPairing()
        self.last_attempt = -math.inf
        self.conditions = ConditionRecorder(log.arrays) if log.record_conditions else None
        self.learnt: list[SensedImpact] = []
        self.result: TickResult | None = None  # the last control tick's

    def command(self, t: float) -> Command:
        setter, log = self.setter, self.log
        if setter.deliberating and (decided := setter.deliberate(t)) is not None:
            log.settle_plan(decided)
        if setter.wants_plan(t) and t - self.last_attempt >= REPLAN_PERIOD:
            estimate = self.belief.estimate(t)
            if estimate is not None:
                log.record_plan(setter.replan(t, estimate), t)
                self.last_attempt = t
        start = time.perf_counter()
        result = self.result = setter.command(t + self.lead)  # targets for when it plays
        return Command(result.q_dot, time.perf_counter() - start, bool(result.solution.solved))

    def world_impacts(self, impacts: tuple[Impact, ...]) -> None:
        self.learnt = []
        for impact in impacts:  # the world's contact physics: for the log and its checks
            self.log.record_impact(impact, self.pairing.plan_of(impact.t, self.setter.active_plan))
            if self.belief.exact:  # exact sensing: the world's truth is the ideal impact sensor
                self.learnt.append(self.learn(impact))

    def sense(self, t: float, ball: BallState, paddle: tuple[np.ndarray, np.ndarray]) -> None:
        setter, belief = self.setter, self.belief
        sensed = belief.sense(t, ball, paddle, self.restitution)
        for found in sensed.impacts:  # a camera belief's own (none in exact sensing)
            self.learnt.append(self.learn(found))
        if self.learnt:
            estimate = belief.estimate(t)
            if estimate is not None:
                self.log.record_plan(setter.replan(t, estimate), t)
            self.last_attempt = t
        elif sensed.news and setter.active_plan is not None and setter.revises:
            estimate = belief.estimate(t)
            revised = None if estimate is None else setter.revise(t, estimate)
            if revised is not None:
                self.log.record_plan(revised, t, revision=True)

    def learn(self, impact: SensedImpact) -> SensedImpact:
        """The setter learns of ``impact`` (and of the restitution estimate after it)."""
        self.pairing.found(impact.t, self.setter.active_plan)
        self.setter.on_impact(impact)
        if self.belief.restitution is not None:
            self.setter.learn_restitution(self.belief.restitution)
        return impact

    def record(self, rows: Rows, k: int, command: Command) -> None:
        if self.result is not None:
            record_diagnostics(rows, k, self.result, self.conditions)
            self.log.count_statuses(self.result.solution.statuses)


class Braking:
    """The braking ticks: the targets stay where they were and the arms brake to rest
    (:class:`~experiments.setter.act.braking.ChainAwareBrake`); an impact is still logged,
    without a plan (the arms are stopping: a bounce, never a set)."""

    def __init__(self, setter: BallSetter, log: EpisodeLog, dt: float) -> None:
        self.log = log
        self.brake = ChainAwareBrake(
            setter.config, setter.chain, setter.motion_limit, setter.controller, dt
        )

    def command(self, t: float) -> Command:
        start = time.perf_counter()
        tick = self.brake.step()
        return Command(tick.q_dot, time.perf_counter() - start, tick.solved)

    def world_impacts(self, impacts: tuple[Impact, ...]) -> None:
        for impact in impacts:
            self.log.record_impact(impact, None)

    def sense(self, t: float, ball: BallState, paddle: tuple[np.ndarray, np.ndarray]) -> None:
        pass  # nothing is planned while braking

    def record(self, rows: Rows, k: int, command: Command) -> None:
        rows["solved"][k] = command.solved


class Tick:
    """The one tick of the loop, in either mode: the mode's command, the world stepped and
    read back, its impacts, the mode's sensing, then the row ``k`` of ``rows`` recorded."""

    def __init__(self, setter: BallSetter, world: World, observer: Observer | None) -> None:
        self.setter = setter
        self.world = world
        self.observer = observer
        self.read_back = ReadBack(setter)
        self.reflex: Reflex | None = None  # the last tick's: the robot stopped itself

    def run(self, mode: Mode, rows: Rows, k: int, t: float, ball: BallState) -> BallState:
        """Run the tick at ``t`` (s) from ``ball`` (the ball at ``t``); the ball after it."""
        setter, world = self.setter, self.world
        tick_start = time.perf_counter()
        command = mode.command(t)
        step = world.step(t, command.q_dot)
        clock = robot_clock(world)
        t_next = t + world.dt if clock is None else clock()
        measure_start = time.perf_counter()
        self.read_back(world)
        rows["control_time"][k] = command.compute_time + time.perf_counter() - measure_start
        new_ball = world.ball()
        mode.world_impacts(step.impacts)
        paddle = (setter.paddle_center(), setter.paddle_normal())
        mode.sense(t_next, new_ball, paddle)
        rows["tick_time"][k] = time.perf_counter() - tick_start
        record_state(rows, k, t, setter, command.q_dot, ball, paddle)
        mode.record(rows, k, command)
        record_signals(rows, k, step.signals)
        if self.observer is not None:
            self.observer(t, setter, new_ball)
        self.reflex = step.reflex
        return new_ball
