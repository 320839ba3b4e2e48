"""The setter's look-ahead: a copy of the robot driven with the same hierarchy and limits.

:meth:`ReachProbe.holding` asks whether the arms can hold the paddle at a pose at all (2 s towards
the static targets, from rest); :meth:`ReachProbe.rehearsal` whether they can be there *in time*:
the copy tracks the very splines the setter is about to follow, from the robot's current
command, up to the planned impact. Both run at :data:`PROBE_DT` with the setter's limits at that
period (with the Panda's limits the acceleration limit is what binds: 20 ms is ten times its
jerk ramp), on their own command history. :func:`choose_approach` asks the second question first: an
approach met in time answers the first one too, so the 2 s static probe runs only when it missed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from experiments.setter.errors import ScenarioError
from wbc import Configuration, NormalTask, PositionTask, VelocityController

from .trajectories import NormalSpline, PositionSpline

#: A look-ahead computed step by step: it yields after each probe tick and returns its answer
#: (:func:`finish` runs it to the end, :class:`Deliberation` within a time budget per call).
T = TypeVar("T")
Steps = Generator[None, None, T]

#: The probe's control period (s).
PROBE_DT = 0.02
#: How long the static probe drives the copy towards its targets (s).
HOLD_TIME = 2.0
#: Largest normal error (rad) of a reachable pose.
NORMAL_TOLERANCE = 0.05
#: Approach durations (fractions of the time to impact) tried when the setter's own is too fast
#: for the limited arms: the quintic's peak acceleration falls with the square of its duration.
RETRY_APPROACH_FRACTIONS = (0.75, 0.95)
#: Largest error (m/s) of the paddle's velocity at the impact of a plan that ends moving.
SPEED_TOLERANCE = 0.1
#: The longest approach rehearsed tick by tick (s): a rehearsal costs one tick per
#: :data:`PROBE_DT`, so a plan farther ahead is answered by the static probe alone (an approach
#: this slow is met in time wherever the pose can be held), whatever the throw.
MAX_REHEARSAL_TIME = 30.0


@dataclass(frozen=True)
class ProbeResult:
    """Whether the pose was reached (position error m and normal error rad below tolerance)."""

    reached: bool
    position_error: float
    normal_error: float
    speed_error: float = 0.0


#: A position spline and a normal spline over the same approach.
Splines = tuple[PositionSpline, NormalSpline]
Builder = Callable[[Configuration], tuple[NormalTask, PositionTask, VelocityController]]


class ReachProbe:
    """A copy of the robot (its configuration, tasks and controller built by ``build``)."""

    def __init__(self, q: np.ndarray, model, build: Builder, position_tolerance: float) -> None:
        self.config = Configuration(model, q)
        self.normal, self.position, self.controller = build(self.config)
        self.position_tolerance = float(position_tolerance)

    def _result(self, point: np.ndarray, normal: np.ndarray) -> ProbeResult:
        position_error = float(np.linalg.norm(self.position.compute_position(self.config) - point))
        cosine = float(np.clip(self.normal.compute_normal(self.config) @ normal, -1.0, 1.0))
        normal_error = float(np.arccos(cosine))
        reached = position_error < self.position_tolerance and normal_error < NORMAL_TOLERANCE
        return ProbeResult(reached, position_error, normal_error)

    def _tick(self) -> None:
        result = self.controller.compute_velocity(self.config, PROBE_DT)
        self.config.update(self.config.integrate(result.q_dot, PROBE_DT))

    def holding(self, q: np.ndarray, point: np.ndarray, normal: np.ndarray) -> Steps[ProbeResult]:
        """From ``q`` at rest, drive the static targets for :data:`HOLD_TIME` s, one probe
        tick at a time (:data:`Steps`)."""
        self.config.update(q)
        self.controller.reset()
        self.normal.set_target(normal)
        self.position.set_target(point)
        for _ in range(round(HOLD_TIME / PROBE_DT)):
            self._tick()
            yield
        return self._result(point, normal)

    def rehearsal(
        self,
        q: np.ndarray,
        velocity: np.ndarray | None,
        position_spline: PositionSpline,
        normal_spline: NormalSpline,
        time_to_impact: float,
        end_velocity: np.ndarray | None = None,
    ) -> Steps[ProbeResult]:
        """From ``q`` moving at joint velocity ``velocity`` (None: at rest), track the splines
        until ``time_to_impact`` s, one probe tick at a time (:data:`Steps`); the error at that
        time against the splines' ends (and, with ``end_velocity``, the paddle's velocity over
        the last tick against it)."""
        self.config.update(q)
        self.controller.reset()
        if velocity is not None:
            self.controller.history.velocity = np.array(velocity, dtype=float)
        for k in range(max(1, round(time_to_impact / PROBE_DT))):
            t = k * PROBE_DT
            position, linear = position_spline.evaluate(t)
            normal, angular = normal_spline.evaluate(t)
            self.position.set_target(position, linear)
            self.normal.set_target(normal, angular)
            before = self.position.compute_position(self.config)
            self._tick()
            yield
        result = self._result(position_spline.end, normal_spline.end)
        if end_velocity is None:
            return result
        moved = (self.position.compute_position(self.config) - before) / PROBE_DT
        speed_error = float(np.linalg.norm(moved - end_velocity))
        reached = result.reached and speed_error < SPEED_TOLERANCE
        return ProbeResult(reached, result.position_error, result.normal_error, speed_error)


#: The static probe's answer, step by step: (reachable, position error m, normal error rad).
Hold = Callable[[], Steps[tuple[bool, float, float]]]


@dataclass(frozen=True)
class ApproachChoice:
    """The splines to follow and the probes' verdict on them.

    ``reachable``: the arms can hold the pose; ``in_time``: they are there by the impact (True
    when not rehearsed: an unreachable pose); the errors (m, rad) are the largest of the probes
    that ran.
    """

    splines: Splines
    reachable: bool
    in_time: bool
    position_error: float
    normal_error: float


def choose_approach(
    probe: ReachProbe,
    q: np.ndarray,
    velocity: np.ndarray | None,
    time_to_impact: float,
    candidates: Sequence[Splines],
    hold: Hold,
    end_velocity: np.ndarray | None = None,
) -> Steps[ApproachChoice]:
    """The first candidate splines (position, normal) the probe meets by the impact (with
    ``end_velocity``, at that paddle velocity); else the last candidate, late. Step by step
    (:data:`Steps`): :func:`finish` gives the answer at once.

    The rehearsals reuse the static probe's work the other way round: a first candidate met in
    time is a pose the arms hold, so ``hold`` (the static probe, 2 s of ticks) runs only after
    the first candidate missed. If it says the pose cannot be held, no other candidate is tried
    (the first is returned, ``in_time`` True, with the static probe's errors alone).

    An impact more than :data:`MAX_REHEARSAL_TIME` ahead is not rehearsed: the static probe
    answers alone (``in_time`` is whether the pose can be held), so the cost is bounded.
    """
    if time_to_impact > MAX_REHEARSAL_TIME:
        reachable, position_error, normal_error = yield from hold()
        return ApproachChoice(candidates[0], reachable, True, position_error, normal_error)
    first = yield from probe.rehearsal(q, velocity, *candidates[0], time_to_impact, end_velocity)
    if first.reached:
        return ApproachChoice(candidates[0], True, True, first.position_error, first.normal_error)
    reachable, position_error, normal_error = yield from hold()
    if not reachable:
        return ApproachChoice(candidates[0], False, True, position_error, normal_error)
    splines, result = candidates[0], first
    for splines in candidates[1:]:
        result = yield from probe.rehearsal(q, velocity, *splines, time_to_impact, end_velocity)
        if result.reached:
            break
    return ApproachChoice(
        splines, True, result.reached,
        max(position_error, result.position_error), max(normal_error, result.normal_error),
    )  # fmt: skip


def finish(steps: Steps[T]) -> T:
    """Run a look-ahead to its end; its answer."""
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


class Deliberation(Generic[T]):
    """A look-ahead run a slice at a time: :meth:`advance` runs its steps for up to ``budget``
    seconds (wall clock; None: to the end) and says whether it is done; then :attr:`answer`."""

    def __init__(self, steps: Steps[T], budget: float | None) -> None:
        if budget is not None and not budget > 0.0:
            raise ScenarioError(
                f"a deliberation's budget is a positive time (s) or None, got {budget}"
            )
        self.steps, self.budget = steps, budget
        self.done = False
        self._answer: T | None = None

    def advance(self) -> bool:
        """Run steps until the budget is spent or the answer is known; True when it is."""
        if self.done:
            return True
        if self.budget is None:
            self._answer, self.done = finish(self.steps), True
            return True
        deadline = time.perf_counter() + self.budget
        while True:
            try:
                next(self.steps)
            except StopIteration as answered:
                self._answer, self.done = answered.value, True
                return True
            if time.perf_counter() >= deadline:
                return False

    @property
    def answer(self) -> T:
        """The look-ahead's answer (once :meth:`advance` said it is done)."""
        if not self.done:
            raise RuntimeError("the deliberation has not finished: advance() it first")
        return self._answer  # type: ignore[return-value]
