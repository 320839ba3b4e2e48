"""experiments.setter.set_reach: a rally's set goal is checked against the arms' reach before it
runs, and set_ball refuses an unreachable one with the range (one line, status 2)."""

from __future__ import annotations

import numpy as np
import pytest

from experiments import set_ball
from experiments.setter.act.setter import BallSetter, SetterSettings
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import make_throw
from experiments.setter.plan.set_plan import SetGoal
from experiments.setter.set_reach import (
    HOME_CENTER,
    REACH_UP,
    REACH_X,
    REACH_Y,
    planned_impacts,
    set_goal_problem,
)

UP = np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def setter(dual_panda):
    return BallSetter(dual_panda, SetterSettings(), 9.81)


def test_home_center_is_the_setter_s(setter):
    np.testing.assert_allclose(setter.home_center, HOME_CENTER, atol=5e-3)


@pytest.mark.parametrize(
    "direction",
    [(1, 0, 0, REACH_X), (-1, 0, 0, REACH_X), (0, 1, 0, REACH_Y), (0, -1, 0, REACH_Y),
     (0, 0, 1, REACH_UP)],
    ids=["+x", "-x", "+y", "-y", "up"],
)  # fmt: skip
def test_the_documented_reach_is_the_probe_s(setter, direction):
    axis, reach = np.array(direction[:3], dtype=float), direction[3]
    assert setter.check_reachable(setter.home_center + reach * axis, UP)[0]
    assert not setter.check_reachable(setter.home_center + (reach + 0.1) * axis, UP)[0]


def test_a_height_goal_meets_the_ball_twice_at_one_point():
    world = BallWorld(gravity=1.0, restitution=0.8)
    first, second = planned_impacts(make_throw("report"), world, SetGoal(height=0.6))
    np.testing.assert_allclose(second.point, first.point, atol=1e-9)
    np.testing.assert_allclose(first.apex_target, first.point + np.array([0, 0, 0.6]))


def test_a_target_goal_meets_the_ball_beyond_the_apex():
    world = BallWorld(gravity=1.0, restitution=1.0)
    target = np.array([0.3, 0.1, 2.4])
    first, second = planned_impacts(make_throw("report"), world, SetGoal(target=tuple(target)))
    assert first.point[2] < HOME_CENTER[2]  # so the ball falls back through the first's height
    np.testing.assert_allclose(second.point[:2], 2 * target[:2] - first.point[:2], atol=1e-9)
    assert second.point[2] == pytest.approx(first.point[2])
    np.testing.assert_allclose(second.apex_target, target)


def test_an_apex_below_the_impact_is_no_set():
    problem = planned_impacts(make_throw("report"), BallWorld(1.0), SetGoal(target=(100, 0, 0)))
    assert isinstance(problem, str) and "above the first impact" in problem and "+-0.6 m" in problem


def test_an_unreachable_impact_is_named_with_the_range_and_a_hint(setter):
    world = BallWorld(gravity=9.81, restitution=0.8)
    problem = set_goal_problem(setter, make_throw("report", 9.81), world, SetGoal(0.6), "--x")
    assert problem is not None and problem.startswith("--x: the first impact, at (1.33")
    assert "out of the arms' reach" in problem and "try --scenario random" in problem
    assert set_goal_problem(setter, make_throw("random", 9.81, 1), world, SetGoal(0.6), "-") is None


def _refused(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exit_info:
        set_ball.main(argv)
    assert exit_info.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == "" and len(captured.err.strip().splitlines()) == 1, captured.err
    return captured.err.strip()


def _never(*args, **kwargs):
    raise AssertionError("ran before the set goal was checked")


def test_set_ball_refuses_a_target_below_the_impact_before_loading(capsys, monkeypatch):
    monkeypatch.setattr("robots.load_dual_panda", _never)
    line = _refused(["--set-target", "100", "0", "0"], capsys)
    assert line.startswith("python -m experiments.set_ball: error: --set-target 100 0 0: ")


def test_set_ball_refuses_the_readme_camera_flags_on_the_report_throw(
    dual_panda, capsys, monkeypatch
):
    monkeypatch.setattr("robots.load_dual_panda", lambda **kwargs: dual_panda)
    monkeypatch.setattr("experiments.setter.rally_episode.start_rally_episode", _never)
    argv = ["--gravity", "9.81", "--restitution", "0.8", "--set-height", "0.6",
            "--ball-noise", "0.003", "--camera-rate", "100", "--latency", "0.01", "--seed", "1"]  # fmt: skip
    line = _refused(argv, capsys)
    assert "--set-height 0.6: the first impact" in line and "try --scenario random" in line
