"""The pair against two FCI emulators (franka-sim, libfranka's own wire protocol, both kinds of
enforcement on), through real pylibfranka, one process per arm: the start and homing, a
5 ms stall of the main process, Ctrl-C, a restart after automatic error recovery, real time
enforced on a kernel without it, and one emulator killed mid-run.

The emulators run from ``.fci-venv`` (``make fci-venv``; ``make test`` installs it). They listen
on 127.0.0.12 and 127.0.0.13, apart from ``make fci-sim``'s pair. Every test reads the emulators'
own logs: no limit violation, no abort unless the test provokes one. The tests are marked ``fci``:
``make test`` runs them alone, after the others, since two emulators at 1 kHz fill two cores.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from experiments.franka.arm_process import ArmConnection
from experiments.franka.backend import ArmConfiguration, RobotModel
from experiments.franka.emulators import FCI_VENV, FR3_MODEL, ROOT, Emulator, start_emulators
from experiments.franka.errors import RobotStoppedError
from experiments.franka.fr3_backend import RealtimeKernelError
from experiments.franka.homing import home
from experiments.franka.limits import arm_limits
from experiments.franka.pair import OTHER_STOPPED, ArmEnding, ArmPair, first_cause
from experiments.franka.panda import CARTESIAN_THRESHOLDS, FRANKA_STIFFNESS, JOINT_THRESHOLDS
from experiments.franka.shared import Phase, Setpoint
from robots import load_dual_panda

pytestmark = [pytest.mark.fci, pytest.mark.slow]

#: The emulators' addresses (WBC_FCI_TEST_HOSTS="A B" moves them, e.g. beside another run).
HOSTS = tuple(os.environ.get("WBC_FCI_TEST_HOSTS", "127.0.0.12 127.0.0.13").split())
CONFIGURATION = ArmConfiguration(JOINT_THRESHOLDS, CARTESIAN_THRESHOLDS, FRANKA_STIFFNESS)


@pytest.fixture(scope="module")
def emulators(tmp_path_factory):
    if not (FCI_VENV / "bin" / "python").exists() or not FR3_MODEL.exists():
        if os.environ.get("CI"):
            pytest.fail("no FCI emulator: `make test` installs it (make fci-venv)")
        pytest.skip("no FCI emulator: run `make fci-venv`")
    running = start_emulators(tmp_path_factory.mktemp("fci"), HOSTS)
    yield running
    for emulator in running:
        emulator.stop()


@pytest.fixture
def marks(emulators):
    """Each emulator's log length now: a test reads only what it caused."""
    return [len(e.lines()) for e in emulators]


def assert_clean(emulators, marks, aborts=(0, 0)):
    for emulator, mark, expected in zip(emulators, marks, aborts, strict=True):
        assert emulator.violations(mark) == [], emulator.host
        assert len(emulator.aborts(mark)) == expected, (emulator.host, emulator.aborts(mark))


def make_pair(tmp_path, realtime=False):
    connections = [
        ArmConnection(arm, host, RobotModel.FR3, realtime)
        for arm, host in zip(("left", "right"), HOSTS, strict=True)
    ]
    return ArmPair(connections, tmp_path / "arms", 60000)


def set_ball(tmp_path, *extra):
    """``set_ball`` on the emulated pair with the virtual ball, the setter under the FR3's limits
    (``--robot-model fr3``)."""
    command = [
        sys.executable, "-m", "experiments.set_ball", "--robot-ip", *HOSTS, "--robot-model", "fr3",
        "--realtime", "ignore", "--i-have-cleared-the-workspace", "--virtual-ball",
        "--json", str(tmp_path / "run.json"), "--log", str(tmp_path / "run.npz"), *extra,
    ]  # fmt: skip
    environment = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        command, cwd=ROOT, env=environment, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip


def wait_for_line(process, text, timeout=180.0):
    deadline = time.monotonic() + timeout
    lines = []
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            break
        lines.append(line)
        if text in line:
            return lines
    process.kill()
    raise AssertionError(f"no {text!r} in the output: {lines}\n{process.stderr.read()}")


def arm_log(path):
    data = np.load(path)
    return data["cycles"], list(data["columns"])


def test_both_arms_connect_configure_home_and_finish(emulators, marks, tmp_path):
    pair = make_pair(tmp_path)
    try:
        pair.start()
        pair.configure([CONFIGURATION, CONFIGURATION])
        states = pair.read()
        assert all(s.phase == Phase.IDLE and np.all(np.isfinite(s.field("q"))) for s in states)
        robot = load_dual_panda()
        homing = home(pair, robot.q_home, arm_limits(RobotModel.FR3))
        assert homing.error < 0.02
        assert all(ending.reason == "finished" for ending in pair.endings)
    finally:
        pair.close()
    cycles, columns = arm_log(pair.log_paths[0])
    command = cycles[:, columns.index("command_0") : columns.index("command_0") + 7]
    assert np.all(command[-1] == 0.0)  # the last command: an exact zero
    assert_clean(emulators, marks)


def test_a_5_ms_stall_of_the_main_process_aborts_neither_arm(emulators, marks, tmp_path):
    # the stall at 0.6 s: the paddle on its way up to the first impact (about 0.8 s)
    process = set_ball(tmp_path, "--duration", "3", "--stall-at", "0.6", "0.005")
    out, err = process.communicate(timeout=300)
    assert process.returncode == 0, out + err
    summary = json.loads((tmp_path / "run.json").read_text())
    assert summary["ended"] == "completed"
    assert summary["setter_time_max"] >= 0.005  # the stall happened
    for arm in ("left", "right"):
        assert summary["arms"][arm]["ending"]["reason"] == "finished"
        assert summary["arms"][arm]["success_rate_min"] is not None
        assert summary["arms"][arm]["cycle_compute_p99"] > 0
    assert_clean(emulators, marks)


def test_ctrl_c_brakes_both_arms_within_half_a_second_and_writes_the_summary(
    emulators, marks, tmp_path
):
    process = set_ball(tmp_path, "--duration", "30")
    wait_for_line(process, "running for")
    time.sleep(1.5)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=60)
    assert process.returncode == 130, out + err
    assert "Traceback" not in err, err
    summary = json.loads((tmp_path / "run.json").read_text())
    assert summary["ended"] == "interrupted" and summary["signal"] == "SIGINT"
    assert np.load(tmp_path / "run.npz")["t"][-1] > 0.3  # and the episode's log
    for arm in ("left", "right"):
        ending = summary["arms"][arm]["ending"]
        assert ending["reason"] == "finished", ending
        cycles, columns = arm_log(Path(summary["arms"][arm]["log"]))
        last = cycles[cycles[:, -1] == cycles[-1, -1]]  # the set's motion
        braking = np.flatnonzero(last[:, columns.index("phase")] == Phase.BRAKING)
        assert braking.size, arm
        assert last[-1, 0] - last[braking[0], 0] <= 0.5  # at rest and finished (robot's clock)
    assert_clean(emulators, marks)


def test_a_restart_after_automatic_error_recovery_works(emulators, marks, tmp_path):
    pair = make_pair(tmp_path)
    try:
        pair.start()
        pair.configure([CONFIGURATION, CONFIGURATION])
        states = pair.start_motion()
        for i, state in enumerate(states):
            pair.write(i, Setpoint(state.time, np.zeros(7), np.zeros(7)))
        left = pair.processes[0].pid
        os.kill(left, signal.SIGSTOP)  # the left arm's process misses its cycles
        time.sleep(0.3)
        os.kill(left, signal.SIGCONT)
        with pytest.raises(RobotStoppedError) as stopped:
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                pair.check_alive()
                time.sleep(0.01)
        # silent first (the main process), then libfranka's word
        assert stopped.value.arm == "left", (stopped.value, pair.endings)
        pair.stop_motion()
        assert "communication_constraints_violation" in pair.endings[0].message, pair.endings
        pair.recover()
        again = pair.start_motion()  # the old control is gone: the lock is free
        assert all(s.phase == Phase.MOVING for s in again)
        pair.stop_motion()
        assert all(ending.reason == "finished" for ending in pair.endings), pair.endings
    finally:
        pair.close()
    assert_clean(emulators, marks, aborts=(1, 0))


@pytest.mark.skipif(
    Path("/sys/kernel/realtime").exists()
    and Path("/sys/kernel/realtime").read_text().strip() == "1",
    reason="this kernel has real time",
)
def test_real_time_enforced_on_a_kernel_without_it_is_one_line_and_status_2(emulators):
    process = subprocess.run(
        [sys.executable, "-m", "experiments.set_ball", "--robot-ip", *HOSTS, "--robot-model",
         "fr3", "--i-have-cleared-the-workspace", "--duration", "1"],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert process.returncode == 2
    lines = process.stderr.strip().splitlines()
    assert len(lines) == 1 and "PREEMPT_RT" in lines[0], process.stderr


def test_pair_refuses_real_time_in_process(emulators, tmp_path):
    pair = make_pair(tmp_path, realtime=True)
    try:
        with pytest.raises(RealtimeKernelError):
            pair.start()
    finally:
        pair.close()


def test_one_emulator_killed_mid_run_the_other_brakes_and_the_summary_names_it(
    emulators, marks, tmp_path
):
    process = set_ball(tmp_path, "--duration", "30")
    wait_for_line(process, "running for")
    time.sleep(1.0)
    emulators[1].kill()
    try:
        out, err = process.communicate(timeout=60)
        assert process.returncode == 1, out + err
        assert "Traceback" not in err, err
        summary = json.loads((tmp_path / "run.json").read_text())
        assert summary["ended"] == "stopped"
        stop, arms = summary["stop"], summary["arms"]
        assert stop["arm"] == "right" and stop["reason"] == "network", (stop, arms)
        assert arms["left"]["ending"]["reason"] in ("braked", "finished"), arms
        assert emulators[0].violations(marks[0]) == [] and emulators[0].aborts(marks[0]) == []
        log = np.load(tmp_path / "run.npz")  # the episode's log, to the last whole tick
        assert 0.5 < log["t"][-1] < 30.0 and not np.any(log["braking"])
    finally:
        restarted = Emulator(HOSTS[1], emulators[1].log.with_suffix(".restarted.log"))
        restarted.start()
        restarted.wait_ready()
        emulators[1] = restarted


@pytest.mark.parametrize(
    ("endings", "expected"),
    [
        ((None, None), None),
        ((ArmEnding("left", "finished", "stop requested", 1.0), None), None),
        # the right robot gone: the left braked for it but was heard of first
        (
            (
                ArmEnding("left", "braked", OTHER_STOPPED, 1.0),
                ArmEnding("right", "network", "no state from the right arm for 0.10 s", 2.0),
            ),
            "right",
        ),
        # the watchdog is the setter's silence, a consequence of what stalled it
        (
            (
                ArmEnding("left", "braked", "watchdog: the newest setpoint is 0.501 s old", 1.0),
                ArmEnding("right", "reflex", "motion aborted by reflex! [...]", 2.0),
            ),
            "right",
        ),
        # two causes: the first heard
        (
            (
                ArmEnding("left", "reflex", "motion aborted by reflex! [...]", 1.0),
                ArmEnding("right", "network", "no state from the right arm for 0.10 s", 2.0),
            ),
            "left",
        ),
    ],
    ids=["none", "finished", "network-over-other", "reflex-over-watchdog", "first-heard"],
)
def test_the_first_cause_names_the_arm_that_stopped_the_pair(endings, expected):
    cause = first_cause(endings)
    assert (cause.arm if cause is not None else None) == expected
