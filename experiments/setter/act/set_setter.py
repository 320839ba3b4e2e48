"""The setter of a rally (issue 14): sets to a chosen apex, hitting the ball while moving.

:class:`SetSetter` is the :class:`~experiments.setter.act.setter.BallSetter` with
:func:`~experiments.setter.plan.set_plan.plan_set` as its planner: the position spline reaches the
impact point at the impact time *with* the paddle velocity of the set (the normal spline its
normal, at rest), starting from the paddle's current motion. With the Panda's limits the probe
rehearses those splines, the velocity at the impact included. After the first impact the rally
approaches the first impact's height (at most the home height): each next impact is where the
ball falls through a height at most ``SetGoal.height_step`` from the last impact's.

:meth:`SetSetter.revise` re-plans cheaply (no probe) when a better ball estimate moves the
planned impact by more than the thresholds.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from experiments.setter.physics.ball import BallState
from experiments.setter.plan.planner import ImpactPlan
from experiments.setter.plan.probe import Steps
from experiments.setter.plan.set_plan import SetGoal, SetPlan, plan_set
from experiments.setter.plan.trajectories import NormalSpline, PositionSpline
from experiments.setter.sense.impact_finder import SensedImpact
from robots import DualPanda

from .setter import MIN_APPROACH_TIME, BallSetter, PlanRecord, SetterSettings, Splines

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

    #: A pose the arms can hold is attempted even when the rehearsal arrives late: a late set
    #: still keeps the rally going, a paddle sent home drops the ball.
    attempts_late = True
    revises = True

    def __init__(
        self,
        robot: DualPanda,
        settings: SetterSettings,
        gravity: float,
        goal: SetGoal,
        restitution: float,
        collision_model: pin.GeometryModel | None = None,
    ) -> None:
        super().__init__(robot, settings, gravity, collision_model)
        self.goal = goal
        self.restitution = float(restitution)
        #: The rally's impact height (m): None until the first impact.
        self.rally_height: float | None = None
        #: The next impact's height (m): from the last impact's towards the rally's.
        self.impact_height: float | None = None
        self._reference: tuple[float, PositionSpline, NormalSpline] | None = None
        self._held: list[tuple[np.ndarray, np.ndarray, tuple[bool, float, float]]] = []

    def on_impact(self, impact: SensedImpact) -> None:
        """The plan is done; the first impact fixes the rally's impact height: the paddle
        centre's height now (at most the home height). The next impact's is the paddle's now
        moved towards it by at most the goal's ``height_step``."""
        super().on_impact(impact)
        here = float(self.paddle_center()[2])
        if self.rally_height is None:  # no higher than home: the arms' comfortable height
            self.rally_height = min(here, float(self.home_center[2]))
        step = self.goal.height_step
        self.impact_height = here + min(max(self.rally_height - here, -step), step)

    def learn_restitution(self, restitution: float) -> None:
        """Plan the next sets with this estimate of the restitution."""
        self.restitution = float(restitution)

    def plan_for(self, ball: BallState, height: float | None = None) -> SetPlan | None:
        """The next set from the ball (at the rally's impact height, or ``height`` m), its apex
        leaning towards the home paddle centre (:meth:`SetGoal.apex_for`)."""
        return plan_set(
            ball, self.paddle_center(), self.gravity, self.goal, self.restitution,
            self.impact_height if height is None else height, self.settings.height_threshold,
            self.home_center,
        )  # fmt: skip

    def set_splines(self, plan: ImpactPlan) -> tuple[PositionSpline, NormalSpline]:
        """Splines from the paddle's current motion to the plan's impact, at its velocity."""
        twist = self.paddle_twist()
        linear, angular = (None, None) if twist is None else twist
        duration = max(MIN_APPROACH_TIME, plan.time_to_impact)
        return (
            PositionSpline(
                self.paddle_center(), plan.point, duration, linear, self.end_velocity(plan)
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

    def holding(
        self, point: np.ndarray, normal: np.ndarray, q: np.ndarray
    ) -> Steps[tuple[bool, float, float]]:
        """:meth:`reachability`, remembered: a pose close to one probed already is not probed
        again (within :data:`_SAME_POSE`)."""
        for known_point, known_normal, answer in self._held:
            close = float(np.linalg.norm(known_point - point)) < _SAME_POSE[0]
            if close and float(np.arccos(np.clip(known_normal @ normal, -1, 1))) < _SAME_POSE[1]:
                return answer
        answer = yield from self.reachability(point, normal, q)
        self._held.append((point, normal, answer))
        return answer

    def approaches(self, plan: ImpactPlan) -> list[Splines]:
        """One approach: :meth:`set_splines` (it arrives at the set's paddle velocity)."""
        return [self.set_splines(plan)]

    def end_velocity(self, plan: ImpactPlan) -> np.ndarray | None:
        """The set's paddle velocity at the impact."""
        return plan.paddle_velocity if isinstance(plan, SetPlan) else None

    def revise(self, t: float, ball: BallState) -> PlanRecord | None:
        """Re-plan without a probe if the impact moved enough; the new record, else None."""
        active = self.active_plan
        if active is None or not isinstance(active.plan, SetPlan):
            return None
        if active.impact_time - t < REVISE_HORIZON:
            return None
        old = active.plan
        plan = self.plan_for(ball, float(old.point[2]))  # a revision keeps the impact's height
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
