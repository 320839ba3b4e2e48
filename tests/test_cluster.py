"""docs/cluster.md's commands start a scheduler and two workers that run a 2-throw rally; workers
that cannot import the jobs are refused in one line, before anything is submitted."""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from experiments.setter.studies.cluster import FIX, cluster_problem

pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "cluster.md"


def doc_commands() -> list[str]:
    """The shell lines of the block under docs/cluster.md's ``cluster-commands`` marker."""
    text = DOC.read_text()
    block = re.search(r"<!-- cluster-commands:.*?-->\n```sh\n(.*?)```", text, re.S)
    assert block is not None, "docs/cluster.md lost its marked block of commands"
    return [line for line in block.group(1).splitlines() if line.strip()]


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _argv(line: str, port: int, out: Path) -> list[str]:
    """A line of the doc as argv: this interpreter's folder for ``.venv/bin``, another port and
    a temporary output folder."""
    line = line.replace("8786", str(port)).replace("out/results/rally-dask", str(out))
    words = shlex.split(line.rstrip("& "))
    bin_folder = Path(sys.executable).parent
    if words[0].startswith(".venv/bin/"):
        words[0] = str(bin_folder / words[0].removeprefix(".venv/bin/"))
    return words


def run_doc(tmp_path: Path, with_path: bool) -> subprocess.CompletedProcess[str]:
    """Run the doc's commands (with or without its ``export PYTHONPATH``) from a folder that is
    not the checkout; the last one's result."""
    port, out = _free_port(), tmp_path / "rally"
    environment = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    background: list[subprocess.Popen[bytes]] = []
    lines = doc_commands()
    assert lines[0] == "export PYTHONPATH=$PWD" and all(line.endswith("&") for line in lines[1:-1])
    if with_path:
        environment["PYTHONPATH"] = str(ROOT)  # $PWD: the commands run from the checkout's root
    try:
        for line in lines[1:-1]:
            background.append(
                subprocess.Popen(_argv(line, port, out), cwd=tmp_path, env=environment,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            )  # fmt: skip
        time.sleep(2.0)  # the client waits for the workers too (cluster.CONNECT_TIMEOUT)
        return subprocess.run(
            _argv(lines[-1], port, out), cwd=ROOT, env={**environment, "PYTHONPATH": str(ROOT)},
            capture_output=True, text=True, timeout=600,
        )  # fmt: skip
    finally:
        for process in reversed(background):
            process.send_signal(signal.SIGINT)
        for process in background:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()


def test_the_doc_s_cluster_runs_a_two_throw_rally(tmp_path):
    result = run_doc(tmp_path, with_path=True)
    assert result.returncode == 0, result.stderr[-3000:]
    last = json.loads(result.stdout.strip().splitlines()[-1])
    assert last["rows"] == 2
    assert len((tmp_path / "rally" / "rows.csv").read_text().splitlines()) == 3


def test_workers_that_cannot_import_the_jobs_are_refused_in_one_line(tmp_path):
    result = run_doc(tmp_path, with_path=False)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr[-3000:]
    assert "2 of 2 workers cannot import the jobs" in lines[0] and FIX in lines[0]
    assert "No module named 'experiments'" in lines[0]
    assert not (tmp_path / "rally" / "rows.csv").exists()


def test_no_scheduler_is_one_line_too():
    problem = cluster_problem(f"tcp://127.0.0.1:{_free_port()}")
    assert problem is not None and "no scheduler answers" in problem and FIX in problem
