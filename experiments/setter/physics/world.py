"""The world an episode drives: the robot's joints and the ball, advanced one control period
at a time.

:class:`World` is what the episode loop talks to, and what a real robot's driver could
implement: it reads the measured joint positions and sends one joint-velocity command per
control period. The ball's contact physics lives in the world only; the episode records the
:class:`Impact` entries a step returns. :class:`KinematicWorld` is the ideal world: ``q``
follows the command exactly, the ball flies exactly (:func:`~experiments.setter.physics.ball.step_ball`)
and bounces off the swept paddle (:mod:`~experiments.setter.physics.contact`).

Two optional capabilities, each a small protocol a world may also implement (a real pair does
both): :class:`RobotClock` (the robots keep their own time: each tick's time is theirs) and
:class:`LeadingCommands` (the robots play each command a fixed lead after the state it read,
and say how far the commands still in flight will move them).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from experiments.setter.errors import ScenarioError
from robots import DualPanda
from wbc import Configuration, NormalTask, PositionTask
from wbc.validation import as_positive

from .ball import BallState, BallWorld, step_ball
from .contact import detect_paddle_contact, paddle_bounce
from .scenarios import Throw


@dataclass(frozen=True, eq=False)
class Impact:
    """One ball-paddle impact, as the world's contact physics made it.

    Attributes
    ----------
    t:
        Time of the impact (s).
    point:
        The ball's position at the impact (m, world), ``(3,)``.
    normal:
        The paddle's unit normal at the impact (world), ``(3,)``.
    paddle_velocity:
        The paddle centre's velocity at the impact (m/s, world), ``(3,)``.
    velocity_before, velocity_after:
        The ball's velocity just before and just after the impact (m/s, world), ``(3,)`` each.
    offset:
        Distance from the impact point to the paddle centre (m).
    contact_duration, contact_depth:
        How long the ball touched the paddle (s) and how deep it sank into it (m), for a world
        whose contact takes time (None: an instantaneous bounce).
    """

    t: float
    point: NDArray[np.float64]
    normal: NDArray[np.float64]
    paddle_velocity: NDArray[np.float64]
    velocity_before: NDArray[np.float64]
    velocity_after: NDArray[np.float64]
    offset: float = 0.0
    contact_duration: float | None = None
    contact_depth: float | None = None


@dataclass(frozen=True)
class Reflex:
    """The robot stopped itself: a collision threshold was reached.

    ``t`` (s), the ``arm`` (``left`` / ``right``), the component (``joint1``-``joint7``: an
    external joint torque, N.m; ``fx fy fz`` N / ``tx ty tz`` N.m: the hand's external wrench),
    its signed ``value`` and the ``threshold`` its magnitude reached.
    """

    t: float
    arm: str
    component: str
    value: float
    threshold: float

    def as_dict(self) -> dict[str, float | str]:
        """JSON-friendly form."""
        return {"time": self.t, "arm": self.arm, "component": self.component,
                "value": self.value, "threshold": self.threshold}  # fmt: skip


@dataclass(frozen=True)
class WorldStep:
    """What happened during one control period.

    ``impacts``: the ball-paddle impacts, in time order; ``signals``: per-tick extra columns a
    world measures (e.g. joint torques ``(nq,)``, tracking error), recorded by the log under
    their names (empty for :class:`KinematicWorld`); ``reflex``: the robot stopped itself in
    this period (the episode ends), else None.
    """

    impacts: tuple[Impact, ...] = ()
    signals: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)
    reflex: Reflex | None = None


#: The step of a period without an impact or a signal (shared: a world step is read-only).
NOTHING_HAPPENED = WorldStep(signals=MappingProxyType({}))


class World(Protocol):
    """The robot and the ball, advanced one control period per :meth:`step`.

    ``dt`` is the control period (s): each command holds for ``[t, t + dt)``.
    """

    dt: float

    def reset(self, q: NDArray[np.float64], ball: BallState) -> None:
        """Start from joint positions ``q`` ``(nq,)`` (rad, at rest) and the ball ``ball``."""
        ...

    def joint_positions(self) -> NDArray[np.float64]:
        """The measured joint positions now, ``(nq,)`` (rad)."""
        ...

    def desired_positions(self) -> NDArray[np.float64]:
        """The joint setpoints the robot's servo tracks now, ``(nq,)`` (rad): a Panda's
        ``RobotState.q_d`` (the measured positions for a world that follows commands exactly)."""
        ...

    def ball(self) -> BallState:
        """The true ball now."""
        ...

    def step(self, t: float, q_dot: NDArray[np.float64]) -> WorldStep:
        """Send the joint-velocity command ``q_dot`` ``(nv,)`` (rad/s) for ``[t, t + dt)`` and
        advance the world by one control period."""
        ...


class KinematicWorld:
    """The ideal world: ``q`` integrates the command exactly (``pin.integrate``), the ball flies
    exactly with its table and floor bounces (``ball_world``) and bounces off the paddle.

    The paddle is swept linearly over the period (:func:`detect_paddle_contact`); at a contact
    the ball's velocity relative to the moving paddle is reflected with ``ball_world``'s
    restitution (:func:`~experiments.setter.physics.contact.paddle_bounce`, the one bounce rule), and the
    ball flies the rest of the period.
    """

    def __init__(self, robot: DualPanda, ball_world: BallWorld, dt: float) -> None:
        self.dt = as_positive(dt, "dt", ScenarioError)
        self.robot = robot
        self.ball_world = ball_world
        self.config = Configuration(robot.model, robot.q_home)
        self._position = PositionTask(self.config, robot.paddle_frame)
        self._normal = NormalTask(self.config, robot.paddle_frame)
        self._ball = BallState(np.zeros(3), np.zeros(3))
        self._paddle = self.paddle_pose()

    def paddle_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The paddle's centre (m) and unit normal now (world), ``(3,)`` each."""
        return self._position.compute_position(self.config), self._normal.compute_normal(
            self.config
        )

    def reset(self, q: NDArray[np.float64], ball: BallState) -> None:
        """Start from ``q`` ``(nq,)`` and ``ball``."""
        self.config.update(q)
        self._ball = ball
        self._paddle = self.paddle_pose()

    def joint_positions(self) -> NDArray[np.float64]:
        """The joint positions now, ``(nq,)`` (read-only)."""
        return self.config.q

    def desired_positions(self) -> NDArray[np.float64]:
        """The setpoints: the joint positions, which follow the command exactly."""
        return self.config.q

    def ball(self) -> BallState:
        """The ball now."""
        return self._ball

    def step(self, t: float, q_dot: NDArray[np.float64]) -> WorldStep:
        """Move ``q`` by ``q_dot dt`` and the ball by one period, bouncing it off the paddle."""
        before = self._paddle
        self.config.update(self.config.integrate(q_dot, self.dt))
        self._paddle = self.paddle_pose()
        self._ball, impact = fly_ball(
            self._ball, t, self.dt, self.ball_world, before, self._paddle, self.robot.paddle_radius
        )
        return NOTHING_HAPPENED if impact is None else WorldStep((impact,))


#: A paddle pose: its centre (m) and unit normal (world), (3,) each.
PaddlePose = tuple[NDArray[np.float64], NDArray[np.float64]]


def fly_ball(
    ball: BallState,
    t: float,
    dt: float,
    world: BallWorld,
    before: PaddlePose,
    after: PaddlePose,
    radius: float,
) -> tuple[BallState, Impact | None]:
    """The ball after flying ``[t, t + dt)`` while the paddle (``radius`` m) sweeps linearly
    from the pose ``before`` to ``after`` (:func:`detect_paddle_contact`), bouncing off it with
    ``world``'s restitution (:func:`~experiments.setter.physics.contact.paddle_bounce`, the one bounce
    rule); and the impact, or None."""
    g = world.gravity
    contact = detect_paddle_contact(ball, dt, g, *before, *after, radius)
    if contact is None:
        return step_ball(ball, dt, world), None
    bounce = paddle_bounce(ball, dt, g, contact, world.restitution)
    impact = Impact(
        t + contact.fraction * dt, contact.point, contact.normal, contact.paddle_velocity,
        bounce.at_contact.velocity, bounce.velocity_after, contact.offset,
    )  # fmt: skip
    return bounce.end, impact


def start_world(
    robot: DualPanda,
    throw: Throw,
    ball_world: BallWorld,
    dt: float,
    world: World | None = None,
) -> World:
    """``world`` (default: a :class:`KinematicWorld` of ``ball_world``) reset to the robot's
    home configuration and the thrown ball."""
    world = world if world is not None else KinematicWorld(robot, ball_world, dt)
    if world.dt != dt:
        raise ScenarioError(f"the world's period {world.dt} s must be the setter's dt {dt} s")
    world.reset(robot.q_home, BallState(throw.p0, throw.v0))
    return world


@runtime_checkable
class RobotClock(Protocol):
    """A world whose robots keep their own time (a real pair: a late setter tick cannot hold
    the arms back)."""

    def robot_time(self) -> float:
        """The robots' time since their motion started (s)."""
        ...


@runtime_checkable
class LeadingCommands(Protocol):
    """A world whose robots play each tick's command ``command_lead`` s after the state the
    tick read (a pair's arm cycles): the setter asks its targets for that time, and works where
    the commands already sent will have moved the arms (:meth:`in_flight`)."""

    #: How long after the state a tick read its command plays (s).
    command_lead: float

    def in_flight(self) -> NDArray[np.float64]:
        """How far (nq,) rad the commands sent and not yet played move the arms."""
        ...


def robot_clock(world: World) -> Callable[[], float] | None:
    """The world's own clock (s since its motion started) for a :class:`RobotClock` world;
    None: the world's time is the count of its control ticks."""
    return world.robot_time if isinstance(world, RobotClock) else None


def command_lead(world: World) -> tuple[float, Callable[[], NDArray[np.float64]] | None]:
    """A :class:`LeadingCommands` world's lead (s) and in-flight displacement; else ``(0, None)``."""
    if isinstance(world, LeadingCommands):
        return float(world.command_lead), world.in_flight
    return 0.0, None


def tick_time(world: World, k: int) -> float:
    """The time (s) of control tick ``k``: ``k dt``, or the robots' time now for a world that
    keeps its own clock (:func:`robot_clock`)."""
    clock = robot_clock(world)
    return k * world.dt if clock is None else clock()
