"""The one episode loop: setter, belief, world and log called in one order, tick after tick.

Each control tick at time ``t``:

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
6. the row of the tick is logged; a reflex of the world (the robot stopped itself) ends the
   episode there, without braking; an interruption (``interrupt``: Ctrl-C or SIGTERM,
   :class:`~experiments.setter.interruption.Interruption`) or the episode's stop rule ends the
   control ticks there, and the braking follows. ``log.ended`` says which.

A world with its own clock (``robot_time``: a real pair, :func:`robot_clock`) sets each tick's
``t``: a late tick finds the robots moved on, and the loop runs until their clock has passed the
episode's duration; every other world's tick ``k`` is at ``k dt``.

With a Franka's published limits (``--limits panda`` or ``fr3``), braking ticks follow the last
control tick (:class:`~experiments.setter.act.braking.ChainAwareBrake`), through the world too,
until the arms are at rest.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from experiments.setter.act.braking import MAX_BRAKING_TICKS, ChainAwareBrake
from experiments.setter.act.feedback import ReadBack
from experiments.setter.act.setter import BallSetter, PlanRecord
from experiments.setter.physics.ball import BallState
from experiments.setter.physics.world import World, WorldStep
from experiments.setter.record.episode_log import (
    ConditionRecorder,
    EpisodeLog,
    allocate_arrays,
    record_diagnostics,
    record_state,
)
from experiments.setter.sense.belief import BallBelief
from experiments.setter.sense.impact_finder import SensedImpact
from wbc import PositionLimit

#: With no plan, look for one again this often (s): e.g. after a missed ball bounced.
REPLAN_PERIOD = 0.25

#: Called after every tick with the tick's time, the setter and the ball after the tick.
Observer = Callable[[float, BallSetter, BallState], None]
#: Called after every control tick with the log and the ball; True ends the control ticks.
StopRule = Callable[[EpisodeLog, BallState], bool]
#: A world impact this close (s) to one the setter found is that impact.
SAME_IMPACT = 0.05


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


def run_loop(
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
    """Run up to ``n_ticks`` control ticks (then, with the Panda's limits, the braking ticks)
    from the world's current state, filling ``log`` (its arrays have ``n_ticks`` rows).

    ``restitution`` is the setter's model of the ball-paddle restitution (its belief reflects
    the estimate at an impact with it); the world's own contact physics makes the impacts.
    """
    dt = world.dt
    limits = PositionLimit(setter.robot.model)
    a = log.arrays
    ball = world.ball()
    belief.sense(0.0, ball, (setter.paddle_center(), setter.paddle_normal()), restitution)
    pairing = ImpactPairing()
    last_attempt = -math.inf
    conditions = ConditionRecorder(a) if log.record_conditions else None
    read_back = ReadBack(setter)
    lead = float(getattr(world, "command_lead", 0.0))  # a pair's arms play commands this late
    start = time.perf_counter()
    ran = n_ticks
    for k in range(n_ticks):
        t = tick_time(world, k)
        if t >= n_ticks * dt - 1e-9:  # the robots' clock ran past the episode (a late setter)
            ran = k
            break
        tick_start = time.perf_counter()
        if setter.deliberating and (decided := setter.deliberate(t)) is not None:
            log.settle_plan(decided)
        if setter.wants_plan(t) and t - last_attempt >= REPLAN_PERIOD:
            estimate = belief.estimate(t)
            if estimate is not None:
                log.record_plan(setter.replan(t, estimate), t)
                last_attempt = t
        control_start = time.perf_counter()
        result = setter.command(t + lead)  # targets for when the command plays
        control_time = time.perf_counter() - control_start
        step = world.step(t, result.q_dot)
        t_next = t + dt if robot_clock(world) is None else tick_time(world, k + 1)
        measure_start = time.perf_counter()
        read_back(world)
        a["control_time"][k] = control_time + time.perf_counter() - measure_start
        new_ball = world.ball()
        learnt: list[SensedImpact] = []
        for impact in step.impacts:  # the world's contact physics: for the log and its checks
            log.record_impact(impact, pairing.plan_of(impact.t, setter.active_plan))
            if belief.exact:  # exact sensing: the world's truth is the ideal impact sensor
                learnt.append(learn_impact(setter, belief, pairing, impact))
        paddle = (setter.paddle_center(), setter.paddle_normal())
        sensed = belief.sense(t_next, new_ball, paddle, restitution)
        for found in sensed.impacts:  # a camera belief's own (none in exact sensing)
            learnt.append(learn_impact(setter, belief, pairing, found))
        if learnt:
            estimate = belief.estimate(t_next)
            if estimate is not None:
                log.record_plan(setter.replan(t_next, estimate), t_next)
            last_attempt = t_next
        elif sensed.news and setter.active_plan is not None and setter.revises:
            estimate = belief.estimate(t_next)
            revised = None if estimate is None else setter.revise(t_next, estimate)
            if revised is not None:
                log.record_plan(revised, t_next, revision=True)
        a["tick_time"][k] = time.perf_counter() - tick_start
        record_state(a, k, t, setter, result.q_dot, ball, paddle)
        record_diagnostics(a, k, result, conditions)
        record_signals(log, k, n_ticks, step)
        ball = new_ball
        log.count_statuses(result.solution.statuses)
        if observer is not None:
            observer(t, setter, ball)
        if step.reflex is not None:  # the robot stopped itself: the episode is over
            log.reflex, log.ended = step.reflex.as_dict(), "reflex"
        elif interrupt is not None and interrupt():
            log.ended = "interrupted"
        elif stop is not None and stop(log, ball):
            log.ended = "stopped"
        if log.ended != "completed":
            ran = k + 1
            break
    if conditions is not None:
        conditions.flush()
    if ran < n_ticks:
        log.arrays = {name: array[:ran] for name, array in a.items()}
    if setter.settings.published_limits and log.reflex is None:
        brake(setter, world, log, tick_time(world, ran), observer)
    log.arrays["joint_limit_violation"] = limits.violations(log.arrays["q"])
    log.wall_time = time.perf_counter() - start


def learn_impact(
    setter: BallSetter, belief: BallBelief, pairing: ImpactPairing, impact: SensedImpact
) -> SensedImpact:
    """The setter learns of ``impact`` (and of the restitution estimate after it)."""
    pairing.found(impact.t, setter.active_plan)
    setter.on_impact(impact)
    if belief.restitution is not None:
        setter.learn_restitution(belief.restitution)
    return impact


def robot_clock(world: World) -> Callable[[], float] | None:
    """The world's own clock (s since its motion started), for a world whose time is its
    robots' (``robot_time``: a real pair, where a late setter tick cannot hold the arms back);
    None: the world's time is the count of its control ticks."""
    clock: Callable[[], float] | None = getattr(world, "robot_time", None)
    return clock


def tick_time(world: World, k: int) -> float:
    """The time (s) of control tick ``k``: ``k dt``, or the robots' time now for a world that
    keeps its own clock (:func:`robot_clock`)."""
    clock = robot_clock(world)
    return k * world.dt if clock is None else clock()


def record_signals(log: EpisodeLog, k: int, n: int, step: WorldStep) -> None:
    """Row ``k`` of the world's extra columns (allocated, NaN, on their first appearance)."""
    for name, value in step.signals.items():
        column = log.arrays.get(name)
        if column is None:
            shape = np.shape(value)
            column = log.arrays[name] = np.full((n, *shape), np.nan)
        column[k] = value


def brake(
    setter: BallSetter,
    world: World,
    log: EpisodeLog,
    t: float,
    observer: Observer | None = None,
) -> int:
    """Append braking ticks from time ``t`` until the arms are at rest; returns their number.

    The targets stay where they were; the world moves on (an impact is still logged, without a
    plan: the arms are stopping, so it counts as a bounce, never as a set). Each row is logged
    like a control tick, with ``braking`` True.
    """
    dt = world.dt
    brake = ChainAwareBrake(setter.config, setter.chain, setter.motion_limit, setter.controller, dt)
    rows = allocate_arrays(MAX_BRAKING_TICKS, setter.config.nq, log.arrays["residuals"].shape[1])
    rows["residuals"][:] = np.nan
    rows["condition_stacked"][:] = np.nan
    rows["braking"][:] = True
    extra = {name: log.arrays[name] for name in log.arrays if name not in rows}
    for name, column in extra.items():
        rows[name] = np.full((MAX_BRAKING_TICKS, *column.shape[1:]), np.nan)
    k = 0
    ball = world.ball()
    read_back = ReadBack(setter)
    while not brake.at_rest and k < MAX_BRAKING_TICKS:
        tick_start = time.perf_counter()
        tick = brake.step()
        step = world.step(t + k * dt, tick.q_dot)
        read_back(world)
        rows["control_time"][k] = time.perf_counter() - tick_start
        for impact in step.impacts:
            log.record_impact(impact, None)  # while braking no plan is pursued: not a set
        rows["tick_time"][k] = time.perf_counter() - tick_start
        paddle = (setter.paddle_center(), setter.paddle_normal())
        record_state(rows, k, t + k * dt, setter, tick.q_dot, ball, paddle)
        rows["solved"][k] = tick.solved
        for name, value in step.signals.items():
            if name in rows:
                rows[name][k] = value
        ball = world.ball()
        if observer is not None:
            observer(t + k * dt, setter, ball)
        k += 1
    log.arrays = {
        name: np.concatenate([array, rows[name][:k]]) for name, array in log.arrays.items()
    }
    return k
