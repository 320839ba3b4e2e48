"""The weld's internal force over an episode: its level and whether it grows.

The paddle is welded to the left hand (:mod:`experiments.mujoco.scene`); the weld's force is what
the two arms push on each other with through the paddle. Its growth is measured on windows of
the episode: the 95th percentile of the force's norm in each full window, and the least-squares
slope of those percentiles against the windows' centres (N per minute).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

#: The windows of the statistics (s): per minute (the issue's), and per 10 s for short episodes.
WINDOWS = {"minute": 60.0, "10s": 10.0}


def window_p95(t: NDArray[np.float64], force: NDArray[np.float64], window: float) -> list[float]:
    """The 95th percentile of ``force`` (N, (n,)) in each full ``window`` (s) of the ticks
    starting at ``t`` (s, (n,), evenly spaced: the last tick lasts as long as the others);
    non-finite samples left out (NaN for a window without any)."""
    if t.size == 0:
        return []
    tick = float(t[1] - t[0]) if t.size > 1 else 0.0
    count = int(np.floor((t[-1] - t[0] + tick + 1e-9) / window))
    values = []
    for k in range(count):
        inside = (t >= t[0] + k * window) & (t < t[0] + (k + 1) * window) & np.isfinite(force)
        values.append(float(np.percentile(force[inside], 95)) if inside.any() else float("nan"))
    return values


def slope_per_minute(values: list[float], window: float) -> float | None:
    """The least-squares slope (N/min) of per-window values against the windows' centres;
    None with fewer than two finite windows."""
    y = np.asarray(values, dtype=float)
    x = (np.arange(y.size) + 0.5) * window / 60.0
    good = np.isfinite(y)
    if good.sum() < 2:
        return None
    return float(np.polyfit(x[good], y[good], 1)[0])


def internal_force_summary(t: NDArray[np.float64], force: NDArray[np.float64]) -> dict[str, Any]:
    """``p50``, ``p99`` and ``max`` (N) of the force's norm per tick, and per window of
    :data:`WINDOWS` the p95s (``p95_per_<window>``) and their slope (``slope_<window>``, N/min)."""
    finite = force[np.isfinite(force)]
    summary: dict[str, Any] = {
        "p50": float(np.percentile(finite, 50)) if finite.size else None,
        "p99": float(np.percentile(finite, 99)) if finite.size else None,
        "max": float(np.max(finite)) if finite.size else None,
    }
    for name, window in WINDOWS.items():
        values = window_p95(t, force, window)
        summary[f"p95_per_{name}"] = values
        summary[f"slope_{name}"] = slope_per_minute(values, window)
    return summary
