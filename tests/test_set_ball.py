"""The command line: bad input exits 2 with one line, and a replay a user can open offline."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments.set_ball import main
from tests.browser import foreground, load_rgb, screenshot


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "experiments.set_ball", *args],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--scenario", "nope"], "--scenario"),
        (["--ordering", "sideways"], "--ordering"),
        (["--solver", "magic"], "--solver"),
        (["--duration", "abc"], "--duration"),
        (["--duration", "-1"], "duration"),
        (["--dt", "0"], "dt"),
        (["--gravity", "-9.81"], "gravity"),
        (["--paddle-radius", "0"], "paddle_radius"),
        (["--p0", "1", "2"], "--p0"),
        (["--no-such-flag"], "--no-such-flag"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, needle):
    extra = [] if "--duration" in args else ["--duration", "0.01"]
    result = run_cli(*args, *extra)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert needle in lines[0]
    assert "Traceback" not in result.stderr


def test_short_run_writes_summary_and_log(tmp_path):
    summary_path = tmp_path / "summary.json"
    log_path = tmp_path / "episode.npz"
    status = main(
        ["--duration", "0.2", "--json", str(summary_path), "--log", str(log_path),
         "--plots", str(tmp_path / "plots")]
    )  # fmt: skip
    assert status == 0
    summary = json.loads(summary_path.read_text())
    assert summary["ticks"] == 100 and summary["reachable"]
    with np.load(log_path) as data:
        assert data["q"].shape == (100, 14)
    assert (tmp_path / "plots" / "ball_velocity.png").stat().st_size > 10_000
    assert (tmp_path / "plots" / "condition_numbers.png").stat().st_size > 10_000


def test_custom_throw_overrides_the_scenario(tmp_path):
    summary_path = tmp_path / "s.json"
    assert (
        main(["--duration", "0.05", "--v0", "-0.9", "0", "0.8", "--json", str(summary_path)]) == 0
    )
    throw = json.loads(summary_path.read_text())["throw"]
    assert throw["v0"] == [-0.9, 0.0, 0.8] and throw["p0"] == [1.5, 0.0, 1.5]


@pytest.mark.viewer
@pytest.mark.browser
def test_replay_of_an_episode_shows_the_robot_paddle_and_ball(tmp_path: Path):
    html = tmp_path / "replay.html"
    assert main(["--duration", "1.0", "--html", str(html)]) == 0
    text = html.read_text(encoding="utf-8")
    assert "MeshCat.Viewer" in text and len(text) > 5_000_000  # both arms' meshes inlined
    png = tmp_path / "replay.png"
    screenshot(html, png, tmp_path)
    image = load_rgb(png)
    robot = (image.min(axis=-1) > 120) & (np.ptp(image, axis=-1) < 40)
    paddle = (image[..., 0] > 150) & (image[..., 1] < 120) & (image[..., 2] < 70)
    assert foreground(png).mean() > 0.01, "the screenshot looks like an empty background"
    assert robot.sum() > 3000, "no robot in the screenshot"
    assert paddle.sum() > 200, "no paddle (or ball) in the screenshot"
