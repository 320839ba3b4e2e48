"""Every script of ``examples/`` runs (shortened) as a subprocess, both as a file
(``python examples/x.py``) and as a module (``python -m examples.x``) from the repository root,
exits 0 and prints what it achieved; and imports nothing of the demo."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: script -> (arguments, patterns the output must match: each number a small error)
EXAMPLES = {
    "panda_reach": (
        ["--duration", "1.5"],
        [r"position error: +(\S+) m", r"orientation error: +(\S+) rad", r"executable=True"],
    ),
    "ur5_circle": (["--duration", "2.5"], [r"over the last lap: max (\S+) m"]),
    "panda_avoid": (
        ["--duration", "1.5"],
        [r"without avoidance: closest (\S+) mm", r"with avoidance: closest (\S+) mm"],
    ),
    "user_tasks": (
        ["--duration", "0.5"],
        [r"largest command difference, user tasks - built-in tasks: (\S+) rad/s"],
    ),
    "ur5_tray": (
        ["--duration", "1.5"],
        [r"closed-chain error: max (\S+) m, tray (\S+) m",
         r"joint-limit margin: min (\S+) rad, peak speed (\S+) of the limit",
         r"closest pair: (\S+) mm"],
    ),
    "talos_balance": (
        ["--duration", "1.0"],
        [r"feet drift: (\S+) m, (\S+) rad", r"CoM horizontal error: (\S+) m",
         r"left hand error: (\S+) m", r"right hand error: (\S+) m"],
    ),
}  # fmt: skip

LIMITS = {"panda_reach": 5e-3, "ur5_circle": 1e-3, "talos_balance": 5e-3, "user_tasks": 1e-12}
#: ur5_tray: the closed chain within 0.1 mm, the tray on its circle within 1 mm; every joint
#: inside its position range and under its speed limit; no pair closer than 5 mm.
TRAY = (
    lambda chain, tray: chain <= 1e-4 and tray < 1e-3,
    lambda margin, speed: margin > 0.0 and speed <= 1.0,
    lambda closest: closest > 5.0,
)
#: panda_avoid: without avoidance the arm goes through the sphere (< -5 mm); with it, it keeps
#: the 10 mm safety distance (to 0.5 mm).
AVOIDANCE = (lambda closest: closest < -5.0, lambda closest: closest > 9.5)


def test_every_example_is_tested():
    scripts = {path.stem for path in (ROOT / "examples").glob("*.py")} - {"__init__"}
    assert scripts == set(EXAMPLES)


#: The top-level packages an example may import besides the standard library: the wheel's
#: dependencies (numpy, pinocchio and its coal) and example-robot-data, never the demo's.
ALLOWED = {"wbc", "example_robot_data", "numpy", "pinocchio", "coal"}


@pytest.mark.parametrize("path", sorted((ROOT / "examples").glob("*.py")), ids=lambda p: p.stem)
def test_examples_import_only_the_library(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
             for alias in node.names}  # fmt: skip
    names |= {node.module for node in ast.walk(tree)
              if isinstance(node, ast.ImportFrom) and node.module and not node.level}  # fmt: skip
    tops = {name.split(".")[0] for name in names}
    assert tops - ALLOWED <= set(sys.stdlib_module_names), tops - ALLOWED


@pytest.fixture(scope="module")
def library_only(tmp_path_factory) -> Path:
    """A folder holding only this checkout's ``wbc`` (a link), as an installed wheel gives it."""
    folder = tmp_path_factory.mktemp("library_only")
    (folder / "wbc").symlink_to(ROOT / "wbc", target_is_directory=True)
    return folder


@pytest.mark.parametrize("how", ["file", "module"])
@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_example_runs_and_reports(name, how, library_only):
    arguments, patterns = EXAMPLES[name]
    # As a file, the script's folder is first on the path and the root is not: the demo's
    # packages (robots/, experiments/) cannot be imported, only the library.
    command = ["-m", f"examples.{name}"] if how == "module" else [f"examples/{name}.py"]
    env = {**os.environ, "PYTHONPATH": str(library_only)}
    result = subprocess.run(
        [sys.executable, *command, *arguments],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=240,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    for pattern in patterns:
        match = re.search(pattern, result.stdout)
        assert match, f"{pattern!r} not in:\n{result.stdout}"
    if name == "ur5_tray":
        for check, pattern in zip(TRAY, patterns, strict=True):
            values = [float(v) for v in re.search(pattern, result.stdout).groups()]  # type: ignore[union-attr]
            assert check(*values), result.stdout
        return
    if name == "panda_avoid":
        values = [float(re.search(p, result.stdout).group(1)) for p in patterns]  # type: ignore[union-attr]
        assert all(check(v) for check, v in zip(AVOIDANCE, values, strict=True)), result.stdout
        return
    for pattern in patterns:
        for value in re.search(pattern, result.stdout).groups():  # type: ignore[union-attr]
            assert float(value) < LIMITS[name], result.stdout


def test_examples_are_short():
    for path in (ROOT / "examples").glob("*.py"):
        assert len(path.read_text().splitlines()) <= 85, path.name
