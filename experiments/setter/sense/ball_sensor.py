"""What the setter sees of the ball: timestamped frames from a :class:`BallSensor`, the one
interface a camera implements (issue 38) and the virtual ball of a real pair does
(:class:`VirtualBallSensor`, ``--virtual-ball``).

A sensor never hands over the true ball: only frames, each the time its picture was taken (s,
the setter's clock) and the measured position (3,) m in the robots' world frame, delivered
once, oldest first, when they have arrived.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from experiments.setter.physics.ball import BallState

from .sensing import Camera, CameraSettings, Measurement


class BallSensor(Protocol):
    """A source of timestamped ball frames (module docstring)."""

    #: The frames' noise, standard deviation per axis (m): the belief's fit weighs them by it.
    noise: float

    def frames(self, t: float) -> list[Measurement]:
        """The frames that have arrived by time ``t`` (s), oldest first, each delivered once."""
        ...


class VirtualBallSensor:
    """A camera model (:class:`~experiments.setter.sense.sensing.Camera`: rate, latency, noise,
    drops, seeded) looking at a ball that flies in the main process: ``ball`` returns it now."""

    def __init__(
        self, ball: Callable[[], BallState], settings: CameraSettings, seed: int = 0
    ) -> None:
        self.ball = ball
        self.camera = Camera(settings, seed)
        self.noise = settings.noise

    def frames(self, t: float) -> list[Measurement]:
        """Take the picture due at ``t`` (if any), then deliver what has arrived."""
        self.camera.capture(t, self.ball().position)
        return self.camera.deliver(t)
