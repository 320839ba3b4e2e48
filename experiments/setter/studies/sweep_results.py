"""The Monte Carlo sweep's results: statistics, the summary table, CSV rows and CDF plots.

A sweep's rows (one flat dict per episode, see :mod:`experiments.setter.studies.sweep`) are written with
:func:`~experiments.setter.studies.checkpoint.rows_to_csv` and read back with
:func:`~experiments.setter.studies.checkpoint.read_rows`. :func:`summarise`
reduces them per configuration (success rate over reachable throws with a 95% Wilson interval,
median and 95th percentile of each error in :data:`ERROR_COLUMNS`), :func:`markdown_table`
renders that summary and :func:`plot_cdfs` draws the error CDFs. :func:`complete_seeds` keeps an
interrupted sweep paired.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from experiments.setter.record.storage import write_bytes_atomically
from experiments.setter.stats import groups, quantiles, table, wilson_interval

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Success: the ball leaves the first impact with an x-y speed below this (m/s).
SUCCESS_XY_SPEED = 0.05
#: Error columns summarised (median, 95th percentile) over reachable throws.
ERROR_COLUMNS = (
    "xy_speed_after", "position_error", "normal_error", "closed_chain_error_max",
    "joint_limit_violation_max", "condition_mean",
)  # fmt: skip


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per configuration: counts, success rate and its interval, error quantiles."""
    out: dict[str, dict[str, Any]] = {}
    for config, group in groups(rows, "config").items():
        reachable = [row for row in group if row["reachable"]]
        caught = [row for row in reachable if row["caught"]]
        successes = sum(1 for row in caught if row["xy_speed_after"] < SUCCESS_XY_SPEED)
        low, high = wilson_interval(successes, len(reachable))
        entry: dict[str, Any] = {
            "throws": len(group),
            "reachable": len(reachable),
            "caught": len(caught),
            "successes": successes,
            "success_rate": successes / len(reachable) if reachable else math.nan,
            "success_ci95": [low, high],
            "max_bounces": max(int(row["max_bounces"] or 0) for row in group),
        }
        for column in ERROR_COLUMNS:
            values = np.array([row[column] for row in caught], dtype=float)
            entry[column] = quantiles(values[np.isfinite(values)])
        bounces = np.array([row["bounces"] for row in reachable], dtype=float)
        entry["bounces"] = {
            **quantiles(bounces, ("median", "p05")),
            "at_cap": int(np.sum(bounces >= entry["max_bounces"])),
        }
        entry["executable"] = sum(1 for row in group if row.get("executable"))
        ratios = [row.get("acceleration_ratio_max") for row in group]
        entry["acceleration_ratio_max"] = max(
            (r for r in ratios if r is not None), default=math.nan
        )
        speed = np.array([row["ticks_per_second"] for row in group], dtype=float)
        entry["ticks_per_second_median"] = float(np.median(speed))
        out[config] = entry
    return out


def markdown_table(summary: dict[str, dict[str, Any]], gravity: float) -> str:
    """The summary as one markdown table."""
    caption = (
        f"Random throws at g = {gravity:g} m/s^2. Success: x-y speed after the first impact "
        f"< {SUCCESS_XY_SPEED} m/s, over reachable throws (95% Wilson interval). Errors: median "
        "/ 95th percentile over reachable, caught throws. Bounces: consecutive paddle bounces "
        "(median / 5th percentile), counted only where max bounces > 1. Executable: episodes "
        "whose whole command stream a Panda accepts (`check_commands`, published limits); "
        "accel. ratio: the largest |commanded acceleration| / limit over all episodes."
    )
    left, right = "---", "---:"
    header = [("configuration", left), ("throws", right), ("reachable", right),
              ("caught", right), ("success", right), ("95% CI", left),
              ("x-y speed (m/s)", left), ("position error (m)", left),
              ("closed-chain error", left), ("joint-limit violation (rad)", left),
              ("cond. mean", left), ("bounces (max)", left), ("executable", right),
              ("accel. ratio", right), ("ticks/s", right)]  # fmt: skip
    lines = []
    for config, e in summary.items():
        low, high = e["success_ci95"]
        bounces = (
            f"{e['bounces']['median']:.0f} / {e['bounces']['p05']:.0f} ({e['max_bounces']})"
            if e["max_bounces"] > 1
            else "n/a"
        )
        errors = [
            f"{_g(e[c]['median'])} / {_g(e[c]['p95'])}"
            for c in ("xy_speed_after", "position_error", "closed_chain_error_max",
                      "joint_limit_violation_max")
        ]  # fmt: skip
        lines.append([
            config, str(e["throws"]), str(e["reachable"]), str(e["caught"]),
            f"{100 * e['success_rate']:.1f}%", f"[{100 * low:.1f}, {100 * high:.1f}]%", *errors,
            f"{e['condition_mean']['median']:.1f}", bounces, f"{e['executable']} / {e['throws']}",
            _ratio(e["acceleration_ratio_max"]), f"{e['ticks_per_second_median']:.0f}",
        ])  # fmt: skip
    return table(caption, header, lines)


def _ratio(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.3g}"


def _g(value: float) -> str:
    """``value`` in the table's scientific notation, ``n/a`` when not finite."""
    return "n/a" if not math.isfinite(value) else f"{value:.2e}"


#: CDF plots draw values below this (e.g. exact zeros, on a log axis) at this value.
CDF_FLOOR = 1e-12
#: The CDF plots' columns and axis labels.
CDF_COLUMNS = (
    ("xy_speed_after", "x-y speed after the first impact (m/s)"),
    ("position_error", "paddle position error at the first impact (m)"),
)


def cdf_figure(rows: Sequence[dict[str, Any]], column: str, label: str, gravity: float) -> Figure:
    """CDF of ``column`` over the reachable, caught throws, one curve per configuration.

    Values below :data:`CDF_FLOOR` are drawn at it, and the figure says so (with how many per
    configuration). Curves that coincide stay visible: each is drawn thinner than the one before
    and in its own dash pattern. The legend sits below the axes.
    """
    from matplotlib.figure import Figure

    figure = Figure(figsize=(8, 6), layout="constrained")
    axis = figure.subplots()
    configs = list(dict.fromkeys(row["config"] for row in rows))
    styles = ("-", "--", "-.", ":")
    for index, config in enumerate(configs):
        values = np.sort(
            [
                row[column]
                for row in rows
                if row["config"] == config and row["reachable"] and row["caught"]
            ]
        )
        values = values[np.isfinite(values)]
        if not values.size:
            continue
        clamped = int(np.sum(values < CDF_FLOOR))
        note = f" ({clamped} of {values.size} below {CDF_FLOOR:g})" if clamped else ""
        width = 1.0 + 2.0 * (len(configs) - 1 - index) / max(1, len(configs) - 1)
        axis.step(np.maximum(values, CDF_FLOOR), np.arange(1, values.size + 1) / values.size,
                  where="post", label=config + note, linestyle=styles[index % len(styles)],
                  linewidth=width)  # fmt: skip
    if column == "xy_speed_after":
        axis.axvline(SUCCESS_XY_SPEED, color="k", linestyle=":", label="success threshold")
    axis.set_xscale("log")
    axis.set_xlabel(
        f"{label}\nvalues below {CDF_FLOOR:g} (e.g. exact zeros) shown at {CDF_FLOOR:g}"
    )
    axis.set_ylabel("fraction of caught reachable throws")
    axis.set_title(f"CDF, g = {gravity:g}")
    axis.grid(alpha=0.3, which="both")
    figure.legend(loc="outside lower center", ncols=2, fontsize=7, frameon=False)
    return figure


def plot_cdfs(rows: Sequence[dict[str, Any]], out: Path, gravity: float) -> list[Path]:
    """:func:`cdf_figure` of each of :data:`CDF_COLUMNS`, written to ``out/cdf_<column>.png``."""
    paths = []
    for column, label in CDF_COLUMNS:
        figure = cdf_figure(rows, column, label, gravity)
        buffer = io.BytesIO()
        figure.savefig(buffer, dpi=110, format="png")
        paths.append(write_bytes_atomically(out / f"cdf_{column}.png", buffer.getvalue()))
    return paths


def complete_seeds(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Only the throws that every configuration finished (an interrupted sweep stays paired)."""
    configs = set(row["config"] for row in rows)
    per_seed: dict[int, set[str]] = {}
    for row in rows:
        per_seed.setdefault(int(row["seed"]), set()).add(row["config"])
    return [row for row in rows if per_seed[int(row["seed"])] == configs]
