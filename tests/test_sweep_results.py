"""The sweep's results: the Wilson interval and the CSV round trip of real rows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.setter.stats import wilson_interval
from experiments.setter.studies.checkpoint import read_rows, rows_to_csv
from experiments.setter.studies.episode_job import EpisodeJob
from experiments.setter.studies.sweep import comparable, run_job
from experiments.setter.studies.sweep_results import CDF_FLOOR, cdf_figure, plot_cdfs
from tests.test_plots import legend_overlaps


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


def _rows() -> list[dict]:
    """Two configurations: one exact (zeros, below the plot's floor), one with spread errors."""
    rows = []
    for seed in range(10):
        for config, value in (("exact/qp", 0.0), ("spread/nullspace", 10.0 ** (-seed / 3))):
            rows.append({"config": config, "seed": seed, "reachable": True, "caught": True,
                         "xy_speed_after": value, "position_error": value})  # fmt: skip
    return rows


def test_cdf_says_where_it_clamps_and_its_legend_covers_no_curve(tmp_path):
    figure = cdf_figure(_rows(), "xy_speed_after", "x-y speed (m/s)", 1.0)
    axis = figure.axes[0]
    assert f"values below {CDF_FLOOR:g} (e.g. exact zeros) shown at {CDF_FLOOR:g}" in (
        axis.get_xlabel()
    )
    labels = [text.get_text() for text in figure.legends[0].get_texts()]
    assert f"exact/qp (10 of 10 below {CDF_FLOOR:g})" in labels
    assert "spread/nullspace" in labels  # nothing clamped: no note
    assert min(np.min(line.get_xdata()) for line in axis.lines) == CDF_FLOOR
    assert legend_overlaps(figure) == []
    paths = plot_cdfs(_rows(), tmp_path, 1.0)
    assert [path.name for path in paths] == ["cdf_xy_speed_after.png", "cdf_position_error.png"]
    assert all(path.stat().st_size > 10_000 for path in paths)
