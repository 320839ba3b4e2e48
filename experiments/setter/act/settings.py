"""How the ball setter is built: its settings and its priority stack as plain data."""

from __future__ import annotations

from dataclasses import dataclass

from experiments.setter.errors import ScenarioError
from wbc import (
    SOLVERS,
    CollisionAvoidance,
    Level,
    NormalTask,
    PositionTask,
    PostureTask,
    RelativePoseTask,
)
from wbc.validation import as_nonnegative, as_positive

#: Orderings of the secondary and tertiary levels.
ORDERINGS = ("normal-first", "position-first")
#: The report's own construction (arm 2's columns, arm 1 through the closed chain), beside
#: wbc's solvers; see :mod:`experiments.setter.act.report_nullspace`.
ARM_SPLIT_SOLVER = "nullspace-arm-split"
#: Solver names accepted by :class:`SetterSettings`: wbc's and the report's arm-split variant.
SETTER_SOLVERS = (*SOLVERS, ARM_SPLIT_SOLVER)
#: Joint limits of the ``qp`` hierarchy: ``panda`` (the Panda's published position, velocity,
#: acceleration and jerk limits, :class:`~wbc.MotionLimit`: commands a real Panda accepts),
#: ``fr3`` (the FR3's, with its position-based velocity envelope: commands a real FR3 accepts)
#: or ``ideal`` (the model's position and velocity limits only: the report's idealised arms).
LIMIT_MODES = ("panda", "fr3", "ideal")
#: The limit modes that are a Franka generation's published limits (the rest: ``ideal``).
PUBLISHED_LIMITS = ("panda", "fr3")
#: What the setter reads back each tick (docs/squeeze.md): ``chain-setpoint`` (the default: the
#: paddle's tasks on the measured joint positions ``RobotState.q``, the closed chain closed on
#: the servos' setpoints ``RobotState.q_d``, so the two arms' setpoints stay consistent with the
#: rigid paddle), ``setpoint`` (everything on ``q_d``) or ``measured`` (everything on ``q``).
#: The three agree in the kinematic world.
FEEDBACKS = ("chain-setpoint", "setpoint", "measured")


@dataclass(frozen=True)
class SetterSettings:
    """How the setter is built (defaults: the original program's values, facts file).

    ``ordering`` puts the normal (report) or the position level second; ``posture`` turns the
    fourth level on/off; ``solver`` is ``"qp"`` (lexicographic ProxQP with joint limits) or
    ``"nullspace"`` (the report's damped projections, gamma = ``damping``); ``approach_fraction``
    is the share of the time to impact the paddle takes to reach its targets before holding.
    ``posture_speed`` (rad/s; None: unbounded) bounds the posture level's correction in the
    ``qp`` hierarchy with a Franka's published limits (:attr:`posture_max_speed`;
    docs/squeeze.md, "No lunge past the reflex"): far from home the posture moves the arms'
    redundancy at that speed in its fastest joint, not at the joints' velocity limits, whose
    servo lag squeezes the paddle.
    ``solver`` may also be ``"nullspace-arm-split"``: the report's damped projections with the
    secondary/tertiary velocities built from arm 2's columns and mapped to arm 1 through the
    chain (report III.B-C). ``attempt_unreachable`` tracks a plan even when the reachability
    probe says the arms cannot meet it (the hierarchy then sacrifices its lower levels); by
    default such a throw is not attempted. ``limits`` is ``"panda"`` (:data:`LIMIT_MODES`):
    the ``qp`` hierarchy's box is the Panda's :class:`~wbc.MotionLimit`, so every command is one
    a real Panda accepts (the null-space solvers have no box: their commands are only checked);
    ``"fr3"`` the same with the FR3's published limits and velocity envelope.
    ``collision_avoidance`` puts velocity dampers on the setter's collision pairs (arm vs arm,
    table, paddle, obstacles; :func:`robots.setter_collision_avoidance`) into the top level,
    beside the closed chain (``qp`` only: the null-space solvers have no inequality rows).
    ``feedback`` is what the setter reads back after each tick (:data:`FEEDBACKS`).
    ``position_margin`` (rad) keeps the ``qp`` box's joint ranges and velocity envelope that far
    inside the published ones (on a pair: how far a joint can move between the state a tick
    reads and the time its command is played, :func:`experiments.franka.pair_world.play_margin`).
    ``planning_budget`` (s, wall clock; None: no limit) is how long one tick may rehearse a new
    plan's approach (:meth:`~experiments.setter.act.setter.BallSetter.deliberate`): on a pair, whose
    robots do not wait for the setter, a long rehearsal goes on over the next ticks instead.
    """

    ordering: str = "normal-first"
    posture: bool = True
    solver: str = "qp"
    task_gain: float = 20.0
    posture_gain: float = 10.0
    posture_speed: float | None = 0.5
    damping: float = 0.1
    dt: float = 0.002
    height_threshold: float = 1.5
    approach_fraction: float = 0.5
    reach_tolerance: float = 0.02
    attempt_unreachable: bool = False
    limits: str = "panda"
    collision_avoidance: bool = True
    feedback: str = "chain-setpoint"
    position_margin: float = 1e-6
    planning_budget: float | None = None

    @property
    def published_limits(self) -> bool:
        """Whether ``limits`` is a Franka generation's published limits (not ``ideal``)."""
        return self.limits in PUBLISHED_LIMITS

    @property
    def robot_model(self) -> str:
        """The Franka generation whose limits bound and check the commands: ``limits`` when it
        is one (``panda`` / ``fr3``), the Panda for ``ideal`` (the report's arms)."""
        return self.limits if self.published_limits else "panda"

    @property
    def posture_max_speed(self) -> float | None:
        """The posture task's ``max_speed`` (rad/s): ``posture_speed`` for the ``qp`` hierarchy
        with a Franka's published limits, whose box would clip a faster posture to the joints'
        velocity limits; else None, the report's unbounded ``posture_gain * (q_home - q)`` (the
        ``ideal`` arms, and the null-space solvers, which have no box)."""
        bounded = self.published_limits and self.solver == "qp"
        return self.posture_speed if bounded else None

    def __post_init__(self) -> None:
        if self.posture_speed is not None:
            as_positive(self.posture_speed, "posture_speed", ScenarioError)
        if self.feedback not in FEEDBACKS:
            raise ScenarioError(
                f"unknown feedback {self.feedback!r}; valid feedbacks are: {', '.join(FEEDBACKS)}"
            )
        if self.ordering not in ORDERINGS:
            raise ScenarioError(
                f"unknown ordering {self.ordering!r}; valid orderings are: {', '.join(ORDERINGS)}"
            )
        if self.limits not in LIMIT_MODES:
            raise ScenarioError(
                f"unknown limits {self.limits!r}; valid limits are: {', '.join(LIMIT_MODES)}"
            )
        if self.solver not in SETTER_SOLVERS:
            raise ScenarioError(
                f"unknown solver {self.solver!r}; valid solvers are: {', '.join(SETTER_SOLVERS)}"
            )
        for name in ("task_gain", "posture_gain", "damping", "position_margin"):
            as_nonnegative(getattr(self, name), name, ScenarioError)
        for name in ("dt", "reach_tolerance"):
            as_positive(getattr(self, name), name, ScenarioError)
        if self.planning_budget is not None:
            as_positive(self.planning_budget, "planning_budget", ScenarioError)
        if not 0.0 < self.approach_fraction <= 1.0:
            raise ScenarioError(
                f"approach_fraction must be in (0, 1], got {self.approach_fraction}"
            )


def build_priority_stack(
    chain: RelativePoseTask,
    normal: NormalTask,
    position: PositionTask,
    posture: PostureTask | None,
    ordering: str,
    avoidance: CollisionAvoidance | None = None,
) -> list[Level]:
    """The priority stack as plain data: closed chain (with the collision avoidance's rows, if
    given, in the same top level), then normal/position in ``ordering``, then posture (if
    given)."""
    middle = [normal, position] if ordering == "normal-first" else [position, normal]
    top = Level.of([chain] if avoidance is None else [chain, avoidance], "closed_chain")
    lower = [*middle] + ([posture] if posture is not None else [])
    return [top, *(Level.of(task) for task in lower)]
