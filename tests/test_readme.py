"""The README's Python snippets run as printed, from a folder outside the checkout, with only
the library (``wbc``) and example-robot-data importable: no demo package on the path."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SNIPPETS = re.findall(
    r"```python\n(.*?)```", (ROOT / "README.md").read_text(encoding="utf-8"), re.S
)


def test_the_readme_has_the_library_example():
    section = (
        (ROOT / "README.md").read_text(encoding="utf-8").split("## The library in 15 lines")[1]
    )
    assert section.lstrip().startswith("```python\n") and SNIPPETS


@pytest.mark.parametrize("code", SNIPPETS, ids=[f"snippet{i}" for i in range(len(SNIPPETS))])
def test_readme_snippet_runs_from_any_folder(code, tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "wbc").symlink_to(ROOT / "wbc", target_is_directory=True)
    (tmp_path / "snippet.py").write_text(code, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "lib")}
    result = subprocess.run(
        [sys.executable, "snippet.py"], cwd=tmp_path, env=env, capture_output=True, text=True,
        timeout=240,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "solved" in result.stdout or not code.count("print("), result.stdout
