"""The endurance study: its jobs, a tiny run end to end (rows, summary, figure; resumable), and
the bars read from rows."""

from __future__ import annotations

import json

import pytest

from experiments.endurance import build_jobs, build_parser, main
from experiments.mujoco.endurance_results import summarise_condition


def test_the_jobs_are_seed_major_both_conditions_per_seed():
    args = build_parser().parse_args(["--seeds", "2", "--mismatch-seeds", "3"])
    jobs = build_jobs(args)
    assert [(j.condition, j.seed, j.duration) for j in jobs] == [
        ("nominal", 0, 300.0), ("mismatch", 0, 300.0), ("nominal", 1, 300.0),
        ("mismatch", 1, 300.0), ("mismatch", 2, 300.0),
    ]  # fmt: skip


def test_a_tiny_study_writes_its_rows_summary_and_figure_and_resumes(tmp_path, capsys):
    argv = ["--seeds", "1", "--duration", "0.4", "--mismatch-seeds", "1",
            "--mismatch-duration", "0.4", "--out", str(tmp_path), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["conditions"]) == {"nominal", "mismatch"}
    assert summary["conditions"]["mismatch"]["seeds"] == 1
    rows = (tmp_path / "rows.csv").read_text().splitlines()
    assert len(rows) == 3 and "internal_force_p99" in rows[0] and "contact_duration_max" in rows[0]
    assert (tmp_path / "internal_force.png").stat().st_size > 10_000
    assert "Bars of the issue" in (tmp_path / "summary.md").read_text()
    before = (tmp_path / "rows.csv").read_text()
    assert main([*argv, "--resume"]) == 0  # nothing to run again: the same rows
    assert (tmp_path / "rows.csv").read_text() == before


def test_keep_logs_keeps_each_episodes_log_next_to_its_row(tmp_path):
    import numpy as np

    argv = ["--seeds", "1", "--duration", "0.4", "--mismatch-seeds", "1",
            "--mismatch-duration", "0.3", "--out", str(tmp_path), "--no-progress"]  # fmt: skip
    assert main([*argv, "--keep-logs"]) == 0
    rows = (tmp_path / "rows.csv").read_text().splitlines()
    assert "log_folder" not in rows[0]  # the rows' columns are the study's with or without it
    logs = tmp_path / "logs"
    assert sorted(path.name for path in logs.iterdir()) == [
        "mismatch_seed0_0.3s.json", "mismatch_seed0_0.3s.npz",
        "nominal_seed0_0.4s.json", "nominal_seed0_0.4s.npz",
    ]  # fmt: skip
    with np.load(logs / "mismatch_seed0_0.3s.npz") as log:
        assert {"t", "q", "weld_force", "reflex_ratio", "tracking_error"} <= set(log.files)
        assert len(log["t"]) >= 150  # the 0.3 s of 2 ms ticks, then the braking
    summary = json.loads((logs / "mismatch_seed0_0.3s.json").read_text())
    assert summary["reflex"] is None and "impacts" in summary
    other = tmp_path / "without"
    assert main([*argv[:-3], "--out", str(other), "--no-progress"]) == 0
    assert not (other / "logs").exists()  # off by default
    assert (other / "rows.csv").read_text().splitlines()[0] == rows[0]


def _row(seed: int, **values) -> dict:
    row = {"condition": "nominal", "seed": seed, "kept": "True", "reflex": "False",
           "consecutive_sets": 400, "internal_force_p99": 6.0, "internal_force_slope_minute": 0.1,
           "internal_force_slope_10s": 0.2, "apex_height_errors": "0.001 -0.002 0.004",
           "contact_duration_max": "", "contact_depth_max": "", "wall_time": 600.0,
           "sim_time": 300.0, "restitution_estimate_after_10": 0.79, "restitution_world": 0.8}  # fmt: skip
    return {**row, **values}


def test_the_bars_hold_on_every_seed():
    good = summarise_condition([_row(seed) for seed in range(20)])
    bars = {bar["what"]: bar for bar in good["bars"]}
    assert bars[">= 18 of 20 seeds kept, no reflex"]["met"]
    assert bars["internal force p99 <= 10 N on every seed"]["met"]
    assert bars["apex error median <= 5 mm"]["value"] == pytest.approx(0.002)
    assert bars["contact <= 3 ms on every impact"]["value"] is None  # not reported by the world
    one_bad = [_row(seed) for seed in range(19)] + [_row(19, internal_force_p99=10.5,
               internal_force_slope_minute=0.6, kept="False", reflex="True")]  # fmt: skip
    bars = {bar["what"]: bar for bar in summarise_condition(one_bad)["bars"]}
    assert not bars["internal force p99 <= 10 N on every seed"]["met"]
    assert not bars["per-minute p95 slope <= 0.5 N/min on every seed"]["met"]
    assert bars[">= 18 of 20 seeds kept, no reflex"]["value"] == 19
