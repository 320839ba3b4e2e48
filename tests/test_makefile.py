"""The Makefile's default targets write only into the untracked ``out/``; the explicit targets
``results``, ``results-full`` and ``bench-commit`` rewrite the committed files."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
COMMITTED = re.compile(r"--(?:out|results|output) (?:results|bench)\b")
OUTPUT = re.compile(r"(--(?:out|results|output|json|log|html|plots)) (\S+)")

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


def _commands(target: str) -> str:
    """What ``make <target>`` would run (dry run; the venv step is assumed done)."""
    result = subprocess.run(
        ["make", "-n", "-C", str(ROOT), target, "STAMP=", "PY=python"],
        capture_output=True, text=True, timeout=60, check=True,
    )  # fmt: skip
    return result.stdout


@pytest.mark.parametrize(
    "target",
    [
        "run",
        "test",
        "bench",
        "experiments",
        "experiments-full",
        "soak",
        "rally",
        "mujoco",
        "endurance",
        "long-rally",
    ],
)
def test_default_targets_write_only_untracked_files(target):
    commands = _commands(target)
    assert "python" in commands
    assert not COMMITTED.search(commands), commands
    for option, path in OUTPUT.findall(commands):
        assert Path(path).parts[0] == "out", f"{target}: {option} {path}"


@pytest.mark.parametrize(
    ("target", "expected"),
    [
        ("results", "--results results"),
        ("results", "--out results/rally"),
        ("results", "--out results/mujoco"),
        ("results-full", "--out results/monte_carlo_full/g1.0"),
        ("bench-commit", "--output bench/results.md"),
    ],
)
def test_explicit_targets_write_the_committed_files(target, expected):
    assert expected in _commands(target)


def test_makefile_and_readme_agree_on_run_times():
    makefile = (ROOT / "Makefile").read_text()
    readme = (ROOT / "README.md").read_text()
    for target, time in (("experiments", "~12 min"), ("experiments-full", "~40 min"),
                         ("bench", "~4 min"), ("wheel-test", "~4 min")):  # fmt: skip
        assert re.search(rf"make {target} +#[^\n]*{time}", readme), target
        block = makefile.split(f"\n{target}:", 1)[0].rsplit("\n\n", 1)[-1]
        assert time in block, target


@pytest.mark.parametrize("fails", [False, True], ids=["install-ok", "install-fails"])
def test_the_install_step_shows_pip_only_when_it_fails(tmp_path, fails):
    # a stand-in interpreter that talks like pip (and setuptools' editable banner)
    python = tmp_path / "venv" / "bin" / "python"
    python.parent.mkdir(parents=True)
    python.write_text(f"#!/bin/sh\necho 'Successfully installed pip'\necho 'editable banner' >&2\n"
                      f"{'exit 1' if fails else 'exit 0'}\n")  # fmt: skip
    python.chmod(0o755)
    venv = tmp_path / "venv"
    result = subprocess.run(
        ["make", "-s", "-C", str(ROOT), str(venv / ".installed"), f"VENV={venv}", f"PY={python}",
         f"STAMP={venv / '.installed'}"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    printed = result.stdout + result.stderr
    assert (result.returncode != 0) == fails, printed
    assert ("editable banner" in printed) == fails, printed
    assert "installing wbc into" in printed
    assert (venv / ".installed").exists() != fails
