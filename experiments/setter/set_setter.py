"""The setter of a rally (issue 14): sets to a chosen apex, hitting the ball while moving.

:class:`SetSetter` is the :class:`~experiments.setter.setter.BallSetter` with
:func:`~experiments.setter.set_plan.plan_set` as its planner: the position spline reaches the
impact point at the impact time *with* the paddle velocity of the set (the normal spline its
normal, at rest), starting from the paddle's current motion. With the Panda's limits the probe
rehearses those splines, the velocity at the impact included. After the first impact the rally
keeps that impact's height: each next impact is where the ball falls through it again.

:meth:`SetSetter.revise` re-plans cheaply (no probe) when a better ball estimate moves the
planned impact by more than the thresholds.
"""

from __future__ import annotations

import numpy as np

from robots import DualPanda
from wbc import Controller

from .ball import BallState
from .set_plan import SetGoal, SetPlan, plan_set
from .setter import MIN_APPROACH_TIME, BallSetter, PlanRecord, SetterSettings
from .trajectories import NormalSpline, PositionSpline

#: A revision happens when the planned impact point moves by more than this (m), ...
REVISE_DISTANCE = 0.003
#: ... or its time by more than this (s), or the paddle velocity by more than this (m/s).
REVISE_TIME = 0.004
REVISE_SPEED = 0.02
#: No revision closer to the impact than this (s): the arms could not follow it anyway.
REVISE_HORIZON = 0.03
#: A pose within this distance (m) and angle (rad) of one already probed is not probed again.
_SAME_POSE = (0.02, 0.05)


class SetSetter(BallSetter):
    """The setter with a set goal and the paddle's restitution ``restitution``."""

    def __init__(
        self,
        robot: DualPanda,
        settings: SetterSettings,
        gravity: float,
        goal: SetGoal,
        restitution: float,
    ) -> None:
        super().__init__(robot, settings, gravity)
        self.goal = goal
        self.restitution = float(restitution)
        #: The rally's impact height (m): None until the first impact.
        self.impact_height: float | None = None
        self._reference: tuple[float, PositionSpline, NormalSpline] | None = None
        self._held: list[tuple[np.ndarray, np.ndarray, tuple[bool, float, float]]] = []

    def on_impact(self) -> None:
        """The first impact fixes the rally's impact height: the paddle centre's height now
        (at most the home height)."""
        if self.impact_height is None:  # no higher than home: the arms' comfortable height
            self.impact_height = min(float(self.paddle_center()[2]), float(self.home_center[2]))

    def _plan(self, ball: BallState, height: float | None = None) -> SetPlan | None:
        return plan_set(
            ball, self.paddle_center(), self.gravity, self.goal, self.restitution,
            self.impact_height if height is None else height, self.settings.height_threshold,
        )  # fmt: skip

    def set_splines(self, plan: SetPlan) -> tuple[PositionSpline, NormalSpline]:
        """Splines from the paddle's current motion to the plan's impact, at its velocity."""
        twist = self.paddle_twist()
        linear, angular = (None, None) if twist is None else twist
        duration = max(MIN_APPROACH_TIME, plan.time_to_impact)
        return (
            PositionSpline(
                self.paddle_center(), plan.point, duration, linear, plan.paddle_velocity
            ),
            NormalSpline(self.paddle_normal(), plan.desired_normal, duration, angular),
        )

    def follow(self, t: float, position: PositionSpline, normal: NormalSpline) -> None:
        """Track the splines from ``t`` (and keep them: a revision continues from them)."""
        super().follow(t, position, normal)
        self._reference = (t, position, normal)

    def revised_splines(self, t: float, plan: SetPlan) -> tuple[PositionSpline, NormalSpline]:
        """Splines to the revised plan that continue the current reference at ``t``: its
        position, velocity and acceleration (so the arms see no step), and its normal."""
        if self._reference is None:
            return self.set_splines(plan)
        start, position, normal = self._reference
        p, v = position.evaluate(t - start)
        a = position.acceleration(t - start)
        n, w = normal.evaluate(t - start)
        duration = max(MIN_APPROACH_TIME, plan.time_to_impact)
        return (
            PositionSpline(p, plan.point, duration, v, plan.paddle_velocity, a),
            NormalSpline(n, plan.desired_normal, duration, w),
        )

    def _hold(self, point: np.ndarray, normal: np.ndarray) -> tuple[bool, float, float]:
        for known_point, known_normal, answer in self._held:
            close = float(np.linalg.norm(known_point - point)) < _SAME_POSE[0]
            if close and float(np.arccos(np.clip(known_normal @ normal, -1, 1))) < _SAME_POSE[1]:
                return answer
        answer = self.check_reachable(point, normal)
        self._held.append((point, normal, answer))
        return answer

    def replan(self, t: float, ball: BallState) -> PlanRecord | None:
        """Plan the next set from the ball (as the setter believes it) at time ``t``."""
        plan = self._plan(ball)
        if plan is None:
            self.active_plan = None
            self._go_home(t)
            return None
        reachable, position_error, normal_error = self._hold(plan.point, plan.desired_normal)
        splines = self.set_splines(plan)
        in_time = True
        if reachable and self.settings.limits == "panda":
            controller = self.controller
            velocity = controller.history.velocity if isinstance(controller, Controller) else None
            rehearsal = self.probe_copy().rehearse(
                self.config.q, velocity, *splines, plan.time_to_impact, plan.paddle_velocity
            )
            in_time = rehearsal.reached
            position_error = max(position_error, rehearsal.position_error)
            normal_error = max(normal_error, rehearsal.normal_error)
        record = PlanRecord(t, plan, reachable and in_time, position_error, normal_error, in_time)
        # a pose the arms can hold is attempted even when the rehearsal arrives late: a late
        # set still keeps the rally going, a paddle sent home drops the ball
        attempt = reachable or self.settings.attempt_unreachable
        self.active_plan = record if attempt else None
        if attempt:
            self.follow(t, *splines)
        else:
            self._go_home(t)
        return record

    def revise(self, t: float, ball: BallState) -> PlanRecord | None:
        """Re-plan without a probe if the impact moved enough; the new record, else None."""
        active = self.active_plan
        if active is None or not isinstance(active.plan, SetPlan):
            return None
        if active.impact_time - t < REVISE_HORIZON:
            return None
        old = active.plan
        plan = self._plan(ball, float(old.point[2]))  # a revision keeps the impact's height
        if plan is None:
            return None
        moved = (
            float(np.linalg.norm(plan.point - old.point)) > REVISE_DISTANCE
            or abs(t + plan.time_to_impact - active.impact_time) > REVISE_TIME
            or float(np.linalg.norm(plan.paddle_velocity - old.paddle_velocity)) > REVISE_SPEED
        )
        if not moved:
            return None
        record = PlanRecord(
            t, plan, active.reachable, active.reach_position_error, active.reach_normal_error,
            active.in_time,
        )  # fmt: skip
        self.active_plan = record
        self.follow(t, *self.revised_splines(t, plan))
        return record

    def _go_home(self, t: float) -> None:
        twist = self.paddle_twist()
        linear, angular = (None, None) if twist is None else twist
        self.follow(
            t,
            PositionSpline(self.paddle_center(), self.home_center, 1.0, linear),
            NormalSpline(self.paddle_normal(), self.home_normal, 1.0, angular),
        )
