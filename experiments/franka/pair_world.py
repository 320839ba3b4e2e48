"""The setter's :class:`~experiments.setter.physics.world.World` over a pair of arm processes
(``--robot-ip``): the episode loop runs in the main process at the setter's own rate and never
waits inside an arm's cycle.

:meth:`PairWorld.step` turns the setter's command into each arm's setpoint and returns at the
next setter tick of the robots' clock:

- the setter's clock is the robots' time: each tick is stamped, in each arm's own clock, with
  the time of the state the tick was computed from, and the next tick waits until both arms'
  clocks have moved on by ``dt`` from it (the two controls run their own clocks, which drift:
  franka-sim's by up to 6% under load, so a common origin would age the faster arm's setpoints
  until its watchdog fired);
- the setpoint is the ramp from the previous command to the new one over the tick,
  ``v = q_dot_{k-1}``, ``a = (q_dot_k - q_dot_{k-1}) / dt``, stamped ``t0_i + t``: on time, the
  arm's velocity is continuous and its acceleration the setter's own (within the limits the
  setter's QP keeps); late, the arm goes on at constant acceleration for a while, as the robot
  itself extrapolates a lost command, and the next setpoint is blended in (arm_cycle);
- then it reads both arms' newest states.

With a virtual ball (``--virtual-ball``) the ball flies here, in the main process, and bounces
off the paddle placed by the robots' ``q_d`` (:func:`~experiments.setter.physics.world.fly_ball`), the
position each arm's joint impedance holds it at (within about a milliradian on a real FR3; the
FCI emulator's measured ``q`` runs on another clock than its ``q_d`` under load:
docs/real-robot.md); the setter sees it only through :attr:`PairWorld.sensor`'s frames. Without it the ball rests on the
floor (the dry run).

A stop of either arm raises :class:`~experiments.franka.errors.RobotStoppedError`; Ctrl-C or
SIGTERM (:class:`StopSignals`) raises :class:`RunInterruptedError` at the next tick.
"""

from __future__ import annotations

import signal
import time
from collections import deque
from types import FrameType

import numpy as np
from numpy.typing import NDArray

from experiments.setter.errors import EpisodeHaltedError, ScenarioError
from experiments.setter.physics.ball import BallState, BallWorld
from experiments.setter.physics.world import NOTHING_HAPPENED, PaddlePose, WorldStep, fly_ball
from experiments.setter.sense.ball_sensor import VirtualBallSensor
from experiments.setter.sense.sensing import CameraSettings
from robots import DualPanda
from wbc import Configuration, NormalTask, PositionTask

from .arm_cycle import LEAD, ramp_displacement
from .pair import ArmPair, Published
from .shared import JOINTS, RING, Setpoint

#: The arms must start this close (rad, every joint) to the setter's home configuration.
START_TOLERANCE = 0.05
#: The ball of a run without a ball: at rest on the floor.
NO_BALL = BallState(np.array([0.0, 0.0, -10.0]), np.zeros(3))


def play_margin(velocity: NDArray[np.float64], dt: float) -> float:
    """How far (rad) a joint can move between the state a setter tick reads and the end of
    the tick's command on the arm: :data:`~.arm_cycle.LEAD` plus two setter periods ``dt`` (s)
    at the fastest joint's flat velocity limit ``velocity`` (7,) rad/s. The setter keeps its
    joint ranges and the FR3's position-based velocity envelope that far inside (the robot
    judges the envelope where the arm is when the command arrives: 1.4% over it without)."""
    return float(np.max(velocity)) * (LEAD + 2.0 * dt)


def ramp_setpoint(
    stamp: float, previous: NDArray[np.float64], q_dot: NDArray[np.float64], dt: float
) -> Setpoint:
    """A setter tick's setpoint for one arm: from the arm's clock ``stamp`` (s, the state the
    tick read) the ramp from the tick's previous command ``previous`` to its new one ``q_dot``
    (7,) rad/s over the setter's period ``dt`` (s), its duration."""
    return Setpoint(stamp, np.array(previous, dtype=float), (q_dot - previous) / dt, dt)


class InFlight:
    """What one arm has been sent and not yet played: its ramps (:class:`Setpoint`, newest
    last), which the arm plays ``lead`` s (:data:`~.arm_cycle.LEAD`) behind their stamps."""

    def __init__(self, lead: float = LEAD) -> None:
        self.lead = float(lead)
        self.ramps: deque[Setpoint] = deque(maxlen=RING)

    def add(self, setpoint: Setpoint) -> None:
        """A ramp just written."""
        self.ramps.append(setpoint)

    def clear(self) -> None:
        """Before a motion."""
        self.ramps.clear()

    def displacement(self, t: float) -> NDArray[np.float64]:
        """How far (7,) rad the ramps move the arm between the state of time ``t`` (s, the arm's
        clock) and the play of a ramp stamped ``t``: their reference's integral over
        ``[t - lead, t]`` (:func:`~.arm_cycle.ramp_displacement`), each ramp until the next
        one's stamp (newest first: the few within the lead)."""
        moved = np.zeros(JOINTS)
        since, until = t - self.lead, t
        for ramp in reversed(self.ramps):
            if until <= since:
                break
            start, end = max(ramp.t0, since), min(t, until)
            if end > start:
                moved += ramp_displacement(ramp, start, end)
            until = ramp.t0
        return moved

    @staticmethod
    def joined(flights: list[InFlight], times: list[float]) -> NDArray[np.float64]:
        """Both arms' :meth:`displacement` (14,) rad, each at its own clock's ``times`` (s)."""
        return np.concatenate([f.displacement(t) for f, t in zip(flights, times, strict=True)])


class RunInterruptedError(EpisodeHaltedError):
    """Ctrl-C (SIGINT) or SIGTERM reached the main process: ``name`` says which. In an episode
    it ends the control ticks (``ended``: ``interrupted``) and the log is kept."""

    ending = "interrupted"

    def __init__(self, name: str) -> None:
        self.name = name
        super().__init__(f"{name}: the run was interrupted")


class StopSignals:
    """SIGINT and SIGTERM noted, not raised, while installed (``with StopSignals() as s``): the
    pair's world raises :class:`RunInterruptedError` at its next tick, outside any arm's cycle."""

    def __init__(self) -> None:
        self.received: str | None = None
        self._previous: dict[int, object] = {}

    def __enter__(self) -> StopSignals:
        for number in (signal.SIGINT, signal.SIGTERM):
            self._previous[number] = signal.signal(number, self._note)
        return self

    def _note(self, number: int, frame: FrameType | None) -> None:
        self.received = self.received or signal.Signals(number).name

    def __exit__(self, *exc: object) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, handler)  # type: ignore[arg-type]

    def check(self) -> None:
        """Raise :class:`RunInterruptedError` once a signal was noted."""
        if self.received is not None:
            raise RunInterruptedError(self.received)


class VirtualBall:
    """A ball flying in the main process, bouncing off the paddle where the joint positions it
    is given put it (``robot``'s model; :class:`PairWorld` gives the robots' ``q_d``) in
    ``ball_world``, on its own clock: :attr:`time` (s) is how far it has flown."""

    def __init__(self, robot: DualPanda, ball_world: BallWorld) -> None:
        self.robot, self.ball_world = robot, ball_world
        self.config = Configuration(robot.model, robot.q_home)
        self._position = PositionTask(self.config, robot.paddle_frame)
        self._normal = NormalTask(self.config, robot.paddle_frame)
        self.state = NO_BALL
        self.paddle = self.pose(robot.q_home)
        self.time = 0.0

    def pose(self, q: NDArray[np.float64]) -> PaddlePose:
        """The paddle's centre and normal at ``q`` (14,)."""
        self.config.update(q)
        return self._position.compute_position(self.config), self._normal.compute_normal(
            self.config
        )

    def reset(self, q: NDArray[np.float64], ball: BallState) -> None:
        """The paddle at ``q``, the ball ``ball``, at time 0."""
        self.paddle, self.state, self.time = self.pose(q), ball, 0.0

    def fly_to(self, t: float, q: NDArray[np.float64]) -> WorldStep:
        """Fly from :attr:`time` to ``t`` (s) while the paddle moves to where ``q`` (14,) puts
        it (nothing when ``t`` is not later)."""
        if t <= self.time:
            return NOTHING_HAPPENED
        after = self.pose(q)
        self.state, impact = fly_ball(
            self.state, self.time, t - self.time, self.ball_world, self.paddle, after,
            self.robot.paddle_radius,
        )  # fmt: skip
        self.paddle, self.time = after, t
        return NOTHING_HAPPENED if impact is None else WorldStep((impact,))


class PairWorld:
    """Two arm processes as the setter's world (module docstring). ``pair``: started,
    configured and homed; ``dt``: the setter's period (s); ``ball``: a virtual ball (None: the
    dry run) seen through ``camera``; ``stall``: a test hook, ``(t, seconds)``: the main process
    sleeps once, at the first tick at or after ``t``."""

    def __init__(
        self,
        pair: ArmPair,
        dt: float,
        signals: StopSignals,
        ball: VirtualBall | None = None,
        camera: CameraSettings | None = None,
        seed: int = 0,
        stall: tuple[float, float] | None = None,
    ) -> None:
        self.pair, self.dt, self.signals, self.virtual = pair, dt, signals, ball
        self.sensor = (
            None if ball is None else VirtualBallSensor(self.ball, camera or CameraSettings(), seed)
        )
        self.stall = stall
        self.states: list[Published] = []
        self._previous = np.zeros(14)
        #: The impacts so far (the summary's count survives an interrupted run).
        self.impacts = 0
        self.ticks = 0
        self._started = False
        self._origins: list[float] = []
        self._returned: float | None = None
        #: Each arm's ramps not yet played, and how long after a tick's state its ramp plays.
        self.flights = [InFlight(), InFlight()]
        self.command_lead = LEAD
        #: The longest the setter took between two steps (s, wall clock).
        self.setter_time_max = 0.0
        #: What ended the episode in a step (an arm's stop, a signal), else None.
        self.halt: EpisodeHaltedError | None = None

    def reset(self, q: NDArray[np.float64], ball: BallState) -> None:
        """Check that both arms stand at ``q`` (14,) (homed); both motions start at the first
        :meth:`step` (the setter's first plan takes longer than a tick)."""
        self.states = states = self.pair.read()
        measured = np.concatenate([state.field("q") for state in states])
        away = float(np.max(np.abs(measured - np.asarray(q))))
        if away > START_TOLERANCE:
            raise ScenarioError(
                f"the arms stand {away:.3f} rad from the setter's home configuration (at most "
                f"{START_TOLERANCE} rad): home them first (docs/real-robot.md)"
            )
        self._started = False
        self._previous = np.zeros(14)
        if self.virtual is not None:
            self.virtual.reset(self.desired_positions(), ball)

    def _joined(self, name: str) -> NDArray[np.float64]:
        return np.concatenate([state.field(name) for state in self.states])

    def joint_positions(self) -> NDArray[np.float64]:
        """Both arms' newest measured ``q`` (14,) rad."""
        return self._joined("q")

    def desired_positions(self) -> NDArray[np.float64]:
        """Both arms' newest setpoints ``q_d`` (14,) rad."""
        return self._joined("q_d")

    def in_flight(self) -> NDArray[np.float64]:
        """How far (14,) rad the ramps already sent move the arms before the next tick's ramp
        plays (:class:`InFlight`, each arm on its own clock)."""
        return InFlight.joined(self.flights, [s.time for s in self.states])

    def ball(self) -> BallState:
        """The virtual ball now (the dry run: at rest on the floor)."""
        return NO_BALL if self.virtual is None else self.virtual.state

    def step(self, t: float, q_dot: NDArray[np.float64]) -> WorldStep:
        """Write the setpoints of tick ``t``, wait for the robots' ``t + dt``, read them. An
        arm's stop or a signal raises its :class:`EpisodeHaltedError`, also kept in :attr:`halt`."""
        try:
            return self._step(t, q_dot)
        except EpisodeHaltedError as halted:
            self.halt = halted
            raise

    def _step(self, t: float, q_dot: NDArray[np.float64]) -> WorldStep:
        self.signals.check()
        now = time.perf_counter()
        if self._returned is not None:  # the setter's own time since the last step returned
            self.setter_time_max = max(self.setter_time_max, now - self._returned)
        if not self._started:
            self._started = True
            self.states = self.pair.start_motion()
            for flight in self.flights:
                flight.clear()
            self._origins = [s.time for s in self.states]
        stamps = [s.time for s in self.states]  # tick t in each arm's own clock
        if self.stall is not None and t >= self.stall[0]:
            time.sleep(self.stall[1])
            self.stall = None
        q_dot = np.asarray(q_dot, dtype=float)
        for i, stamp in enumerate(stamps):
            joints = slice(7 * i, 7 * i + 7)
            setpoint = ramp_setpoint(stamp, self._previous[joints], q_dot[joints], self.dt)
            self.pair.write(i, setpoint)
            self.flights[i].add(setpoint)
        self._previous = q_dot.copy()
        while True:
            self.pair.check_alive()
            states = self.pair.newest()
            if all(s.time >= a + self.dt - 1e-9 for s, a in zip(states, stamps, strict=True)):
                break
            self.signals.check()
            time.sleep(0.0002)
        self.states = states
        self.ticks += 1
        self._returned = time.perf_counter()
        step = NOTHING_HAPPENED
        if self.virtual is not None:  # the ball flies the robots' time, late ticks included
            step = self.virtual.fly_to(self.robot_time(), self.desired_positions())
            self.impacts += len(step.impacts)
        signals = {
            "success_rate": np.array([s.field("success_rate")[0] for s in states]),
            "O_F_ext_hat_K": self._joined("wrench_ext"),
            "tau_ext_hat_filtered": self._joined("tau_ext"),
        }
        return WorldStep(step.impacts, signals)

    def robot_time(self) -> float:
        """The robots' time since the motion started (s), the slower arm's: the episode loop's
        clock on a pair (a late setter tick finds the arms, and the virtual ball, moved on);
        0 before the motion starts."""
        if not self._started:
            return 0.0
        return min(s.time - o for s, o in zip(self.states, self._origins, strict=True))

    def finish(self) -> None:
        """Both arms ramp to zero and finish their motions."""
        self.pair.stop_motion()
