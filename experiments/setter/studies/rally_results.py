"""The rally study's results: per sensing level statistics, the table and the plots.

Per level: throws kept for the whole episode (``consecutive_sets >= min_sets``) and throws with
>= 3 consecutive sets in the apex band (+-10 cm height, 5 cm sideways: MotrixLab's bounce-ball
criterion), each with a 95% Wilson interval; consecutive sets (median, 5th percentile); the apex
height error |dz| and the x-y error over every impact of every throw (median, 95th percentile).
"""

from __future__ import annotations

import argparse
import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.setter.rally_episode import BAND_HEIGHT, BAND_XY
from experiments.setter.record.storage import write_bytes_atomically
from experiments.setter.stats import groups, quantiles, rate, table

from .rally_sweep import errors_of, physics_statistics

#: Consecutive sets in the band that make a successful juggle (MotrixLab's bounce-ball task).
BAND_SETS = 3


def summarise_rally(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per sensing level (in the rows' order)."""
    out: dict[str, dict[str, Any]] = {}
    for level, group in groups(rows, "level").items():
        sets = np.array([row["consecutive_sets"] for row in group], dtype=float)
        heights = [abs(v) for row in group for v in errors_of(row, "apex_height_errors")]
        sideways = [v for row in group for v in errors_of(row, "apex_xy_errors")]
        out[level] = {
            "noise": group[0]["noise"],
            "throws": len(group),
            "reachable": sum(1 for row in group if row["reachable"]),
            "kept": rate(sum(1 for row in group if row["kept"]), len(group)),
            "band3": rate(
                sum(1 for row in group if row["longest_in_band"] >= BAND_SETS), len(group)
            ),
            "min_sets": int(group[0]["duration"]),
            "consecutive_sets": quantiles(sets, ("median", "p05", "min")),
            "impacts_measured": len(heights),
            "apex_height_error": quantiles(heights),
            "apex_xy_error": quantiles(sideways),
            "executable": sum(1 for row in group if row["executable"]),
            "acceleration_ratio_max": max(float(row["acceleration_ratio_max"]) for row in group),
            "jerk_ratio_max": max(float(row["jerk_ratio_max"]) for row in group),
            **physics_statistics(group),  # None in a kinematic run
        }
    return out


def _cm(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{100 * value:.2f}"


def _number(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3g}"


def _pct(entry: dict[str, Any]) -> str:
    low, high = entry["ci95"]
    return f"{100 * entry['rate']:.0f}% [{100 * low:.0f}, {100 * high:.0f}]"


def markdown_table(summary: dict[str, dict[str, Any]], args: argparse.Namespace) -> str:
    """The summary as one markdown table, with what was run."""
    caption = (
        f"Random throws at g = {args.gravity:g} m/s^2, restitution {args.restitution:g}, apex "
        f"{args.height:g} m above each impact, Panda limits (`{args.limits}`), episodes capped at "
        f"{args.duration:g} s (ending when the ball falls below the table top). Camera: "
        f"{args.rate:g} Hz, {1e3 * args.latency:g} ms latency, Gaussian noise per axis; `exact`: "
        "the setter sees the true ball state. Kept: >= one set per simulated second for the "
        f"whole episode (>= {int(args.duration)} consecutive impacts); band: >= {BAND_SETS} "
        f"consecutive sets with the apex within +-{100 * BAND_HEIGHT:g} cm in height and "
        f"{100 * BAND_XY:g} cm sideways (95% Wilson intervals). Apex errors over every impact "
        "of every throw: apex predicted from the true post-impact velocity minus the target."
    )
    left, right = "---", "---:"
    header = [("sensing", left), ("throws", right), ("kept", left), ("band >= 3", left),
              ("sets median / p5 (min)", left), ("impacts", right),
              ("apex height error (cm) median / p95", left),
              ("apex x-y error (cm) median / p95", left), ("executable", right),
              ("accel. / jerk ratio max", left)]  # fmt: skip
    physics = any(e["torque_demand_ratio_max"] is not None for e in summary.values())
    if physics:
        header += [("torque / tau_max (demand)", right), ("weld force p95 (N) median / max", left),
                   ("weld torque p95 max (N.m)", right)]  # fmt: skip
    lines = []
    for level, e in summary.items():
        sets, height, sideways = e["consecutive_sets"], e["apex_height_error"], e["apex_xy_error"]
        lines.append([
            level, str(e["throws"]), _pct(e["kept"]), _pct(e["band3"]),
            f"{sets['median']:.0f} / {sets['p05']:.1f} ({sets['min']:.0f})",
            str(e["impacts_measured"]), f"{_cm(height['median'])} / {_cm(height['p95'])}",
            f"{_cm(sideways['median'])} / {_cm(sideways['p95'])}",
            f"{e['executable']} / {e['throws']}",
            f"{e['acceleration_ratio_max']:.3g} / {e['jerk_ratio_max']:.3g}",
        ])  # fmt: skip
        if physics:
            weld = e["weld_force_p95"]
            lines[-1] += [_number(e["torque_demand_ratio_max"]),
                          f"{_number(weld['median'])} / {_number(weld['max'])}",
                          _number(e["weld_torque_p95_max"])]  # fmt: skip
    return table(caption, header, lines)


def _save(figure: Any, path: Path) -> Path:
    buffer = io.BytesIO()
    figure.savefig(buffer, dpi=110, format="png")
    return write_bytes_atomically(path, buffer.getvalue())


def plot_rally(rows: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """``apex_error_cdf.png`` (height and x-y error CDFs per level) and ``sets_vs_noise.png``."""
    from matplotlib.figure import Figure

    levels = list(groups(rows, "level"))
    figure = Figure(figsize=(10, 4.5), layout="constrained")
    axes = figure.subplots(1, 2)
    for column, axis, label in (
        ("apex_height_errors", axes[0], "|apex height error| (m)"),
        ("apex_xy_errors", axes[1], "apex x-y error (m)"),
    ):
        for level in levels:
            values = np.sort([abs(v) for row in rows if str(row["level"]) == level
                              for v in errors_of(row, column)])  # fmt: skip
            if values.size:
                fraction = np.arange(1, values.size + 1) / values.size
                axis.step(np.maximum(values, 1e-5), fraction, where="post", label=level)
        band = BAND_HEIGHT if column == "apex_height_errors" else BAND_XY
        axis.axvline(band, color="k", linestyle=":", label="band")
        axis.set_xscale("log")
        axis.set_xlabel(label + " (below 1e-5 drawn at 1e-5)")
        axis.set_ylabel("fraction of impacts")
        axis.grid(alpha=0.3, which="both")
        axis.legend(fontsize=8)
    figure.suptitle("Apex error CDF per sensing level")
    paths = [_save(figure, out / "apex_error_cdf.png")]
    figure = Figure(figsize=(6, 4.5), layout="constrained")
    axis = figure.subplots()
    for index, level in enumerate(levels):
        sets = np.array([row["consecutive_sets"] for row in rows if str(row["level"]) == level])
        jitter = np.linspace(-0.15, 0.15, sets.size) if sets.size > 1 else np.zeros(1)
        axis.scatter(index + jitter, sets, s=12, alpha=0.6)
        axis.plot([index - 0.25, index + 0.25], [np.median(sets)] * 2, color="k")
        axis.plot([index - 0.2, index + 0.2], [np.percentile(sets, 5)] * 2, color="r",
                  linestyle="--")  # fmt: skip
    axis.set_xticks(range(len(levels)), levels)
    axis.set_xlabel("sensing (camera noise per axis)")
    axis.set_ylabel("consecutive sets per episode")
    axis.set_title("Sets vs noise (black: median, red dashed: 5th percentile)")
    axis.grid(alpha=0.3)
    paths.append(_save(figure, out / "sets_vs_noise.png"))
    return paths
