"""The sweep's results: the Wilson interval and the CSV round trip of real rows."""

from __future__ import annotations

import math

import pytest

from experiments.setter.sweep import EpisodeJob, run_job
from experiments.setter.sweep_results import comparable, read_rows, rows_to_csv, wilson_interval


def test_wilson_interval():
    low, high = wilson_interval(95, 100)
    assert low < 0.95 < high
    assert low == pytest.approx(0.8883, abs=1e-3) and high == pytest.approx(0.9785, abs=1e-3)
    assert wilson_interval(0, 10)[0] == 0.0
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_csv_round_trip(tmp_path):
    # g = 9.81: the first impact comes within ~1 s, so each episode is short
    jobs = [
        EpisodeJob("random", 0, 9.81, "normal-first", True, "qp", 2.0, max_bounces=2),
        EpisodeJob("random", 0, 9.81, "normal-first", False, "qp", 2.0, max_bounces=1),
    ]
    rows = [run_job(job) for job in jobs]
    path = tmp_path / "rows.csv"
    path.write_bytes(rows_to_csv(rows))
    back = read_rows(path)
    assert comparable(back)[0]["config"] == rows[0]["config"]
    assert back[0]["reachable"] is rows[0]["reachable"]
