"""The endurance study's results (issue 29): per condition, the issue's bars measured, the
markdown report and the figure of the internal force over time (:mod:`experiments.endurance`).

A seed is *kept* when its episode ran its whole duration (the ball never fell below the table)
with no reflex. The internal force bars hold on every seed: per-episode p99 <= 10 N and the slope
of the per-minute p95 <= 0.5 N/min (a seed of under two minutes has no slope: the 10 s windows'
slope is shown beside it). Apex errors are over every set of every seed of the condition.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.setter.stats import bar, bar_line
from experiments.setter.studies.rally_sweep import errors_of

from .options import CARTESIAN_THRESHOLDS

#: The bars: internal force p99 (N), per-minute p95 slope (N/min), apex median / p95 (m),
#: contact duration (s) and depth (m), restitution estimate error after 10 bounces.
FORCE_P99, FORCE_SLOPE = 10.0, 0.5
APEX_MEDIAN, APEX_P95 = 0.005, 0.02
CONTACT_DURATION, CONTACT_DEPTH = 0.003, 0.003
ESTIMATE_ERROR = 0.02
#: Seeds kept of 20: nominal, mismatch.
KEPT_OF_20 = {"nominal": 18, "mismatch": 16}


def _values(rows: Sequence[dict[str, Any]], column: str) -> list[float]:
    values = [row.get(column) for row in rows]
    return [float(v) for v in values if v not in (None, "") and math.isfinite(float(v))]


def _max(values: list[float]) -> float | None:
    return max(values) if values else None


def summarise_condition(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One condition's statistics and bars (module docstring)."""
    n = len(rows)
    kept = sum(1 for row in rows if str(row["kept"]) == "True")
    reflexes = sum(1 for row in rows if str(row["reflex"]) == "True")
    heights = np.array([abs(v) for row in rows for v in errors_of(row, "apex_height_errors")])
    condition = str(rows[0]["condition"]) if rows else ""
    p99, slope = _values(rows, "internal_force_p99"), _values(rows, "internal_force_slope_minute")
    estimate = [
        abs(float(r["restitution_estimate_after_10"]) - float(r["restitution_world"]))
        for r in rows
        if math.isfinite(float(r["restitution_estimate_after_10"]))
    ]
    stats: dict[str, Any] = {
        "seeds": n,
        "kept": kept,
        "reflexes": reflexes,
        "sets_median": float(np.median(_values(rows, "consecutive_sets"))) if n else None,
        "internal_force_p99_max": _max(p99),
        "internal_force_slope_minute_max": _max(slope),
        "internal_force_slope_10s_max": _max(_values(rows, "internal_force_slope_10s")),
        "apex_error_median": float(np.median(heights)) if heights.size else None,
        "apex_error_p95": float(np.percentile(heights, 95)) if heights.size else None,
        "contact_duration_max": _max(_values(rows, "contact_duration_max")),
        "contact_depth_max": _max(_values(rows, "contact_depth_max")),
        "restitution_error_after_10_max": _max(estimate),
        "wall_time": sum(_values(rows, "wall_time")),
        "sim_time": sum(_values(rows, "sim_time")),
    }
    need = math.ceil(KEPT_OF_20.get(condition, 20) / 20 * n)
    bars = [
        (f">= {need} of {n} seeds kept, no reflex", kept, need, False),
        ("internal force p99 <= 10 N on every seed", stats["internal_force_p99_max"], FORCE_P99,
         True),
        ("per-minute p95 slope <= 0.5 N/min on every seed",
         stats["internal_force_slope_minute_max"], FORCE_SLOPE, True),
        ("apex error median <= 5 mm", stats["apex_error_median"], APEX_MEDIAN, True),
        ("apex error p95 <= 2 cm", stats["apex_error_p95"], APEX_P95, True),
        ("contact <= 3 ms on every impact", stats["contact_duration_max"], CONTACT_DURATION, True),
        ("contact depth <= 3 mm on every impact", stats["contact_depth_max"], CONTACT_DEPTH, True),
    ]  # fmt: skip
    if condition == "mismatch":
        bars.append(("restitution estimate within 0.02 after 10 bounces (every seed)",
                     stats["restitution_error_after_10_max"], ESTIMATE_ERROR, True))  # fmt: skip
    stats["bars"] = [bar(*entry) for entry in bars]
    return stats


def summarise_endurance(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per condition (in the rows' order): :func:`summarise_condition`."""
    names = list(dict.fromkeys(str(row["condition"]) for row in rows))
    return {
        name: summarise_condition([r for r in rows if r["condition"] == name]) for name in names
    }


def _n(value: Any, scale: float = 1.0, digits: str = ".3g") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return format(scale * value, digits)


def markdown_report(summary: dict[str, Any], rows: Sequence[dict[str, Any]]) -> str:
    """The per-condition table, the per-seed table and the bars."""
    lines = [
        "| condition | seeds | kept | reflexes | sets median | force p99 max (N) | slope/min max "
        "(N/min) | slope/10 s max (N/min) | apex median / p95 (mm) | contact max (ms, mm) "
        "| e error after 10 max | wall / sim time |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | --- | ---: | ---: |",
    ]
    for name, s in summary.items():
        lines.append(
            f"| {name} | {s['seeds']} | {s['kept']} | {s['reflexes']} | {_n(s['sets_median'])} "
            f"| {_n(s['internal_force_p99_max'])} | {_n(s['internal_force_slope_minute_max'])} "
            f"| {_n(s['internal_force_slope_10s_max'])} | {_n(s['apex_error_median'], 1e3)} / "
            f"{_n(s['apex_error_p95'], 1e3)} | {_n(s['contact_duration_max'], 1e3)}, "
            f"{_n(s['contact_depth_max'], 1e3)} | {_n(s['restitution_error_after_10_max'])} "
            f"| {_n(s['wall_time'] / max(s['sim_time'], 1e-9))} |"
        )
    lines += [
        "",
        "| condition | seed | s | sets | reflex | force p50 / p99 (N) | slope/min | apex median "
        "/ p95 (mm) | e world / estimate after 10 |",
        "| --- | ---: | ---: | ---: | --- | --- | ---: | --- | --- |",
    ]
    for row in rows:
        reflex = "none"
        if str(row["reflex"]) == "True":
            reflex = (f"{row['reflex_arm']} {row['reflex_component']} {float(row['reflex_value']):.3g}"
                      f" at {float(row['reflex_time']):.4g} s")  # fmt: skip
        lines.append(
            f"| {row['condition']} | {row['seed']} | {float(row['sim_time']):.4g} "
            f"| {row['consecutive_sets']} | {reflex} | {_n(float(row['internal_force_p50']))} / "
            f"{_n(float(row['internal_force_p99']))} | "
            f"{_n(_float(row['internal_force_slope_minute']))} | "
            f"{_n(float(row['apex_error_median']), 1e3)} / {_n(float(row['apex_error_p95']), 1e3)}"
            f" | {_n(float(row['restitution_world']))} / "
            f"{_n(float(row['restitution_estimate_after_10']), digits='.4f')} |"
        )
    lines += ["", "Bars of the issue:", ""]
    for name, s in summary.items():
        lines.extend(bar_line(entry, f"{name}: ") for entry in s["bars"])
    return "\n".join(lines) + "\n"


def _float(value: Any) -> float | None:
    return None if value in (None, "") else float(value)


def plot_internal_force(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Each seed's internal force (p95 of each 10 s window) over time, per condition, against
    the p99 bar and the Cartesian force threshold of the reflex; saved at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(str(row["condition"]) for row in rows))
    figure, axes = plt.subplots(1, max(len(names), 1), figsize=(6 * max(len(names), 1), 4),
                                squeeze=False, sharey=True)  # fmt: skip
    for axis, name in zip(axes[0], names, strict=False):
        for row in (r for r in rows if r["condition"] == name):
            values = errors_of(row, "internal_force_p95_per_10s")
            axis.plot(10.0 * (np.arange(len(values)) + 0.5), values, lw=0.8, alpha=0.7)
        axis.axhline(CARTESIAN_THRESHOLDS[0], color="red", ls="--",
                     label="reflex: hand force threshold (20 N)")  # fmt: skip
        axis.axhline(FORCE_P99, color="black", ls=":", label="bar: p99 <= 10 N")
        axis.set(title=name, xlabel="time (s)")
        axis.legend(loc="center right", fontsize=8)
    axes[0][0].set_ylabel("weld (internal) force, p95 per 10 s (N)")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
