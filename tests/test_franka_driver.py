"""FrankaPair against scripted libfranka stand-ins: the start sequence, the low-pass, the
common stop on either arm's error, the sorted reasons, the refusals."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from experiments.franka.driver import DriverSettings, FrankaPair
from experiments.franka.errors import RobotStoppedError, StopReason
from experiments.franka.panda import JOINT_THRESHOLDS, lowpass_gain
from experiments.setter.errors import ScenarioError


class ControlError(RuntimeError):
    """Stands for pylibfranka.ControlException."""


class Command:
    def __init__(self, dq):
        assert len(dq) == 7
        self.dq = list(dq)
        self.motion_finished = False


class Period:
    def __init__(self, seconds):
        self.seconds = seconds

    def to_sec(self):
        return self.seconds


class ScriptedArm:
    """A robot that records its calls; ``fail_on`` raises ControlError at that call."""

    def __init__(self, name, fail_on=None, message=""):
        self.name, self.fail_on, self.message = name, fail_on, message
        self.calls, self.sent, self.stopped = [], [], 0

    def _call(self, what):
        self.calls.append(what)
        if what == self.fail_on:
            raise ControlError(self.message)

    def set_collision_behavior(self, *thresholds):
        self._call("set_collision_behavior")
        self.thresholds = thresholds

    def set_joint_impedance(self, stiffness):
        self._call("set_joint_impedance")

    def automatic_error_recovery(self):
        self._call("automatic_error_recovery")

    def start_joint_velocity_control(self, mode):
        self._call("start")
        self.mode = mode
        return self

    def readOnce(self):  # noqa: N802 (libfranka's name)
        self._call("readOnce")
        state = SimpleNamespace(
            q=[0.1] * 7, dq=[0.0] * 7, q_d=[0.1] * 7, dq_d=[0.0] * 7, tau_J=[1.0] * 7,
            tau_ext_hat_filtered=[0.5] * 7, O_F_ext_hat_K=[2.0] * 6,
        )  # fmt: skip
        return state, Period(0.001)

    def writeOnce(self, command):  # noqa: N802 (libfranka's name)
        self._call("writeOnce")
        self.sent.append((list(command.dq), command.motion_finished))

    def stop(self):
        self.stopped += 1


BINDINGS = SimpleNamespace(
    Robot=ScriptedArm,
    JointVelocities=Command,
    ControllerMode=SimpleNamespace(JointImpedance="joint_impedance"),
    ControlException=ControlError,
)


def pair(left=None, right=None, **settings):
    arms = [left or ScriptedArm("left"), right or ScriptedArm("right")]
    return FrankaPair(arms, BINDINGS, DriverSettings(**settings)), arms


def test_start_configures_both_arms_then_reads():
    driver, arms = pair()
    cycle = driver.start()
    for arm in arms:
        assert arm.calls == ["set_collision_behavior", "set_joint_impedance", "start", "readOnce"]
        assert arm.mode == "joint_impedance"
        assert arm.thresholds[0] == JOINT_THRESHOLDS == arm.thresholds[1]
    assert cycle.period == pytest.approx(0.001)
    np.testing.assert_allclose(cycle.joined("q"), 0.1)
    np.testing.assert_allclose(cycle.joined("wrench_ext"), 2.0)
    assert driver.running


def test_recovery_only_when_asked():
    driver, arms = pair(recover=True)
    driver.start()
    assert all(arm.calls[0] == "automatic_error_recovery" for arm in arms)


def test_commands_pass_the_low_pass_and_split_by_arm():
    driver, arms = pair()
    driver.start()
    command = np.arange(14, dtype=float) / 10
    gain = lowpass_gain(0.001, 100.0)
    filtered = driver.write(command)
    np.testing.assert_allclose(filtered, gain * command)
    np.testing.assert_allclose(arms[0].sent[-1][0], gain * command[:7])
    np.testing.assert_allclose(arms[1].sent[-1][0], gain * command[7:])
    driver.write(command, finished=True)
    assert arms[1].sent[-1][1] is True and not driver.running


@pytest.mark.parametrize(
    ("message", "reason"),
    [
        ('motion aborted by reflex! ["joint_reflex"]', StopReason.REFLEX),
        ('["cartesian_reflex"]', StopReason.REFLEX),
        ('["joint_motion_generator_acceleration_discontinuity"]', StopReason.COMMAND_REJECTED),
        ('["joint_velocity_violation"]', StopReason.COMMAND_REJECTED),
        ('["communication_constraints_violation"]', StopReason.COMMUNICATION),
        ('["power_limit_violation"]', StopReason.OTHER),
    ],
    ids=["joint_reflex", "cartesian_reflex", "acceleration", "velocity", "lost", "other"],
)
@pytest.mark.parametrize("failing", ["left", "right"])
@pytest.mark.parametrize("call", ["readOnce", "writeOnce"])
def test_either_arm_failing_stops_both(message, reason, failing, call):
    left = ScriptedArm("left", call if failing == "left" else None, message)
    right = ScriptedArm("right", call if failing == "right" else None, message)
    driver, arms = pair(left, right)
    with pytest.raises(RobotStoppedError) as stopped:
        driver.start()
        driver.write(np.zeros(14))
    assert stopped.value.arm == failing and stopped.value.reason is reason
    assert "both arms are stopped" in str(stopped.value)
    assert all(arm.stopped == 1 for arm in arms) and not driver.running


def test_refusals_say_what_is_valid():
    with pytest.raises(ScenarioError, match="a pair is two robots"):
        FrankaPair([ScriptedArm("left")], BINDINGS)
    with pytest.raises(ScenarioError, match="two addresses"):
        FrankaPair.connect(["192.0.2.1"], BINDINGS)
    with pytest.raises(ScenarioError, match="joint_thresholds must be 7 finite numbers > 0"):
        DriverSettings(joint_thresholds=(1.0,) * 6)
    with pytest.raises(ScenarioError, match="cutoff must be > 0 Hz or None"):
        DriverSettings(cutoff=0.0)


def test_lowpass_gain_is_libfrankas():
    # libfranka: gain = T / (T + 1 / (2 pi fc)); no filter: 1
    assert lowpass_gain(0.001, 100.0) == pytest.approx(0.001 / (0.001 + 1 / (2 * np.pi * 100)))
    assert lowpass_gain(0.001, None) == 1.0
