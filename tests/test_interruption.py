"""SIGINT and SIGTERM end an episode through its braking: the summary says so, the command line
writes it and exits 128 + N with one line (the kinematic, MuJoCo and --sim franka worlds)."""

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

from experiments.setter.act.setter import SetterSettings
from experiments.setter.episode import run_episode
from experiments.setter.interruption import Interruption
from experiments.setter.physics.scenarios import make_throw
from experiments.setter.record.episode_log import ENDINGS


@pytest.mark.parametrize(("number", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_is_noted_not_raised_and_the_handlers_come_back(number, status):
    before = signal.getsignal(number)
    with Interruption() as interruption:
        assert not interruption()
        os.kill(os.getpid(), number)  # delivered to this (the main) thread at once
        os.kill(os.getpid(), signal.SIGINT)  # a second one changes nothing
        assert interruption() and interruption.signal == number
        assert interruption.exit_status == status
    assert signal.getsignal(number) is before


def test_no_exit_status_without_a_signal():
    with pytest.raises(RuntimeError, match="not interrupted"):
        _ = Interruption().exit_status


class AfterTicks:
    """An interrupt that comes after ``n`` control ticks."""

    def __init__(self, n: int) -> None:
        self.n, self.asked = n, 0

    def __call__(self) -> bool:
        self.asked += 1
        return self.asked > self.n


def test_an_interrupted_episode_brakes_to_rest_and_says_so(dual_panda):
    """Mid-approach (the arms moving), the control ticks stop and the braking follows."""
    interrupt = AfterTicks(300)
    log = run_episode(dual_panda, make_throw("report"), SetterSettings(), duration=5.0,
                      interrupt=interrupt)  # fmt: skip
    summary = log.summary()
    assert summary["ended"] == "interrupted" and summary["ticks"] == 301
    moving = np.max(np.abs(log.arrays["q_dot"][300]))
    assert moving > 0.05, "not interrupted while moving: the test shows no braking"
    assert summary["braking_ticks"] > 0 and summary["last_command_max"] < 1e-6
    assert summary["executable"], summary["first_violation"]


def test_an_episode_that_runs_its_duration_is_completed(dual_panda):
    log = run_episode(dual_panda, make_throw("report"), SetterSettings(), duration=0.2,
                      interrupt=lambda: False)  # fmt: skip
    assert log.summary()["ended"] == "completed" and "completed" in ENDINGS


def test_a_stop_rule_ending_is_stopped(dual_panda):
    log = run_episode(dual_panda, make_throw("report"), SetterSettings(), duration=0.2,
                      stop_below=10.0)  # fmt: skip
    assert log.summary()["ended"] == "stopped" and log.ticks == 1


def _handler_installed(pid: int) -> bool:
    """Whether the process catches SIGTERM (Python does not by default: the Interruption does)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) & (1 << (signal.SIGTERM - 1)))
    return False


def interrupt_run(argv: list[str], after: float, number: int = signal.SIGINT):
    """Run set_ball with ``argv``, send ``number`` ``after`` s once its handler is in place;
    (status, stdout, stderr, seconds from the signal to the end)."""
    process = subprocess.Popen(
        [sys.executable, "-m", "experiments.set_ball", *argv],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not _handler_installed(process.pid) and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(after)
    process.send_signal(number)
    sent = time.monotonic()
    out, err = process.communicate(timeout=60)  # a hang guard, not a timing figure
    return process.returncode, out, err, time.monotonic() - sent


@pytest.mark.parametrize(
    ("world", "number", "status"),
    [
        (["--sim", "kinematic"], signal.SIGINT, 130),
        (["--sim", "kinematic"], signal.SIGTERM, 143),
        (["--sim", "mujoco"], signal.SIGINT, 130),
        (["--sim", "franka", "--dt", "0.001"], signal.SIGINT, 130),
    ],
    ids=["kinematic-SIGINT", "kinematic-SIGTERM", "mujoco-SIGINT", "franka-SIGINT"],
)
def test_the_command_line_writes_the_summary_and_exits_128_plus_n(world, number, status, tmp_path):
    summary_path, log_path = tmp_path / "s.json", tmp_path / "log.npz"
    argv = [*world, "--duration", "60", "--json", str(summary_path), "--log", str(log_path)]
    code, out, err, _ = interrupt_run(argv, 3.0, number)
    assert (code, err) == (status, ""), err
    lines = out.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"interrupted by {signal.Signals(number).name}")
    summary = json.loads(summary_path.read_text())
    assert summary["ended"] == "interrupted" and summary["sim"] == world[1]
    assert 0 < summary["ticks"] < 60 / 0.002 and log_path.is_file()
    assert str(summary_path) in lines[0]
