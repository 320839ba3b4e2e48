"""Issue 11: every command stream the setter logs is one a real Panda accepts.

Checked like libfranka (``wbc.check_commands``: velocity, acceleration and jerk from rest at
every tick including the first, positions, the last command exactly zero) against the Panda's
published limits, on the report and singular throws at 500 Hz and 1 kHz and on random throws at
g = 9.81; and the setting still works under the limits.
"""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.act.setter import SetterSettings
from experiments.setter.episode import run_episode
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import make_throw
from robots import panda_joint_limits
from wbc import check_commands


def assert_executable(log, model):
    """The logged stream passes the checker, recomputed here from the raw arrays."""
    a = log.arrays
    issued = np.vstack([log.q_start[None, :], a["q"][:-1]])
    check = check_commands(a["q_dot"], log.settings.dt, panda_joint_limits(model), issued)
    assert check.executable, check.violations[:3]
    assert np.all(a["q_dot"][-1] == 0.0)  # exactly zero
    summary = log.summary()
    assert summary["executable"] and summary["first_violation"] is None
    for kind in ("velocity", "acceleration", "jerk"):
        assert summary[f"{kind}_ratio_max"] <= 1.0 + 1e-9
    assert summary["joint_limit_violation_max"] <= 1e-9
    return summary


@pytest.fixture(scope="module")
def report_1khz(dual_panda):
    return run_episode(dual_panda, make_throw("report"), SetterSettings(dt=0.001), duration=6.0)


@pytest.mark.slow
def test_report_throw_at_500_hz_and_1_khz_is_executable_and_still_set(dual_panda, report_1khz):
    slow = run_episode(dual_panda, make_throw("report"), SetterSettings(), duration=6.0)
    for log in (slow, report_1khz):
        summary = assert_executable(log, dual_panda.model)
        assert summary["xy_speed_after_first_impact"] < 0.01
        assert summary["bounces"] >= 3
        assert summary["closed_chain_error_max"] < 1e-3
    assert len(report_1khz.impacts) == len(slow.impacts)  # 1 kHz: the same outcome


@pytest.mark.slow
@pytest.mark.parametrize("dt", [0.002, 0.001], ids=["500Hz", "1kHz"])
def test_singular_throw_is_executable(dual_panda, dt):
    log = run_episode(dual_panda, make_throw("singular"), SetterSettings(dt=dt), duration=4.0)
    summary = assert_executable(log, dual_panda.model)
    assert summary["caught"] and summary["xy_speed_after_first_impact"] < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 3, 11])
def test_random_throws_at_real_gravity_are_executable(dual_panda, seed):
    g = 9.81
    log = run_episode(
        dual_panda, make_throw("random", g, seed), SetterSettings(), BallWorld(gravity=g), 3.0,
        stop_after_impacts=1,
    )  # fmt: skip
    summary = assert_executable(log, dual_panda.model)
    assert summary["reachable"] and summary["xy_speed_after_first_impact"] < 0.05


@pytest.mark.slow
def test_braking_from_full_speed_keeps_the_chain_closed(dual_panda):
    # the singular throw, stopped 2 s in: the arms are at their limits, and the chain-aware
    # braking (not the joint-wise one, which opens the chain by centimetres) brings them to rest
    log = run_episode(dual_panda, make_throw("singular"), SetterSettings(), duration=2.0)
    summary = assert_executable(log, dual_panda.model)
    assert summary["braking_ticks"] > 20
    assert summary["braking_chain_error_max"] < 1e-3


@pytest.mark.slow
def test_ideal_limits_reproduce_the_issue(dual_panda):
    # the report's idealised arms: position and velocity limits only; the checker says why a
    # Panda would refuse the stream (and no braking phase: it does not end at rest)
    settings = SetterSettings(limits="ideal")
    log = run_episode(dual_panda, make_throw("singular"), settings, duration=2.5)
    summary = log.summary()
    assert not summary["executable"] and summary["braking_ticks"] == 0
    assert summary["acceleration_ratio_max"] > 10.0  # the re-plan after the impact
    assert summary["first_violation"]["limit"] in ("acceleration", "jerk")


def test_the_probe_rejects_a_throw_the_limited_arms_cannot_meet_in_time(dual_panda):
    from experiments.setter.act.setter import BallSetter
    from experiments.setter.physics.ball import BallState

    # a ball dropped 0.3 m beside the paddle at g = 9.81: 0.22 s to move it there; the pose is
    # within reach, but the limited arms cannot get there in time
    ball = BallState(np.array([0.3, 0.0, 2.1]), np.zeros(3))
    records = {}
    for limits in ("panda", "ideal"):
        setter = BallSetter(dual_panda, SetterSettings(limits=limits), 9.81)
        records[limits] = setter.replan(0.0, ball)
    assert records["ideal"] is not None and records["ideal"].in_time
    assert records["panda"] is not None and not records["panda"].in_time
    assert records["panda"].reach_position_error > 0.05
    assert not records["panda"].reachable
