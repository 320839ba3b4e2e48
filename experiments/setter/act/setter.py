"""The ball setter: the report's four-level hierarchy, its plans and the targets it tracks.

:class:`BallSetter` plans the next impact from the ball's state (:meth:`~BallSetter.replan`),
checks with its probe that the arms can hold the pose and get there in time, and tracks splines
to it; each tick it commands a joint velocity from the measured configuration
(:meth:`~BallSetter.command`). A variant (e.g.
:class:`~experiments.setter.act.set_setter.SetSetter`) changes the plan and its splines through the
hooks :meth:`~BallSetter.plan_for`, :meth:`~BallSetter.approaches`, :meth:`~BallSetter.hold`
and :meth:`~BallSetter.revise`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from experiments.setter.physics.ball import BallState
from experiments.setter.plan.planner import ImpactPlan, plan_impact
from experiments.setter.plan.probe import (
    RETRY_APPROACH_FRACTIONS,
    ApproachChoice,
    Deliberation,
    ReachProbe,
    Steps,
    choose_approach,
    finish,
)
from experiments.setter.plan.trajectories import NormalSpline, PositionSpline
from experiments.setter.sense.impact_finder import SensedImpact
from robots import DualPanda, franka_motion_limit, setter_collision_avoidance
from wbc import (
    CollisionAvoidance,
    Configuration,
    Controller,
    Limit,
    MotionLimit,
    NormalTask,
    PositionTask,
    PostureTask,
    RelativePoseTask,
    TickResult,
    VelocityController,
)

from .report_nullspace import ArmSplitNullspaceController
from .settings import (
    ARM_SPLIT_SOLVER,
    LIMIT_MODES,
    ORDERINGS,
    SETTER_SOLVERS,
    SetterSettings,
    build_priority_stack,
)

__all__ = [
    "ARM_SPLIT_SOLVER",
    "LIMIT_MODES",
    "MIN_APPROACH_TIME",
    "ORDERINGS",
    "PLAN_EXPIRY",
    "SETTER_SOLVERS",
    "BallSetter",
    "PlanRecord",
    "SetterSettings",
    "build_priority_stack",
]

#: Shortest spline (s): a plan made just before an impact still moves smoothly.
MIN_APPROACH_TIME = 0.05
#: A plan whose impact time passed this long ago (s) without an impact was missed.
PLAN_EXPIRY = 0.1

Splines = tuple[PositionSpline, NormalSpline]


@dataclass(frozen=True, eq=False)
class PlanRecord:
    """One impact plan: when it was made, the plan itself, and whether the arms can reach it."""

    t: float
    plan: ImpactPlan
    reachable: bool
    reach_position_error: float
    reach_normal_error: float
    in_time: bool = True

    @property
    def impact_time(self) -> float:
        """Absolute planned impact time (s)."""
        return self.t + self.plan.time_to_impact


class BallSetter:
    """The dual-arm robot, its four tasks, the controller, the current plan and targets.

    :meth:`replan` chooses the next impact from the ball's state; :meth:`command` is one control
    tick (the targets of the time, then the controller's command); :meth:`measure` reads the
    joint positions the world measured after it.
    """

    #: A plan the probe finds reachable but late is still attempted (a variant's choice).
    attempts_late = False
    #: Whether :meth:`revise` can change a plan (the loop asks only then).
    revises = False

    def __init__(
        self,
        robot: DualPanda,
        settings: SetterSettings,
        gravity: float,
        collision_model: pin.GeometryModel | None = None,
    ) -> None:
        self.robot = robot
        self.settings = settings
        self.gravity = float(gravity)
        self.config = Configuration(robot.model, robot.q_home)
        #: The arms' published limits (``settings.robot_model``'s: the Panda's unless ``fr3``),
        #: also the reference of the command checker in every mode.
        self.motion_limit: MotionLimit = franka_motion_limit(
            robot.model, settings.robot_model, position_margin=settings.position_margin
        )
        #: Collision avoidance of the ``qp`` hierarchy (None when off): velocity dampers on the
        #: setter's pairs of ``collision_model`` (default :func:`robots.setter_collision_model`);
        #: on an FR3 each arm's own links also keep its self-collision margin.
        self.avoidance: CollisionAvoidance | None = None
        if settings.collision_avoidance and settings.solver == "qp":
            self.avoidance = setter_collision_avoidance(
                robot, collision_model, settings.robot_model
            )
        self.chain, self.normal, self.position, self.posture, self.controller = self._build(
            self.config, settings
        )
        self.home_center = self.position.compute_position(self.config)
        self.home_normal = self.normal.compute_normal(self.config)
        self.active_plan: PlanRecord | None = None
        self._position_spline: PositionSpline | None = None
        self._normal_spline: NormalSpline | None = None
        self._spline_start = 0.0
        self._probe: ReachProbe | None = None
        #: An approach choice still being rehearsed: (plan time, plan, first approach, choice).
        self._pending: tuple[float, ImpactPlan, Splines, Deliberation[ApproachChoice]] | None = None

    def _build(
        self, config: Configuration, settings: SetterSettings
    ) -> tuple[RelativePoseTask, NormalTask, PositionTask, PostureTask, VelocityController]:
        chain = self.robot.make_closed_chain_task(config, gain=settings.task_gain)
        normal = NormalTask(config, self.robot.paddle_frame, gain=settings.task_gain)
        position = PositionTask(config, self.robot.paddle_frame, gain=settings.task_gain)
        posture = PostureTask(
            config, gain=settings.posture_gain, max_speed=settings.posture_max_speed
        )
        posture.set_target(self.robot.q_home)
        avoidance = self.avoidance if settings.solver == "qp" else None
        stack = build_priority_stack(
            chain, normal, position, posture if settings.posture else None, settings.ordering,
            avoidance,
        )  # fmt: skip
        controller: VelocityController
        limits: list[Limit] | None = None
        if settings.published_limits and settings.solver == "qp":
            limits = [self.motion_limit]
        if settings.solver == ARM_SPLIT_SOLVER:
            controller = ArmSplitNullspaceController(
                config, stack, self.robot.left_joints, self.robot.right_joints, settings.damping
            )
        else:
            damping = settings.damping if settings.solver == "nullspace" else 0.0
            controller = Controller(
                config, stack, solver=settings.solver, damping=damping, limits=limits
            )
        return chain, normal, position, posture, controller

    def paddle_center(self) -> np.ndarray:
        """Paddle centre now (m, world), shape ``(3,)``."""
        return self.position.compute_position(self.config)

    def paddle_normal(self) -> np.ndarray:
        """Paddle normal now (unit, world), shape ``(3,)``."""
        return self.normal.compute_normal(self.config)

    def probe_copy(self) -> ReachProbe:
        if self._probe is None:
            settings = SetterSettings(
                solver="qp", ordering="normal-first", limits=self.settings.limits,
                posture_speed=self.settings.posture_speed,
            )  # fmt: skip

            def build(config: Configuration) -> tuple[NormalTask, PositionTask, VelocityController]:
                _, normal, position, _, controller = self._build(config, settings)
                return normal, position, controller

            self._probe = ReachProbe(
                self.config.q, self.robot.model, build, self.settings.reach_tolerance
            )
        return self._probe

    def check_reachable(self, point: np.ndarray, normal: np.ndarray) -> tuple[bool, float, float]:
        """Can the arms hold the paddle centre at ``point`` facing ``normal``?

        Answered with the hierarchy itself: a copy of the robot is driven from the current
        configuration to the static targets (normal first, bounded QP) for up to 2 s of
        simulated time in 20 ms steps (with the settings' limits at that period, from rest;
        :class:`~experiments.setter.plan.probe.ReachProbe`).
        Returns (reachable, position error m, normal error rad).
        """
        return finish(self.reachability(point, normal, self.config.q.copy()))

    def reachability(
        self, point: np.ndarray, normal: np.ndarray, q: np.ndarray
    ) -> Steps[tuple[bool, float, float]]:
        """:meth:`check_reachable` from ``q`` (nq,), one probe tick at a time."""
        result = yield from self.probe_copy().holding(q, point, normal)
        return result.reached, result.position_error, result.normal_error

    def wants_plan(self, t: float) -> bool:
        """No plan at time ``t`` (s), or its impact passed :data:`PLAN_EXPIRY` ago (missed)."""
        active = self.active_plan
        return active is None or t > active.impact_time + PLAN_EXPIRY

    def on_impact(self, impact: SensedImpact) -> None:
        """The ball met the paddle: the active plan is done (the next one is made at once)."""
        self.active_plan = None

    def learn_restitution(self, restitution: float) -> None:
        """A new estimate of the ball-paddle restitution (the base setter does not use one)."""

    def plan_for(self, ball: BallState) -> ImpactPlan | None:
        """The next impact from the ball's state (None: no impact ahead)."""
        return plan_impact(
            ball,
            self.paddle_center(),
            self.gravity,
            height_threshold=self.settings.height_threshold,
        )

    def hold(self, point: np.ndarray, normal: np.ndarray) -> tuple[bool, float, float]:
        """Can the arms hold this pose from where they are? (:meth:`holding` at once)."""
        return finish(self.holding(point, normal, self.config.q.copy()))

    def holding(
        self, point: np.ndarray, normal: np.ndarray, q: np.ndarray
    ) -> Steps[tuple[bool, float, float]]:
        """Can the arms hold this pose from ``q``? (:meth:`reachability`; a variant may
        remember), step by step."""
        return (yield from self.reachability(point, normal, q))

    def approaches(self, plan: ImpactPlan) -> list[Splines]:
        """The splines to the plan's impact pose, in the order to try them: the settings'
        approach first, then (Panda limits) the slower ones of
        :data:`~experiments.setter.plan.probe.RETRY_APPROACH_FRACTIONS`."""
        tti = plan.time_to_impact
        approach = max(MIN_APPROACH_TIME, self.settings.approach_fraction * tti)
        if not self.settings.published_limits:
            return [self._splines(plan.point, plan.desired_normal, approach)]
        fractions = (self.settings.approach_fraction, *RETRY_APPROACH_FRACTIONS)
        durations = [max(MIN_APPROACH_TIME, f * tti) for f in fractions]
        return [
            self._splines(plan.point, plan.desired_normal, duration)
            for duration in dict.fromkeys(durations)
            if duration >= approach
        ]

    def end_velocity(self, plan: ImpactPlan) -> np.ndarray | None:
        """The paddle's velocity the plan asks for at its impact (None: any, it holds)."""
        return None

    def replan(self, t: float, ball: BallState) -> PlanRecord | None:
        """Plan the next impact from the ball's state at time ``t``; follow splines to it if
        the arms can reach it (or the settings attempt it anyway), else go home. Returns the
        record (None: no impact ahead).

        With published limits the approach is rehearsed first (:func:`choose_approach`), for at
        most ``settings.planning_budget`` s in this call: a rehearsal that needs longer goes on
        in :meth:`deliberate`, while the arms already follow the first approach (the record
        returned then is provisional: reachable and in time until the verdict)."""
        self._pending = None
        plan = self.plan_for(ball)
        if plan is None:
            self.active_plan = None
            self.go_home(t)
            return None
        candidates = self.approaches(plan)
        if not self.settings.published_limits:
            reachable, position_error, normal_error = self.hold(plan.point, plan.desired_normal)
            choice = ApproachChoice(candidates[0], reachable, True, position_error, normal_error)
            return self._adopt(t, plan, choice, t)
        # with the Panda's limits, can the arms also get there by the impact? (a longer
        # approach, if the first one is too fast for them)
        q, history = self.config.q.copy(), self.controller.history.velocity
        velocity = None if history is None else np.array(history, dtype=float)
        steps = choose_approach(
            self.probe_copy(), q, velocity, plan.time_to_impact, candidates,
            lambda: self.holding(plan.point, plan.desired_normal, q), self.end_velocity(plan),
        )  # fmt: skip
        deliberation = Deliberation(steps, self.settings.planning_budget)
        if deliberation.advance():
            return self._adopt(t, plan, deliberation.answer, t)
        self._pending = (t, plan, candidates[0], deliberation)
        self.active_plan = PlanRecord(t, plan, True, np.nan, np.nan)
        self.follow(t, *candidates[0])
        return self.active_plan

    @property
    def deliberating(self) -> bool:
        """Whether an approach choice is still being rehearsed (:meth:`deliberate`)."""
        return self._pending is not None

    def deliberate(self, t: float) -> PlanRecord | None:
        """Go on rehearsing the pending approach choice for up to the planning budget at time
        ``t`` (s); its record once decided (then the arms keep the first approach, take the
        chosen one, or go home), else None."""
        if self._pending is None or not self._pending[3].advance():
            return None
        start, plan, first, deliberation = self._pending
        self._pending = None
        choice = deliberation.answer
        active = self.active_plan
        if active is not None and active.plan is not plan:  # revised meanwhile: keep it
            plan = active.plan
        on_it = choice.splines is first and active is not None  # the arms follow it already
        return self._adopt(start, plan, choice, t, follow=not on_it)

    def _adopt(
        self, t: float, plan: ImpactPlan, choice: ApproachChoice, now: float, follow: bool = True
    ) -> PlanRecord:
        """The plan made at ``t`` with the probes' verdict ``choice``, decided at ``now``: its
        splines followed from ``t`` (unless not ``follow``: the arms are on them), or home."""
        record = PlanRecord(
            t, plan, choice.reachable and choice.in_time, choice.position_error,
            choice.normal_error, choice.in_time,
        )  # fmt: skip
        attempt = (record.reachable or (self.attempts_late and choice.reachable)) or (
            self.settings.attempt_unreachable
        )
        self.active_plan = record if attempt else None
        if not attempt:
            self.go_home(now)
        elif follow:
            self.follow(t, *choice.splines)
        return record

    def revise(self, t: float, ball: BallState) -> PlanRecord | None:
        """A cheaper re-plan from a better ball estimate at ``t``; None: the plan stands (the
        base setter never revises)."""
        return None

    def go_home(self, t: float) -> None:
        """Track splines back to the home pose (1 s) from time ``t``."""
        self.follow(t, *self._splines(self.home_center, self.home_normal, 1.0))

    def paddle_twist(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The paddle's linear (m/s) and angular (rad/s) velocity under the last command (3,)
        each, world axes; None in the ``ideal`` mode (its splines start from rest, as the
        report's)."""
        if not self.settings.published_limits:
            return None
        jacobian = self.config.get_frame_jacobian(self.robot.paddle_frame)
        twist = jacobian @ self.controller.history.velocity
        return twist[:3], twist[3:]

    def _splines(self, point: np.ndarray, normal: np.ndarray, duration: float) -> Splines:
        twist = self.paddle_twist()
        linear, angular = (None, None) if twist is None else twist
        return (
            PositionSpline(self.paddle_center(), point, duration, linear),
            NormalSpline(self.paddle_normal(), normal, duration, angular),
        )

    def follow(self, t: float, position: PositionSpline, normal: NormalSpline) -> None:
        """Track these splines from time ``t`` (s) on."""
        self._position_spline, self._normal_spline, self._spline_start = position, normal, t

    def set_targets(self, t: float) -> None:
        """Targets of the normal and position tasks at time ``t`` (s), from the splines."""
        if self._position_spline is None or self._normal_spline is None:
            return
        position, velocity = self._position_spline.evaluate(t - self._spline_start)
        normal, angular_velocity = self._normal_spline.evaluate(t - self._spline_start)
        self.position.set_target(position, velocity)
        self.normal.set_target(normal, angular_velocity)

    def command(self, t: float) -> TickResult:
        """One control tick at time ``t``: the targets of the time and the controller's command
        from the current (measured) configuration; the world moves the robot."""
        self.set_targets(t)
        return self.controller.compute_velocity(self.config, self.settings.dt)

    def measure(self, q: np.ndarray) -> None:
        """The joint positions ``q`` (nq,) read back: the kinematics of the next tick."""
        self.config.update(q)
