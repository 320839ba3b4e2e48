"""check_commands: libfranka's rules on hand-made command streams."""

from __future__ import annotations

import numpy as np
import pytest

from wbc import InvalidArgumentError, KinematicLimits, check_commands

DT = 0.001
LIMITS = KinematicLimits.of(
    q_min=[-1.0, -2.0], q_max=[1.0, 2.0], velocity=[2.0, 2.0], acceleration=[10.0, 20.0],
    jerk=[5000.0, 10000.0],
)  # fmt: skip


def smooth_stream(peak: float = 0.5, ticks: int = 2000) -> np.ndarray:
    """A velocity bump ``peak (1 - cos)/2`` on joint 0, zero at both ends (rad/s)."""
    t = np.arange(ticks) / (ticks - 1)
    stream = np.zeros((ticks, 2))
    stream[:, 0] = peak * (0.5 * (1.0 - np.cos(2.0 * np.pi * t))) ** 2
    stream[-1] = 0.0
    return stream


def test_a_smooth_stream_is_executable():
    report = check_commands(smooth_stream(), DT, LIMITS, positions=np.zeros(2))
    assert report.executable and report.ends_at_rest and report.violations == ()
    assert 0.0 < report.velocity_ratio_max < 1.0 and report.jerk_ratio_max < 1.0


def test_a_velocity_step_is_caught_at_its_tick_and_joint():
    stream = smooth_stream()
    stream[700:, 1] += 0.05  # a step on joint 1 at tick 700 (and back at the end)
    stream[-1] = 0.0
    report = check_commands(stream, DT, LIMITS)
    assert not report.executable
    first = report.violations[0]
    assert (first.tick, first.joint, first.limit) == (700, 1, "acceleration")
    assert first.time == pytest.approx(0.7)
    assert first.value == pytest.approx(50.0) and first.bound == 20.0
    kinds = {(v.tick, v.limit) for v in report.violations if v.joint == 1}
    assert {(700, "acceleration"), (700, "jerk"), (701, "jerk")} <= kinds


def test_the_first_command_is_differenced_against_rest():
    stream = np.zeros((3, 2))
    stream[0, 0] = 0.004  # 4 rad/s^2 and 4000 rad/s^3 on the first tick: fine
    stream[1, 0] = 0.004
    report = check_commands(stream, DT, LIMITS)
    assert report.executable
    stream[0, 0] = 0.006  # 6000 rad/s^3 > 5000 from rest
    report = check_commands(stream, DT, LIMITS)
    first = report.violations[0]
    assert (first.tick, first.joint, first.limit, first.value) == (0, 0, "jerk", 6000.0)


def test_a_stream_not_ending_at_rest_is_not_executable():
    stream = smooth_stream()[:1000]  # stops mid-motion
    report = check_commands(stream, DT, LIMITS)
    assert not report.executable and not report.ends_at_rest
    assert [(v.tick, v.joint, v.limit) for v in report.violations] == [(999, 0, "rest")]
    assert not check_commands(np.zeros((0, 2)), DT, LIMITS).executable


def test_ratios_are_exact():
    stream = np.zeros((4, 2))
    stream[:3, 0] = [0.001, 0.003, 0.004]  # a = 1, 2, 1, -4; j = 1000, 1000, -1000, -5000
    report = check_commands(stream, DT, LIMITS)
    assert report.velocity_ratio_max == pytest.approx(0.004 / 2.0, rel=1e-12)
    assert report.acceleration_ratio_max == pytest.approx(4.0 / 10.0, rel=1e-9)
    assert report.jerk_ratio_max == pytest.approx(5000.0 / 5000.0, rel=1e-9)
    assert report.executable  # exactly at the jerk limit: round-off is tolerated


def test_positions_are_checked_from_the_start_or_per_tick():
    stream = smooth_stream(peak=1.0)  # joint 0 travels ~0.75 rad
    assert check_commands(stream, DT, LIMITS, positions=np.array([0.0, 0.0])).executable
    report = check_commands(stream, DT, LIMITS, positions=np.array([0.5, 0.0]))
    assert not report.executable
    first = report.violations[0]
    assert (first.joint, first.limit, first.bound) == (0, "position", 1.0)
    path = 0.5 + np.concatenate([[0.0], np.cumsum(stream[:, 0] * DT)])
    assert first.tick == int(np.argmax(path > 1.0 + 1e-9 * 2.0))
    per_tick = np.column_stack([path[:-1], np.zeros(len(stream))])
    again = check_commands(stream, DT, LIMITS, positions=per_tick)
    assert again.violations[0].tick == first.tick


def test_a_window_can_start_in_motion():
    stream = smooth_stream()[1000:]
    assert not check_commands(stream, DT, LIMITS).executable  # a jump from rest
    previous = smooth_stream()[998:1000, 0]
    velocity = np.array([previous[1], 0.0])
    acceleration = np.array([(previous[1] - previous[0]) / DT, 0.0])
    report = check_commands(
        stream, DT, LIMITS, initial_velocity=velocity, initial_acceleration=acceleration
    )
    assert report.executable


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: check_commands(np.zeros((3, 3)), DT, LIMITS), "q_dot must have shape"),
        (lambda: check_commands(np.zeros((3, 2)), 0.0, LIMITS), "dt"),
        (lambda: check_commands(np.full((3, 2), np.nan), DT, LIMITS), "finite"),
        (lambda: check_commands(np.zeros((3, 2)), DT, LIMITS, np.zeros((2, 2))), "one row"),
    ],
    ids=["shape", "dt", "nan", "positions-rows"],
)
def test_invalid_input_is_rejected(call, message):
    with pytest.raises(InvalidArgumentError, match=message):
        call()
