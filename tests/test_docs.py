"""The API reference site builds strictly (warnings are errors), documents every public name,
and renders in a browser."""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.browser import find_chromium, load_rgb, screenshot

ROOT = Path(__file__).resolve().parents[1]
PUBLIC = ("wbc", "wbc.tasks", "wbc.limits", "wbc.constraints", "wbc.checks", "wbc.models",
          "wbc.solver", "wbc.viz", "robots")  # fmt: skip

pytest.importorskip("mkdocs")
pytest.importorskip("mkdocstrings")


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site built once, strictly, into a temporary directory."""
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=240,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    return out


def test_every_public_name_is_documented(site):
    anchors = set()
    for page in site.rglob("*.html"):
        anchors |= set(re.findall(r'id="([\w.]+)"', page.read_text(encoding="utf-8")))
    for module_name in PUBLIC:
        module = importlib.import_module(module_name)
        missing = [n for n in module.__all__ if not any(a.endswith(f".{n}") for a in anchors)]
        assert not missing, f"{module_name}: {missing} have no entry in the API reference"


def test_pages_exist_and_roles_are_rendered_as_code(site):
    pages = ("index", "hierarchy", "report", "examples", "panda-limits", "your-robot",
             "extending", "api/tasks")  # fmt: skip
    for page in pages:
        assert (site / f"{page}.html").exists(), page
    tasks = (site / "api" / "tasks.html").read_text(encoding="utf-8")
    assert ":class:" not in tasks and "FrameTask" in tasks
    # the literal blocks' markers (ComTask's lone ``::``, FrameTask's ``...)::``) are not shown
    assert "::</p>" not in tasks and "<p>::" not in tasks
    assert "J = J_com" in tasks
    for page in ("your-robot", "extending"):  # in the navigation of every page
        assert f'href="{page}.html"' in (site / "index.html").read_text(encoding="utf-8"), page
    examples = (site / "examples.html").read_text(encoding="utf-8")
    assert "braking_command" in examples and "talos_balance" in examples  # the sources


def test_library_docstrings_do_not_lean_on_the_report():
    for path in (ROOT / "wbc").rglob("*.py"):
        if "solver" in path.parts:  # its history notes point at docs/report.md
            continue
        assert not re.search(r"\bthe report\b", path.read_text(encoding="utf-8")), path


@pytest.mark.browser
def test_an_api_page_renders_in_chromium(site, tmp_path):
    if find_chromium() is None:
        pytest.skip("chromium is not installed")
    page = site / "api" / "solver.html"
    png = tmp_path / "solver.png"
    screenshot(page, png, tmp_path)
    image = load_rgb(png)
    assert image.std() > 10.0 and len(np.unique(image.reshape(-1, 3), axis=0)) > 50  # not blank
    args = [find_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run"]
    args += ["--disable-background-networking", "--disable-component-update", "--disable-sync"]
    args += [f"--user-data-dir={tmp_path / 'dom'}", "--dump-dom", page.resolve().as_uri()]
    dom = subprocess.run(args, capture_output=True, text=True, timeout=180).stdout
    assert "LexicographicSolver" in dom and "solve_lexicographic" in dom
