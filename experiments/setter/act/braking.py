"""Bring the arms to rest at the end of an episode without opening the closed chain.

A real Panda requires a motion to end at rest: the last command exactly zero, reached within
the acceleration and jerk limits. :meth:`wbc.MotionLimit.braking_command` brakes every joint on
its own, which ignores the closed chain: from full speed it takes ~70 ticks and the two hands
drift apart by centimetres. :class:`ChainAwareBrake` instead keeps a two-level hierarchy
running under the same motion limit (and the robot's own command history):

1. the closed chain (the setter's task);
2. *stop*: ``q_dot`` = the joint-wise braking command (``J = I``), met as closely as the chain
   allows.

So each tick brakes as hard as the limits allow in the directions the chain leaves free. Once
every joint is slower than :data:`FINAL_SPEED`, the last few ticks are the joint-wise braking
commands themselves, which land on exactly zero velocity and acceleration (the chain moves by
at most ~``FINAL_SPEED * dt`` per tick then).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wbc import Configuration, Controller, MotionLimit, RelativePoseTask, Task, VelocityController

#: Below this speed on every joint (rad/s) the joint-wise braking takes over for the last ticks.
FINAL_SPEED = 0.02
#: Safety cap on the chain-aware phase (s of braking); the joint-wise braking then finishes.
MAX_CHAIN_AWARE_TIME = 2.0
#: Safety cap on the whole braking (ticks).
MAX_BRAKING_TICKS = 20_000


class StopTask(Task):
    """``q_dot = command`` on every joint (``J = I``): the command is set before each tick."""

    def __init__(self, config: Configuration) -> None:
        super().__init__(0.0, "stop", config.model)
        self.dimension = config.nv
        self._identity = np.eye(config.nv)
        self._identity.setflags(write=False)
        self.command = np.zeros(config.nv)

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """No error of its own: zero (nv,)."""
        return np.zeros(self.dimension)

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """The identity (nv, nv)."""
        return self._identity

    def compute_desired_velocity(self, config: Configuration) -> NDArray[np.float64]:
        """The command to follow (nv,)."""
        return self.command.copy()


@dataclass(frozen=True)
class BrakeTick:
    """One braking command and how it was made (``chain_aware``: by the hierarchy)."""

    q_dot: NDArray[np.float64]
    chain_aware: bool
    solved: bool


class ChainAwareBrake:
    """Brakes ``controller``'s robot to rest under ``limit``, keeping ``chain`` closed.

    The brake shares ``controller.history`` (the commands the robot actually received), so the
    first braking command continues the episode's stream within the limits.
    """

    def __init__(
        self,
        config: Configuration,
        chain: RelativePoseTask,
        limit: MotionLimit,
        controller: VelocityController,
        dt: float,
    ) -> None:
        self.config = config
        self.limit = limit
        self.dt = float(dt)
        self.stop = StopTask(config)
        self.controller = Controller(config, [chain, self.stop], limits=[limit])
        self.history = controller.history
        self.controller.history = self.history
        self.ticks = 0

    @property
    def at_rest(self) -> bool:
        """The last command and its difference are exactly zero."""
        return not np.any(self.history.velocity) and not np.any(self.history.acceleration)

    def step(self) -> BrakeTick:
        """One braking tick: the command (recorded in the history); ``config`` not moved."""
        braking = self.limit.braking_command(self.config, self.dt, self.history)
        slow = float(np.max(np.abs(self.history.velocity))) < FINAL_SPEED
        self.ticks += 1
        if slow or self.ticks * self.dt > MAX_CHAIN_AWARE_TIME:
            self.history.record(braking, self.dt)
            return BrakeTick(braking, chain_aware=False, solved=True)
        self.stop.command = braking
        result = self.controller.compute_velocity(self.config, self.dt)
        return BrakeTick(result.q_dot, chain_aware=True, solved=bool(result.solution.solved))
