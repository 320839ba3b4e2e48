"""The internal force's statistics: per-window p95s and their slope against time."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.mujoco.squeeze import internal_force_summary, slope_per_minute, window_p95


def test_a_steady_ramp_has_its_slope_per_minute():
    t = np.arange(0.0, 180.0, 0.002)
    force = 2.0 + 0.7 * t  # 0.7 N/s: 42 N/min
    summary = internal_force_summary(t, force)
    assert len(summary["p95_per_minute"]) == 3 and len(summary["p95_per_10s"]) == 18
    assert summary["slope_minute"] == pytest.approx(42.0, rel=1e-3)
    assert summary["slope_10s"] == pytest.approx(42.0, rel=1e-3)
    assert summary["p50"] == pytest.approx(2.0 + 0.7 * 90.0, rel=1e-3)


def test_a_bounded_noisy_force_has_no_slope():
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 300.0, 0.002)
    force = np.abs(rng.normal(3.0, 1.0, t.size))
    summary = internal_force_summary(t, force)
    assert abs(summary["slope_minute"]) < 0.05
    assert summary["p99"] == pytest.approx(np.percentile(force, 99))


def test_under_two_full_windows_there_is_no_slope():
    t = np.arange(0.0, 90.0, 0.01)
    assert len(window_p95(t, np.ones_like(t), 60.0)) == 1
    assert slope_per_minute([1.0], 60.0) is None
    assert internal_force_summary(t, np.ones_like(t))["slope_minute"] is None


def test_non_finite_samples_are_left_out():
    t = np.arange(0.0, 20.0, 0.01)
    force = np.where(t < 10.0, 1.0, np.nan)
    assert window_p95(t, force, 10.0)[0] == 1.0
    assert np.isnan(window_p95(t, force, 10.0)[1])
