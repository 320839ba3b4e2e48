"""What the setter reads back from the world after each tick (docs/squeeze.md).

A Panda reports both its measured joint positions ``q`` and its servo's setpoints ``q_d``
(``RobotState``). :class:`ReadBack` gives the setter the configuration its settings'
``feedback`` asks for (:data:`~experiments.setter.act.settings.FEEDBACKS`):

- ``chain-setpoint``: the measured ``q``, with the closed chain closed on ``q_d``. The chain
  task's target is shifted by the measured minus the setpoints' relative placement of the hands,
  so the task's error at ``q`` is the chain error of the setpoints, and the command drives the
  two arms' setpoints to a pose the rigid paddle allows;
- ``setpoint``: ``q_d`` for everything;
- ``measured``: ``q`` for everything (the chain closed where the weld already holds it).

A world whose arms play each tick's command a fixed lead after the state it read
(:class:`~experiments.setter.physics.world.LeadingCommands`: a pair's arm cycles) shifts both by what the commands already sent but not
yet played will move them (``in_flight()``, (nq,) rad): the setter then works where the arms
will be when its new command plays, and the loop asks its targets for that time
(``t + command_lead``), so the arms' lead adds no lag to the set.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from experiments.setter.physics.world import World, command_lead
from wbc import Configuration

from .setter import BallSetter


class ReadBack:
    """Reads the world back into ``setter`` after each tick (module docstring)."""

    def __init__(self, setter: BallSetter) -> None:
        self.setter = setter
        self.feedback = setter.settings.feedback
        self._setpoints: Configuration | None = None
        self._world: World | None = None
        self._flight: Callable[[], np.ndarray] | None = None

    def __call__(self, world: World) -> None:
        """Update the setter's configuration (and, for ``chain-setpoint``, its chain's target)."""
        setter = self.setter
        if world is not self._world:  # a LeadingCommands world's in-flight shift, found once
            self._world, (_, self._flight) = world, command_lead(world)
        ahead = None if self._flight is None else self._flight()

        def shifted(q: np.ndarray) -> np.ndarray:
            return q if ahead is None else q + ahead

        if self.feedback == "setpoint":
            setter.measure(shifted(world.desired_positions()))
            return
        setter.measure(shifted(world.joint_positions()))
        if self.feedback == "chain-setpoint":
            self.close_chain_on(shifted(world.desired_positions()))

    def close_chain_on(self, setpoints: np.ndarray) -> None:
        """Make the closed chain's error at the setter's configuration the error of the chain
        at ``setpoints`` (nq,) rad."""
        setter = self.setter
        chain, grip = setter.chain, setter.robot.grip_transform_paddle_to_left_hand
        if np.array_equal(setpoints, setter.config.q):  # a world that follows commands exactly
            chain.set_target(grip)
            return
        if self._setpoints is None:
            self._setpoints = Configuration(setter.robot.model, setpoints)
        else:
            self._setpoints.update(setpoints)
        measured = chain.compute_relative_transform(setter.config)
        commanded = chain.compute_relative_transform(self._setpoints)
        chain.set_target(pin.SE3(
            grip.rotation @ commanded.rotation.T @ measured.rotation,
            measured.translation + grip.translation - commanded.translation,
        ))  # fmt: skip
