"""Run a simulation loop at a chosen multiple of real time (for live viewing)."""

from __future__ import annotations

import time
from collections.abc import Callable

from ..validation import as_positive


class RealTimePacer:
    """Make a simulation loop run at ``rate`` times real time (1.0: real time).

    Call :meth:`wait` with the simulated time (s) of each step; the first call sets the origin.
    """

    def __init__(
        self,
        rate: float = 1.0,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.rate = as_positive(rate, "rate")
        self._clock, self._sleep = clock, sleep
        self._origin: float | None = None

    def wait(self, t: float) -> float:
        """Sleep until wall time matches simulated time ``t``; return the slack (s, <0: late)."""
        now = self._clock()
        if self._origin is None:
            self._origin = now - float(t) / self.rate
        slack = self._origin + float(t) / self.rate - now
        if slack > 0:
            self._sleep(slack)
        return slack
