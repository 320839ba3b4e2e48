"""The setter's :class:`~experiments.setter.world.World` over a robot driver: ``--sim franka``.

:class:`DriverWorld` runs every control period as one libfranka cycle of
:class:`~experiments.franka.driver.FrankaPair`: ``write`` the command, ``read`` both arms' states;
the setter reads back the arms' ``q`` and ``q_d``. The arms are the simulated ones
(:class:`~experiments.franka.sim_arms.SimulatedPair`); the ball, its impacts and the physics'
signals are the simulator's, logged as ``--sim mujoco`` logs them, together with each cycle's
``Duration`` (the ``cycle_period`` column, s). A reflex ends the episode as in MuJoCo; any other
stop of the arms raises :class:`~experiments.franka.errors.RobotStoppedError`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from experiments.setter.ball import BallState
from experiments.setter.world import Reflex, WorldStep

from .arm_state import PairCycle
from .driver import FrankaPair
from .errors import RobotStoppedError, StopReason
from .sim_arms import SimulatedPair


class DriverWorld:
    """Simulated Pandas through the Franka driver, one cycle per control period."""

    def __init__(self, driver: FrankaPair, arms: SimulatedPair) -> None:
        self.driver = driver
        self.arms = arms
        self.dt = arms.world.dt
        self.cycle: PairCycle | None = None

    def reset(self, q: NDArray[np.float64], ball: BallState) -> None:
        """Place the simulated arms at ``q`` (14,) with ``ball``, then start the motion."""
        self.arms.reset(q, ball)
        self.cycle = self.driver.start()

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
        """The simulated ball now (the simulator's truth: the camera model reads it)."""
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
            step = self.arms.last_step
            reflex = step.reflex or Reflex(t, stopped.arm, stopped.message, math.nan, math.nan)
            return WorldStep(step.impacts, step.signals, reflex)
        step = self.arms.last_step
        signals = {**step.signals, "cycle_period": np.array([self.cycle.period])}
        return WorldStep(step.impacts, signals, step.reflex)

    def finish(self) -> None:
        """The motion's last command: zero velocity, ``motion_finished`` (the arms at rest)."""
        if self.driver.running:
            self.driver.write(np.zeros(14), finished=True)
