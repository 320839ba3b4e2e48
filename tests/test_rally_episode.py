"""Issue 14 end to end: rally episodes, the study's summary, the command lines' refusals."""

from __future__ import annotations

import argparse
from types import SimpleNamespace

import numpy as np
import pytest

from experiments import rally as rally_cli
from experiments import set_ball
from experiments.make_report import rally_section
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import make_throw
from experiments.setter.plan.set_plan import SetGoal
from experiments.setter.rally_episode import (
    RallyOptions,
    measured_apex_errors,
    start_rally_episode,
)
from experiments.setter.sense.sensing import CameraSettings
from experiments.setter.studies.rally_results import markdown_table, plot_rally, summarise_rally


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--ball-noise", "0.01"], "need --set-height or --set-target"),
        (["--set-height", "0.6", "--restitution", "1.5"], "--restitution must lie in [0, 1]"),
        (["--set-height", "-1"], "--set-height must be"),
        (["--seed", "3", "--set-height", "0.6"], "--seed only applies"),
        (["--set-height", "0.6", "--camera-rate", "0"], "--camera-rate must be"),
        (["--set-height", "0.6", "--set-target", "0", "0", "2"], "not allowed with"),
    ],
)
def test_set_ball_refuses_bad_rally_options_in_one_line(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        set_ball.main(argv)
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1


def test_set_ball_accepts_a_seed_with_a_camera():
    parser = set_ball.build_parser()
    args = parser.parse_args(["--seed", "3", "--set-height", "0.6", "--ball-noise", "0.003"])
    set_ball.check_arguments(parser, args)  # no exit


@pytest.mark.parametrize(
    "argv", [["--throws", "0"], ["--restitution", "2"], ["--noise", "-1"], ["--latency", "-1"]]
)
def test_the_rally_study_refuses_bad_values(argv, capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        rally_cli.main([*argv, "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1


def _row(level, noise, seed, sets, dz, dxy):
    return {
        "level": level, "noise": noise, "seed": seed, "duration": 15.0, "reachable": True,
        "kept": sets >= 15, "consecutive_sets": sets, "longest_in_band": sets,
        "apex_height_errors": " ".join(map(str, dz)), "apex_xy_errors": " ".join(map(str, dxy)),
        "executable": True, "acceleration_ratio_max": 1.0, "jerk_ratio_max": 1.0,
    }  # fmt: skip


def test_the_rally_summary_table_plots_and_report_section(tmp_path):
    rows = [
        _row("exact", None, 0, 21, [0.001, -0.002], [0.001, 0.0]),
        _row("exact", None, 1, 20, [0.004], [0.002]),
        _row("3mm", 0.003, 0, 5, [0.02, -0.3], [0.01, 0.02]),
        _row("3mm", 0.003, 1, 21, [0.01], [0.004]),
    ]
    summary = summarise_rally(rows)
    assert summary["exact"]["kept"]["count"] == 2 and summary["3mm"]["kept"]["rate"] == 0.5
    assert summary["exact"]["apex_height_error"]["median"] == pytest.approx(0.002)
    assert summary["3mm"]["consecutive_sets"]["median"] == 13
    args = argparse.Namespace(gravity=9.81, restitution=0.8, height=0.6, limits="panda",
                              duration=15.0, rate=100.0, latency=0.01)  # fmt: skip
    table = markdown_table(summary, args)
    assert "| exact | 2 | 100% [" in table and "| 3mm | 2 | 50% [" in table
    paths = plot_rally(rows, tmp_path / "rally")
    assert all(path.stat().st_size > 1000 for path in paths)
    from experiments.setter.record.storage import save_json, write_bytes_atomically

    save_json(tmp_path / "rally" / "summary.json", {"levels": summary})
    write_bytes_atomically(tmp_path / "rally" / "summary.md", table.encode())
    section = "\n".join(rally_section(tmp_path))
    assert "exact: apex height error median <= 1 cm: 0.002 (met)" in section
    assert "3mm: >= 90% of throws kept: 0.5 (NOT met)" in section
    assert "MotrixLab" in section and "QuadruJuggle" in section


def test_a_mujoco_rally_summary_carries_the_torque_and_weld_figures():
    physics = {"torque_ratio_max": 0.4, "torque_demand_ratio_max": 0.9, "tracking_error_max": 0.01,
               "weld_force_p95": 12.0, "weld_force_max": 30.0, "weld_torque_p95": 1.5}  # fmt: skip
    rows = [{**_row("3mm", 0.003, seed, 20, [0.01], [0.01]), **physics,
             "weld_force_p95": 10.0 + seed} for seed in range(3)]  # fmt: skip
    entry = summarise_rally(rows)["3mm"]
    assert entry["torque_demand_ratio_max"] == 0.9 and entry["weld_force_max"] == 30.0
    assert entry["weld_force_p95"] == {"median": 11.0, "max": 12.0}
    args = argparse.Namespace(gravity=9.81, restitution=0.8, height=0.6, limits="panda",
                              duration=15.0, rate=100.0, latency=0.01)  # fmt: skip
    table = markdown_table(summarise_rally(rows), args)
    assert "torque / tau_max (demand)" in table and "| 0.9 | 11 / 12 | 1.5 |" in table
    # a kinematic run (NaN physics columns, as rows.csv holds them): null figures, no columns
    kinematic = summarise_rally([{**row, **dict.fromkeys(physics, float("nan"))} for row in rows])
    assert kinematic["3mm"]["torque_demand_ratio_max"] is None
    assert "torque" not in markdown_table(kinematic, args)


@pytest.mark.viewer
def test_the_rally_writes_the_first_episodes_replay(tmp_path, capsys):
    html = tmp_path / "rally.html"
    argv = ["--throws", "1", "--duration", "0.5", "--no-exact", "--noise", "3", "--no-progress",
            "--out", str(tmp_path / "rally"), "--html", str(html)]  # fmt: skip
    assert rally_cli.main(argv) == 0
    assert "MeshCat.Viewer" in html.read_text(encoding="utf-8")
    assert f"wrote {html}" in capsys.readouterr().out


def _rally(dual_panda, seed, camera):
    return start_rally_episode(
        dual_panda, make_throw("random", 9.81, seed),
        RallyOptions(SetGoal(height=0.6), camera, seed), world=BallWorld(9.81, 0.8),
        duration=15.0, stop_below=1.0, record_conditions=False,
    ).finish().summary()  # fmt: skip


def test_the_measured_apex_is_the_flights_against_the_plan():
    """A flight sampled every 2 ms between two set impacts: the apex between the samples, the
    second flight cut off by the log's end before its apex."""
    g, dt = 9.81, 0.002
    t = np.arange(0.0, 0.95, dt)
    first, second = 0.1011, 0.8003  # between the samples
    z = np.where(t < first, 2.0, 1.2 + 3.0 * (t - first) - 0.5 * g * (t - first) ** 2)
    z = np.where(t < second, z, 1.1 + 3.0 * (t - second))
    apex = 1.2 + 3.0**2 / (2 * g)
    impacts = [
        {"t": first, "apex_target": [0.0, 0.0, apex + 0.004]},
        {"t": 0.5},  # not a set (no plan): skipped, but it ends the first flight's window
        {"t": second, "apex_target": [0.0, 0.0, 1.7]},
    ]
    position = np.zeros((len(t), 3))
    position[:, 2] = z
    log = SimpleNamespace(arrays={"t": t, "ball_position": position}, impacts=impacts)
    errors = measured_apex_errors(log)  # type: ignore[arg-type]
    assert errors[0] == pytest.approx(-0.004, abs=1e-9)
    assert errors[1] is None
    impacts[1]["t"] = 0.3  # before the first flight's apex (0.407 s)
    assert measured_apex_errors(log) == [None, None]  # type: ignore[arg-type]


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_exact_sensing_keeps_setting_to_the_apex_for_15_s(dual_panda):
    summary = _rally(dual_panda, 0, None)
    assert summary["consecutive_sets"] >= 15
    assert summary["apex_height_error"]["median"] <= 0.01
    assert summary["apex_height_error"]["p95"] <= 0.03
    assert summary["apex_xy_error"]["median"] <= 0.01
    # the exact flight reaches the apex predicted from the release: measured = predicted
    reached = [v for v in summary["measured_apex_height_errors"] if v is not None]
    assert len(reached) >= summary["consecutive_sets"] - 1
    assert summary["measured_apex_height_error"]["median"] <= 0.01
    assert summary["executable"] and summary["last_command_max"] == 0.0
    for impact in summary["impacts"]:  # the bounce obeys the moving-paddle law with e = 0.8
        v_in, v_out = np.array(impact["velocity_before"]), np.array(impact["velocity_after"])
        n, v_p = np.array(impact["normal"]), np.array(impact["paddle_velocity"])
        np.testing.assert_allclose(v_out, v_in - 1.8 * ((v_in - v_p) @ n) * n, atol=1e-9)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_a_3_mm_camera_keeps_the_rally_going(dual_panda):
    summary = _rally(dual_panda, 1, CameraSettings(0.003, 100.0, 0.01))
    assert summary["consecutive_sets"] >= 15
    assert summary["apex_height_error"]["median"] <= 0.03
    assert summary["executable"]
    assert summary["revisions"] > 0
