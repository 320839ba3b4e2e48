"""The simulated Pandas behind libfranka's calls, driven by those calls: the states they report,
a command that breaks a Panda rule, lost cycles (the squeeze past the reflex through the arm
cycle is tests/test_franka_lockstep_world.py's)."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.franka.errors import RobotStoppedError, StopReason
from experiments.franka.panda import CYCLE, MAX_MISSED_CYCLES
from experiments.franka.sim_arms import (
    ControlException,
    ControllerMode,
    JointVelocities,
    SimulatedPair,
    rule_broken,
)
from experiments.mujoco.servo import ServoSettings
from experiments.mujoco.world import MujocoWorld
from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState, BallWorld

#: The ball rests on the floor, far from the arms.
AWAY = BallState(np.array([3.0, 3.0, 0.02]), np.zeros(3))


@pytest.fixture(scope="module")
def arms(simulated_arms) -> SimulatedPair:
    return simulated_arms


@pytest.fixture
def started(arms, dual_panda):
    """The pair at home, at rest, both motions started."""
    arms.reset(dual_panda.q_home, AWAY)
    for arm in arms.arms:
        arm.start_joint_velocity_control(ControllerMode.JointImpedance)
    return arms


def cycle(arms: SimulatedPair, command: np.ndarray) -> list:
    """One cycle: both arms read, then write their half of ``command`` (14,); the states and
    durations read (a ControlException becomes the RobotStoppedError a pair raises)."""
    read = []
    for name, arm in zip(("left", "right"), arms.arms, strict=True):
        try:
            read.append(arm.readOnce())
        except ControlException as error:
            raise RobotStoppedError(name, str(error)) from error
    for i, arm in enumerate(arms.arms):
        arm.writeOnce(JointVelocities(command[7 * i : 7 * i + 7].tolist()))
    return read


def joined(read: list, name: str) -> np.ndarray:
    return np.concatenate([getattr(state, name) for state, _ in read])


def test_the_state_is_the_worlds(started, dual_panda):
    arms = started
    read = cycle(arms, np.zeros(14))
    np.testing.assert_allclose(joined(read, "q"), dual_panda.q_home, atol=1e-12)
    np.testing.assert_allclose(joined(read, "q_d"), dual_panda.q_home, atol=1e-12)
    for _ in range(20):
        read = cycle(arms, np.full(14, 0.001))
    assert [duration.to_sec() for _, duration in read] == pytest.approx([CYCLE, CYCLE])
    np.testing.assert_allclose(joined(read, "dq_d"), 0.001)  # no low-pass of its own
    now = [(arm.readOnce()[0], None) for arm in arms.arms]  # what the world holds now
    np.testing.assert_allclose(joined(now, "q_d"), arms.world.desired_positions())
    np.testing.assert_allclose(joined(now, "q"), arms.world.joint_positions())


def test_a_command_that_breaks_a_panda_rule_stops_the_arm(started):
    arms = started
    jump = np.zeros(14)
    jump[3] = 0.5  # 0.5 rad/s in one cycle: far beyond 12.5 rad/s^2
    cycle(arms, jump)
    with pytest.raises(RobotStoppedError) as stopped:
        cycle(arms, np.zeros(14))
    assert stopped.value.arm == "left" and stopped.value.reason is StopReason.COMMAND_REJECTED
    assert "velocity_discontinuity" in stopped.value.message
    assert not arms.arms[0].started


@pytest.mark.parametrize(
    ("command", "error"),
    [
        ([3.0] + [0.0] * 6, "velocity_limits_violation"),
        ([0.02] + [0.0] * 6, "velocity_discontinuity"),
        ([0.009] + [0.0] * 6, "acceleration_discontinuity"),
        ([0.005] + [0.0] * 6, None),
    ],
    ids=["velocity", "acceleration", "jerk", "within"],
)
def test_rules_are_the_published_limits(command, error):
    # from rest: 0.009 rad/s in 1 ms is 9 rad/s^2 (< 15) but 9000 rad/s^3 (> 7500) on joint 1
    broken = rule_broken(np.zeros((3, 7)), np.array(command))
    assert (broken is None) if error is None else (error in broken)


def test_lost_cycles_show_in_the_duration_and_twenty_stop_both(started):
    arms = started
    cycle(arms, np.zeros(14))
    arms.lose_cycles(5)
    cycle(arms, np.zeros(14))
    read = cycle(arms, np.zeros(14))
    assert [duration.to_sec() for _, duration in read] == pytest.approx([6 * CYCLE, 6 * CYCLE])
    arms.lose_cycles(MAX_MISSED_CYCLES)
    cycle(arms, np.zeros(14))
    with pytest.raises(RobotStoppedError) as stopped:
        cycle(arms, np.zeros(14))
    assert stopped.value.reason is StopReason.COMMUNICATION


def test_refusals(arms, dual_panda):
    world = MujocoWorld(dual_panda, BallWorld(), 0.002, ServoSettings(cutoff=None))
    with pytest.raises(ScenarioError, match=r"0\.001 s cycles"):
        SimulatedPair(world)
