"""End-to-end episodes: the report throw is caught, set straight up, and keeps bouncing."""

from __future__ import annotations

import json

import numpy as np
import pytest

from experiments.setter.act.setter import SetterSettings
from experiments.setter.episode import run_episode
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import Throw, make_throw
from experiments.setter.record.storage import save_json, save_log_arrays


@pytest.fixture(scope="module")
def report_episode(dual_panda):
    return run_episode(
        dual_panda, make_throw("report"), SetterSettings(), BallWorld(), 6.0, record_conditions=True
    )


def test_report_throw_is_set_straight_up_and_keeps_bouncing(report_episode):
    summary = report_episode.summary()
    assert summary["reachable"] and summary["caught"]
    assert summary["xy_speed_after_first_impact"] < 0.01
    assert summary["bounces"] >= 2  # at g = 1 a bounce takes ~2.3 s
    for impact in summary["impacts"]:
        assert impact["xy_speed_after"] < 0.01
        assert impact["position_error"] < 0.05
        # an elastic reflection keeps the speed relative to the paddle (which is at rest to
        # within nm/s: the posture's bounded correction still moves the arms' redundancy)
        paddle = np.asarray(impact["paddle_velocity"])
        assert np.linalg.norm(np.asarray(impact["velocity_after"]) - paddle) == pytest.approx(
            np.linalg.norm(np.asarray(impact["velocity_before"]) - paddle), rel=1e-9
        )
    assert summary["closed_chain_error_max"] < 1e-3
    assert summary["joint_limit_violation_max"] <= 1e-9
    assert summary["unsolved_ticks"] == 0


def test_log_shapes_and_summary_keys(report_episode):
    arrays = report_episode.arrays
    ticks = report_episode.ticks
    rows = ticks + report_episode.braking_ticks  # the braking ticks are logged after the rest
    assert ticks == 3000
    assert arrays["q"].shape == (rows, 14)
    assert arrays["residuals"].shape == (rows, 4)
    assert np.all(np.isfinite(arrays["condition_stacked"][~arrays["braking"]]))
    summary = report_episode.summary()
    for key in (
        "impacts", "closed_chain_error_max", "joint_limit_violation_max", "condition_number",
        "ticks", "reachable", "executable", "velocity_ratio_max", "acceleration_ratio_max",
        "jerk_ratio_max", "first_violation", "braking_ticks", "braking_chain_error_max",
    ):  # fmt: skip
        assert key in summary
    assert set(summary["condition_number"]) == {"mean", "std"}
    json.dumps(summary)  # JSON-serialisable


def test_unreachable_throw_completes_and_says_so(dual_panda):
    throw = Throw(np.array([1.5, 1.8, 1.9]), np.array([-1.0, 0.0, 0.5]))
    log = run_episode(dual_panda, throw, duration=1.0)
    summary = log.summary()
    assert not summary["reachable"] and not summary["caught"]
    assert log.ticks == 500
    # condition numbers are opt-in: by default their columns stay NaN
    assert np.all(np.isnan(log.arrays["condition_stacked"]))
    assert summary["condition_number"] == {"mean": None, "std": None}
    # no plan: the setter looks for one again every REPLAN_PERIOD, and each attempt is logged
    assert [plan["t"] for plan in summary["plans"]] == pytest.approx([0.0, 0.25, 0.5, 0.75])
    assert summary["closed_chain_error_max"] < 1e-4


def test_same_seed_same_result(dual_panda):
    throw = make_throw("random", seed=5)
    first = run_episode(dual_panda, throw, duration=0.5)
    second = run_episode(dual_panda, throw, duration=0.5)
    # ProxQP is deterministic only to the last bits (its Eigen kernels depend on where memory
    # lands), so reruns agree to round-off, not bit for bit.
    np.testing.assert_allclose(first.arrays["q"], second.arrays["q"], rtol=0, atol=1e-9)


def test_logs_are_written_atomically_and_reload(tmp_path, report_episode):
    npz = save_log_arrays(tmp_path / "log.npz", report_episode)
    summary_path = save_json(tmp_path / "summary.json", report_episode.summary())
    with np.load(npz) as data:
        np.testing.assert_array_equal(data["q"], report_episode.arrays["q"])
    assert json.loads(summary_path.read_text())["ticks"] == report_episode.ticks
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "log.npz",
        "summary.json",
    ]  # no temp files


def test_summary_json_is_strict(tmp_path):
    """NaN and infinities become null: every JSON reader can load the files."""
    path = save_json(tmp_path / "s.json", {"a": float("nan"), "b": [1.0, float("inf")], "c": 2})
    assert json.loads(path.read_text()) == {"a": None, "b": [1.0, None], "c": 2}
    assert "NaN" not in path.read_text()


def test_condition_recorder_batches_agree_with_one_tick_at_a_time():
    from types import SimpleNamespace

    from experiments.setter.record.episode_log import (
        CONDITION_BATCH,
        ConditionRecorder,
        allocate_arrays,
    )
    from wbc.solver import condition_number

    rng = np.random.default_rng(3)
    names, starts = ("closed_chain", "position", "normal", "posture"), np.array([0, 6, 9, 11, 25])
    n = CONDITION_BATCH + 5  # one full batch and a flushed rest
    arrays = allocate_arrays(n, 14, 4)
    recorder = ConditionRecorder(arrays)
    kept = []
    for k in range(n):
        stacked = np.vstack([rng.standard_normal((11, 14)), np.eye(14)])
        problem = SimpleNamespace(A=stacked, layout=SimpleNamespace(row_starts=starts))
        recorder.record(k, SimpleNamespace(problem=problem, level_names=names))
        kept.append(stacked)
    recorder.flush()
    for k in (0, CONDITION_BATCH - 1, n - 1):
        chain, position, normal = kept[k][:6], kept[k][6:9], kept[k][9:11]
        assert arrays["condition_stacked"][k] == condition_number(
            np.vstack([chain, normal, position])
        )
        assert arrays["condition_tasks"][k].tolist() == [
            condition_number(chain), condition_number(normal), condition_number(position), 1.0
        ]  # fmt: skip
