"""Tests of the real-time pacer (wbc/viz/pacing.py)."""

from __future__ import annotations

import pytest

from wbc.exceptions import InvalidArgumentError
from wbc.viz.pacing import RealTimePacer


def test_pacer_sleeps_to_match_the_simulated_time_and_reports_lateness() -> None:
    now = [100.0]
    slept: list[float] = []

    def sleep(dt: float) -> None:
        slept.append(dt)
        now[0] += dt

    pacer = RealTimePacer(2.0, clock=lambda: now[0], sleep=sleep)
    assert pacer.wait(5.0) == 0.0  # the first call sets the origin
    assert pacer.wait(6.0) == pytest.approx(0.5)  # 1 s simulated at 2x real time
    now[0] += 2.0  # the loop fell behind
    assert pacer.wait(7.0) == pytest.approx(-1.5)
    assert slept == [pytest.approx(0.5)]
    with pytest.raises(InvalidArgumentError):
        RealTimePacer(0.0)
