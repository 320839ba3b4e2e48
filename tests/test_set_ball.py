"""The command line: bad input exits 2 with one line, and a replay a user can open offline."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments import set_ball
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
        (["--limits", "infinite"], "--limits"),
        (["--v0", "0", "0", "1e9", "--duration", "0.5"], "possible: a speed <="),
        (["--scenario", "random", "--seed", "-1"], "--seed: must be >= 0 (an integer), got -1"),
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


@pytest.fixture
def no_episode(monkeypatch):
    """set_ball's simulation fails the test if it starts."""

    def never(args):
        raise AssertionError("the episode ran before the arguments were checked")

    monkeypatch.setattr(set_ball, "_run", never)


def _refused(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and captured.out == "", captured.err
    return lines[0]


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["--dt", "1"], ("--dt 1 s is too large", f"(0, {set_ball.MAX_DT:g}]")),
        (["--dt", "0.06"], ("too large",)),
        (["--dt", "0"], ("not > 0",)),
        (["--dt", "nan"], ("--dt",)),
        (["--duration", "1e9"], ("maximum is", "GiB")),
        (["--duration", "1e5", "--dt", "0.001"], ("maximum is",)),
        (["--duration", "inf"], ("--duration",)),
        (["--seed", "3"], ("--seed only applies to --scenario random",)),
        (["--scenario", "edge", "--seed", "0"], ("--seed only applies to --scenario random",)),
    ],
)
def test_bad_values_are_refused_before_simulating(argv, needles, capsys, no_episode):
    line = _refused(argv, capsys)
    for needle in needles:
        assert needle in line


@pytest.mark.parametrize("option", ["--json", "--log", "--html", "--plots"])
@pytest.mark.parametrize("kind", ["parent-is-a-file", "deep-under-a-file", "kind-mismatch"])
def test_unwritable_output_is_refused_before_simulating(option, kind, tmp_path, capsys, no_episode):
    blocker = tmp_path / "file.txt"
    blocker.write_text("a regular file")
    path = {
        "parent-is-a-file": blocker / "out.x",
        "deep-under-a-file": blocker / "a" / "b" / "out.x",
        # --plots wants a folder (here a file); the others want a file (here a folder)
        "kind-mismatch": blocker if option == "--plots" else tmp_path,
    }[kind]
    line = _refused([option, str(path)], capsys)
    assert line.startswith(f"python -m experiments.set_ball: error: {option}: ")


def test_good_values_reach_the_episode(tmp_path, monkeypatch):
    seen = []
    monkeypatch.setattr(set_ball, "_run", lambda args, interruption=None: seen.append(args) or 0)
    argv = ["--scenario", "random", "--seed", "7", "--dt", str(set_ball.MAX_DT)]
    assert main([*argv, "--json", str(tmp_path / "new" / "s.json"), "--plots", str(tmp_path)]) == 0
    assert seen[0].seed == 7
    assert main([]) == 0 and seen[1].seed is None  # the report throw: no seed involved
    assert not (tmp_path / "new").exists()  # checking creates nothing


def test_log_size_estimate_bounds_the_real_log():
    from experiments.cli import LOG_BYTES_PER_TICK
    from experiments.setter.record.episode_log import allocate_arrays

    arrays = allocate_arrays(1000, 14, 4)  # the dual Panda, four levels
    assert sum(a.nbytes for a in arrays.values()) <= 1000 * LOG_BYTES_PER_TICK


def test_the_largest_dt_runs(tmp_path):
    path = tmp_path / "s.json"
    assert main(["--dt", str(set_ball.MAX_DT), "--duration", "2", "--json", str(path)]) == 0
    summary = json.loads(path.read_text())
    assert summary["ticks"] == 40 and summary["caught"]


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
    assert summary["executable"] and summary["first_violation"] is None
    with np.load(log_path) as data:
        assert data["q"].shape == (100 + summary["braking_ticks"], 14)
        assert not np.any(data["q_dot"][-1])  # at rest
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


@pytest.mark.viewer
def test_a_mujoco_run_logs_summarises_and_replays_its_physics(tmp_path, capsys):
    summary_path, log_path, html = tmp_path / "s.json", tmp_path / "e.npz", tmp_path / "r.html"
    argv = ["--sim", "mujoco", "--duration", "0.2", "--json", str(summary_path)]
    assert main([*argv, "--log", str(log_path), "--html", str(html)]) == 0
    summary = json.loads(summary_path.read_text())
    assert summary["sim"] == "mujoco" and summary["executable"]
    assert 0.0 < summary["torque_demand_ratio_max"] <= 1.0  # holding the paddle up
    assert summary["weld_force"]["max"] > 0.0 and summary["tracking_error"]["max"] > 0.0
    assert summary["paddle_contact_steps"] == 0  # the ball is still in the air
    with np.load(log_path) as log:
        rows = summary["ticks"] + summary["braking_ticks"]
        assert log["weld_force"].shape == (rows, 3)
        assert log["torque_demand_ratio"].shape == (rows, 14)
    assert "weld force median / p95 / max (N)" in capsys.readouterr().out
    text = html.read_text(encoding="utf-8")
    assert "MeshCat.Viewer" in text and len(text) > 5_000_000  # the replay page, meshes inlined


def test_ideal_limits_are_an_option_and_the_checker_still_reports(tmp_path, capsys):
    path = tmp_path / "s.json"
    assert main(["--limits", "ideal", "--duration", "0.1", "--json", str(path)]) == 0
    summary = json.loads(path.read_text())
    assert summary["settings"]["limits"] == "ideal" and summary["braking_ticks"] == 0
    assert not summary["executable"]  # the last command is not zero, at least
    for key in ("velocity_ratio_max", "acceleration_ratio_max", "jerk_ratio_max"):
        assert summary[key] >= 0.0
    assert "executable on a Panda" in capsys.readouterr().out


def test_real_robots_are_refused_without_the_confirmation_before_any_connection(monkeypatch):
    from experiments.franka.pair import ArmPair

    def never(*args, **kwargs):
        raise AssertionError("a connection was attempted")

    monkeypatch.setattr(ArmPair, "start", never)
    result = run_cli("--robot-ip", "192.0.2.1", "192.0.2.2")  # the documentation range
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "--i-have-cleared-the-workspace" in lines[0]
    assert "docs/real-robot.md" in lines[0]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--i-have-cleared-the-workspace"], "confirms a run on --robot-ip"),
        (["--robot-ip", "a", "b", "--i-have-cleared-the-workspace", "--sim", "mujoco"],
         "takes no --sim"),
        (["--robot-ip", "a", "b", "--i-have-cleared-the-workspace", "--dt", "0.0015"],
         "whole 1 ms cycles"),
        (["--sim", "franka", "--dt", "0.0015"], "--sim franka runs a Panda's 1 kHz cycles"),
        (["--virtual-ball"], "needs --robot-ip"),
        (["--robot-ip", "a", "b", "--i-have-cleared-the-workspace"],
         "--robot-ip needs --robot-model: fr3"),
    ],
    ids=["confirm_alone", "with_sim", "dt", "franka_dt", "virtual_ball_alone", "no_model"],
)  # fmt: skip
def test_robot_flags_are_checked_before_anything_runs(argv, needle, capsys, no_episode):
    assert needle in _refused(argv, capsys)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--robot-model", "fr3", "--limits", "panda"], "--limits panda are another robot's"),
        (["--robot-model", "panda", "--limits", "fr3"], "--limits fr3 are another robot's"),
        (["--robot-model", "fr3", "--limits", "ideal"], "use --robot-model panda"),
        (["--robot-model", "fr3", "--sim", "mujoco"], "--sim mujoco simulates Pandas"),
        (["--robot-model", "kuka"], "--robot-model"),
    ],
)
def test_the_robot_model_and_its_limits_must_agree(argv, needle, capsys, no_episode):
    assert needle in _refused([*argv, "--duration", "0.01"], capsys)


@pytest.mark.parametrize(("argv", "limits"), [([], "panda"), (["--robot-model", "fr3"], "fr3")])
def test_the_limits_follow_the_robot_model(argv, limits, monkeypatch):
    seen = []
    monkeypatch.setattr(set_ball, "_run", lambda args, interruption: seen.append(args.limits))
    main([*argv, "--duration", "0.01"])
    assert seen == [limits]
