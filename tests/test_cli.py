"""Every experiment's command line answers a bad flag with status 2 and one line on stderr."""

from __future__ import annotations

import subprocess
import sys

import pytest

MODULES = [
    "set_ball",
    "task_ordering",
    "posture",
    "monte_carlo",
    "edge_scan",
    "soak",
    "make_report",
]


@pytest.mark.parametrize("module", MODULES)
def test_bad_flag_exits_2_with_one_line(module):
    result = subprocess.run(
        [sys.executable, "-m", f"experiments.{module}", "--no-such-flag"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert lines == [
        f"python -m experiments.{module}: error: unrecognized arguments: --no-such-flag"
    ]
    assert result.stdout == ""
