"""The simulated Pandas behind libfranka's calls, driven by the real FrankaPair: the states they
report, a command that breaks a Panda rule, lost cycles, a squeeze past the reflex; each stops
both arms as a real pair would."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.franka.driver import FrankaPair
from experiments.franka.driver_world import DriverWorld
from experiments.franka.errors import RobotStoppedError, StopReason
from experiments.franka.panda import CYCLE, MAX_MISSED_CYCLES
from experiments.franka.sim_arms import SimulatedPair, rule_broken
from experiments.mujoco.options import SimOptions
from experiments.mujoco.servo import ServoSettings
from experiments.mujoco.world import MujocoWorld
from experiments.setter.ball import BallState, BallWorld
from experiments.setter.errors import ScenarioError

#: The ball rests on the floor, far from the arms.
AWAY = BallState(np.array([3.0, 3.0, 0.02]), np.zeros(3))


@pytest.fixture(scope="module")
def arms(dual_panda) -> SimulatedPair:
    world = MujocoWorld(
        dual_panda, BallWorld(gravity=9.81, restitution=0.8), CYCLE, ServoSettings(cutoff=None),
        options=SimOptions(),
    )  # fmt: skip
    return SimulatedPair(world)


@pytest.fixture
def started(arms, dual_panda):
    """The pair at home, at rest, its motion started through the driver."""
    arms.reset(dual_panda.q_home, AWAY)
    driver = FrankaPair.connect(("left", "right"), arms.bindings)
    return driver, driver.start()


def test_the_state_is_the_worlds(started, arms, dual_panda):
    driver, cycle = started
    np.testing.assert_allclose(cycle.joined("q"), dual_panda.q_home, atol=1e-12)
    np.testing.assert_allclose(cycle.joined("q_d"), dual_panda.q_home, atol=1e-12)
    for _ in range(20):
        driver.write(np.full(14, 0.005))
        cycle = driver.read()
    assert cycle.periods == pytest.approx((CYCLE, CYCLE))
    np.testing.assert_allclose(cycle.joined("q_d"), arms.world.desired_positions())
    np.testing.assert_allclose(cycle.joined("q"), arms.world.joint_positions())
    assert np.all(cycle.joined("dq_d") > 0)  # the low-passed command, rising towards 0.005


def test_a_command_that_breaks_a_panda_rule_stops_both_arms(started, arms):
    driver, _ = started
    jump = np.zeros(14)
    jump[3] = 0.5  # 0.5 rad/s in one cycle, after the low-pass: far beyond 12.5 rad/s^2
    driver.settings = type(driver.settings)(cutoff=None)  # the command as given
    driver.write(jump)
    with pytest.raises(RobotStoppedError) as stopped:
        driver.read()
    assert stopped.value.arm == "left" and stopped.value.reason is StopReason.COMMAND_REJECTED
    assert "velocity_discontinuity" in stopped.value.message
    assert not any(arm.started for arm in arms.arms)  # the common stop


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


def test_lost_cycles_show_in_the_duration_and_twenty_stop_both(started, arms):
    driver, _ = started
    arms.lose_cycles(5)
    driver.write(np.zeros(14))
    assert driver.read().periods == pytest.approx((6 * CYCLE, 6 * CYCLE))
    arms.lose_cycles(MAX_MISSED_CYCLES)
    driver.write(np.zeros(14))
    with pytest.raises(RobotStoppedError) as stopped:
        driver.read()
    assert stopped.value.reason is StopReason.COMMUNICATION
    assert not any(arm.started for arm in arms.arms)


def test_a_squeeze_past_the_threshold_is_a_reflex_that_ends_the_episode(arms, dual_panda):
    driver = FrankaPair.connect(("left", "right"), arms.bindings)
    world = DriverWorld(driver, arms)
    world.reset(dual_panda.q_home, AWAY)
    push = np.zeros(14)
    push[3] = 0.005  # the left arm's joint 4 pushes against the paddle that the right one holds
    reflex = None
    for k in range(4000):  # 5 mrad of setpoint a second, within the Panda's rules
        step = world.step(k * CYCLE, push)
        if step.reflex is not None:
            reflex = step.reflex
            break
    assert reflex is not None and reflex.arm in ("left", "right")
    assert abs(reflex.value) >= reflex.threshold
    assert not driver.running and not any(arm.started for arm in arms.arms)


def test_refusals(arms, dual_panda):
    with pytest.raises(ScenarioError, match="'left' and 'right'"):
        arms.bindings.Robot("192.0.2.1")
    world = MujocoWorld(dual_panda, BallWorld(), 0.002, ServoSettings(cutoff=None))
    with pytest.raises(ScenarioError, match=r"0\.001 s cycles"):
        SimulatedPair(world)
