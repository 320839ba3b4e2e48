"""The soak runner counts failures instead of stopping at the first one."""

from __future__ import annotations

from experiments.setter.studies.episode_job import EpisodeJob
from experiments.soak import count_failures, soak_job


def test_clean_throws_count_zero_failures():
    rows = [
        soak_job(EpisodeJob(seed=100_000 + k, duration=4.0, max_bounces=1, record_conditions=False))
        for k in range(2)
    ]
    counts = count_failures(rows)
    assert counts["throws"] == 2 and counts["crashes"] == 0
    assert counts["nan_ticks"] == 0 and counts["joint_limit_violation_ticks"] == 0
    assert counts["episodes_chain_error_over_1mm"] == 0
    assert counts["command_violations"] == 0 and counts["episodes_not_executable"] == 0
    assert counts["episodes_clearance_under_5mm"] == 0
    assert all(0.005 <= row["clearance_min"] < 1.0 for row in rows)
    assert counts["ticks"] > 0


def test_a_crash_is_a_row_not_an_exception():
    row = soak_job(EpisodeJob(seed=1, gravity=-1.0))  # invalid world: raises inside the episode
    assert "gravity" in row["crash"]
    assert set(row) >= {"nan_ticks", "ticks"}  # every column present
    assert count_failures([row])["crashes"] == 1


def test_a_close_pair_counts():
    rows = [soak_job(EpisodeJob(seed=100_000, duration=0.5, max_bounces=1))]
    rows[0]["clearance_min"] = 0.004
    assert count_failures(rows)["episodes_clearance_under_5mm"] == 1
