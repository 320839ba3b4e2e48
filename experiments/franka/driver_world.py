"""The setter's :class:`~experiments.setter.world.World` over a robot driver: ``--sim franka``
and ``--robot-ip``.

:class:`DriverWorld` runs every control period as one libfranka cycle of
:class:`~experiments.franka.driver.FrankaPair`: ``write`` the command, ``read`` both arms' states;
the setter reads back the arms' ``q`` and ``q_d``, and each cycle's ``Duration`` is logged (the
``cycle_period`` column, s). A reflex ends the episode as in MuJoCo; any other stop of the arms
raises :class:`~experiments.franka.errors.RobotStoppedError`.

With simulated arms (:class:`~experiments.franka.sim_arms.SimulatedPair`) the ball, its impacts
and the physics' signals are the simulator's, logged as ``--sim mujoco`` logs them. With real
arms there is no ball: no ball sensor is wired to the setter yet, so a real pair runs the dry
run that docs/real-robot.md asks for before any ball (the setter holds the paddle, the chain
closed, the reflex armed), starting where the arms stand.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from experiments.setter.ball import BallState
from experiments.setter.errors import ScenarioError
from experiments.setter.world import Reflex, WorldStep

from .arm_state import PairCycle
from .driver import FrankaPair
from .errors import RobotStoppedError, StopReason
from .panda import CYCLE
from .sim_arms import SimulatedPair

#: Real arms must start this close (rad, every joint) to the setter's home configuration.
START_TOLERANCE = 0.05
#: The ball of a run without a ball sensor: at rest on the floor.
NO_BALL = BallState(np.array([0.0, 0.0, -10.0]), np.zeros(3))


class DriverWorld:
    """Pandas through the Franka driver, one cycle per control period; ``arms``: the simulated
    pair the driver is bound to, or None for real arms."""

    def __init__(self, driver: FrankaPair, arms: SimulatedPair | None = None) -> None:
        self.driver = driver
        self.arms = arms
        self.dt = CYCLE
        self.cycle: PairCycle | None = None

    def reset(self, q: NDArray[np.float64], ball: BallState) -> None:
        """Start the motion at ``q`` (14,) rad: simulated arms are placed there with ``ball``;
        real arms must already stand there (within :data:`START_TOLERANCE` rad)."""
        if self.arms is not None:
            self.arms.reset(q, ball)
        self.cycle = self.driver.start()
        if self.arms is None:
            away = float(np.max(np.abs(self.cycle.joined("q") - np.asarray(q))))
            if away > START_TOLERANCE:
                self.driver.stop()
                raise ScenarioError(
                    f"the arms stand {away:.3f} rad from the setter's home configuration (at "
                    f"most {START_TOLERANCE} rad): move them there first (docs/real-robot.md)"
                )

    def _cycle(self) -> PairCycle:
        if self.cycle is None:
            raise RuntimeError("the motion has not started: call reset() first")
        return self.cycle

    def joint_positions(self) -> NDArray[np.float64]:
        """The arms' measured ``q`` (14,) rad this cycle."""
        return self._cycle().joined("q")

    def desired_positions(self) -> NDArray[np.float64]:
        """The arms' own setpoints ``q_d`` (14,) rad this cycle."""
        return self._cycle().joined("q_d")

    def ball(self) -> BallState:
        """The simulated ball now (the simulator's truth: the camera model reads it); real
        arms: no ball (at rest on the floor, far below the paddle)."""
        if self.arms is None:
            return NO_BALL
        return self.arms.world.ball()

    def step(self, t: float, q_dot: NDArray[np.float64]) -> WorldStep:
        """Write ``q_dot`` (14,) rad/s, read the next cycle; the simulator's impacts and
        signals, plus ``cycle_period`` (1,) s."""
        try:
            self.driver.write(q_dot)
            self.cycle = self.driver.read()
        except RobotStoppedError as stopped:
            if stopped.reason is not StopReason.REFLEX:
                raise
            step = self._simulated()
            reflex = step.reflex or Reflex(t, stopped.arm, stopped.message, math.nan, math.nan)
            return WorldStep(step.impacts, step.signals, reflex)
        step = self._simulated()
        signals = {**step.signals, "cycle_period": np.array([self.cycle.period])}
        return WorldStep(step.impacts, signals, step.reflex)

    def _simulated(self) -> WorldStep:
        """The simulator's impacts, signals and reflex of the last cycle (none: real arms)."""
        return self.arms.last_step if self.arms is not None else WorldStep()

    def finish(self) -> None:
        """The motion's last command: zero velocity, ``motion_finished`` (the arms at rest)."""
        if self.driver.running:
            self.driver.write(np.zeros(14), finished=True)
