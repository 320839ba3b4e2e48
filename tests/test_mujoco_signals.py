"""Choosing the simulator, and a short MuJoCo episode end to end with its signals summarised."""

from __future__ import annotations

import numpy as np
import pytest

from experiments import rally, set_ball
from experiments.mujoco.contact import CONTACT_STEP
from experiments.mujoco.signals import (
    SIGNAL_KEYS,
    make_simulator,
    signal_rows,
    signal_summary,
    sim_refusal,
)
from experiments.mujoco.world import MujocoWorld
from experiments.setter.act.setter import SetterSettings
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import make_throw
from experiments.setter.plan.set_plan import SetGoal
from experiments.setter.rally_episode import RallyOptions, start_rally_episode


@pytest.fixture(scope="module")
def rally_log(dual_panda):
    """The rally's first set in MuJoCo (seed 0: the impact at 0.83 s), 1.2 s of simulation."""
    ball_world = BallWorld(gravity=9.81, restitution=0.8)
    simulator = make_simulator("mujoco", dual_panda, ball_world, 0.002)
    assert isinstance(simulator, MujocoWorld)
    return start_rally_episode(
        dual_panda, make_throw("random", 9.81, 0), RallyOptions(SetGoal(height=0.6)),
        SetterSettings(), ball_world, 1.2, record_conditions=False, simulator=simulator,
    ).finish()  # fmt: skip


def test_a_short_mujoco_rally_sets_the_ball_with_a_panda_executable_command(rally_log):
    summary = rally_log.summary()
    assert summary["bounces"] == 1
    impact = summary["impacts"][0]
    assert abs(impact["apex_height_error"]) < 0.03
    assert impact["velocity_after"][2] > 3.0  # sent up towards its 0.6 m apex
    assert summary["executable"]


def test_the_signals_are_logged_and_summarised(rally_log):
    arrays = rally_log.arrays
    rows = len(arrays["t"])
    assert arrays["joint_torque"].shape == (rows, 14)
    assert arrays["weld_force"].shape == (rows, 3)
    physics = signal_summary(arrays, rally_log.impacts)
    assert 0.0 < physics["torque_ratio_max"] <= 1.0
    assert physics["torque_saturated_ticks"] == 0
    assert 0.0 < physics["tracking_error"]["max"] < 0.01  # rad
    assert 0.0 < physics["weld_force"]["p95"] <= physics["weld_force"]["max"] < 100.0
    duration = physics["contact_duration"]["max"]
    assert 0.0 < duration <= 3e-3 and 0.0 < physics["contact_depth"]["max"] <= 3e-3
    assert physics["paddle_contact_steps"] == round(duration / CONTACT_STEP)  # one impact
    assert physics["coarse_contact_steps"] == 0
    assert physics["physics_steps"] == 2 * rows + physics["extra_physics_steps"]
    assert 0 < physics["extra_physics_steps_per_impact"] <= 5 * 99  # a few fine 1 ms periods
    lines = dict(signal_rows(physics))
    assert "weld force median / p95 / max (N)" in lines
    assert "paddle contact median / p95 / max (ms)" in lines


def test_the_measured_apex_is_near_the_plan(rally_log):
    summary = rally_log.summary()
    (error,) = summary["measured_apex_height_errors"]
    assert error is not None and abs(error) < 0.01
    assert summary["measured_apex_height_bias"] == error


def test_a_kinematic_log_has_no_physics_statistics(dual_panda):
    assert make_simulator("kinematic", dual_panda, BallWorld(), 0.002) is None
    assert signal_summary({"t": np.zeros(3)}) == dict.fromkeys(SIGNAL_KEYS)  # every key, null
    assert signal_rows({}) == []


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--solver", "nullspace"], "needs --solver qp (got --solver nullspace)"),
        (["--limits", "ideal"], "needs --limits panda (got --limits ideal)"),
        (["--dt", "0.0025"], "whole number of its 0.001 s physics steps"),
        (["--scenario", "collision"], "no obstacles"),
        (["--restitution", "0.05"], "the MuJoCo contact reaches restitutions from 0.1"),
    ],
    ids=["nullspace", "ideal-limits", "dt", "collision-scenario", "restitution"],
)
def test_the_command_line_refuses_what_mujoco_cannot_run(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        set_ball.main(["--sim", "mujoco", *argv])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1


def test_the_rally_refuses_a_restitution_the_contact_cannot_reach(capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        rally.main(["--sim", "mujoco", "--restitution", "0.02", "--out", str(tmp_path / "r")])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert "reaches restitutions from" in error and error.count("\n") == 1
    assert not (tmp_path / "r").exists()  # refused before anything ran


def test_the_rally_is_told_only_the_flags_it_has(capsys, tmp_path):
    # the rally has --limits but no --solver: its refusal must not suggest one
    with pytest.raises(SystemExit) as exit_info:
        rally.main(["--sim", "mujoco", "--limits", "ideal", "--out", str(tmp_path / "r")])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert "needs --limits panda (got --limits ideal)" in error and "--solver" not in error
    assert "--solver" not in rally.build_parser().format_help()


def test_kinematic_runs_anything():
    assert sim_refusal("kinematic", 0.0025, "collision", "nullspace", "ideal") is None
