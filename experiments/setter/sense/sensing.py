"""A camera that sees the ball: noisy, sampled and delayed positions (issue 14).

The camera takes a picture every ``1 / rate`` s (at the first control tick at or after the
picture's time, stamped with that tick's time), adds independent Gaussian noise of ``noise`` m
per axis, and delivers it ``latency`` s later; a share ``drop`` of the pictures is lost (each
independently, seeded apart from the noise). The setter only ever sees what was delivered.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from experiments.setter.errors import ScenarioError


@dataclass(frozen=True)
class CameraSettings:
    """Noise (m, standard deviation per axis, >= 0), picture rate (Hz, > 0), latency (s, >= 0)
    and the share of pictures dropped (in [0, 1))."""

    noise: float = 0.0
    rate: float = 100.0
    latency: float = 0.01
    drop: float = 0.0

    def __post_init__(self) -> None:
        for name, lowest in (("noise", 0.0), ("latency", 0.0)):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= lowest):
                raise ScenarioError(f"camera {name} must be a finite number >= 0, got {value!r}")
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise ScenarioError(f"camera rate must be a finite number > 0, got {self.rate!r}")
        if not 0.0 <= self.drop < 1.0:
            raise ScenarioError(f"camera drop must lie in [0, 1), got {self.drop!r}")

    def as_dict(self) -> dict[str, float]:
        """JSON-friendly form."""
        return {"noise": self.noise, "rate": self.rate, "latency": self.latency, "drop": self.drop}


@dataclass(frozen=True)
class Measurement:
    """One picture: when it was taken (s) and the measured ball position (3,) (m)."""

    t: float
    position: np.ndarray


class Camera:
    """Pictures of the true ball, delivered late (seeded: the same seed, the same noise)."""

    def __init__(self, settings: CameraSettings, seed: int = 0) -> None:
        self.settings = settings
        self._rng = np.random.default_rng(seed)
        self._drops = np.random.default_rng([seed, 1])
        self._next = 0.0
        self._in_flight: deque[Measurement] = deque()
        self.taken = 0
        self.dropped = 0

    def capture(self, t: float, position: np.ndarray) -> None:
        """The true ball is at ``position`` at tick time ``t``: take a picture if one is due."""
        if t + 1e-12 < self._next:
            return
        period = 1.0 / self.settings.rate
        self._next = max(self._next + period, float(t) + 0.5 * period)
        if self.settings.drop and self._drops.random() < self.settings.drop:
            self.dropped += 1
            return
        noise = self._rng.normal(0.0, self.settings.noise, 3) if self.settings.noise else 0.0
        self._in_flight.append(Measurement(float(t), np.asarray(position, dtype=float) + noise))
        self.taken += 1

    def deliver(self, t: float) -> list[Measurement]:
        """The pictures that have arrived by time ``t`` (oldest first), each delivered once."""
        arrived = []
        while self._in_flight and self._in_flight[0].t + self.settings.latency <= t + 1e-12:
            arrived.append(self._in_flight.popleft())
        return arrived
