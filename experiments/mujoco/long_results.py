"""The long rally's results (issue 38): its summary, bars and files (:mod:`experiments.long_rally`).

The summary takes the endurance study's row of the episode
(:func:`~experiments.mujoco.endurance_job.endurance_row`) and adds the run of sets against the
sets a rally of that length holds: one per flight of ``2 sqrt(2 H / g)`` (0.70 s for the 0.6 m
apex at 9.81 m/s^2), ``sets_ratio = sets x flight / duration``. The bars are the issue's: kept
with no reflex, ``sets_ratio >= 0.9``, the internal force's p99 <= 10 N; and, reported beside
them, the per-minute p95 slope and the restitution estimate after 10 bounces.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from experiments.setter.rally_episode import RallyLog
from experiments.setter.record.storage import save_json, save_log_arrays, write_bytes_atomically
from experiments.setter.stats import bar, bar_line
from experiments.setter.studies.checkpoint import rows_to_csv

from .endurance_job import EnduranceJob
from .endurance_results import (
    ESTIMATE_ERROR,
    FORCE_P99,
    FORCE_SLOPE,
    markdown_report,
    plot_internal_force,
    summarise_endurance,
)

#: The share of the sets a rally of its length holds that the long rally must keep.
SETS_RATIO = 0.9
#: The row's columns the summary carries as they are.
ROW_KEYS = (
    "condition", "seed", "duration", "sim_time", "wall_time", "kept", "impacts",
    "reflex_ratio_max", "internal_force_p50", "internal_force_p99", "internal_force_max",
    "internal_force_slope_minute", "internal_force_slope_10s", "apex_error_median",
    "apex_error_p95", "apex_error_signed_median", "restitution_world", "restitution_estimate",
    "restitution_estimate_after_10", "pictures_dropped", "executable",
)  # fmt: skip


def flight_time(job: EnduranceJob) -> float:
    """The time (s) between two sets: the ball's flight up to the apex ``H`` and back."""
    return 2.0 * math.sqrt(2.0 * job.height / job.gravity)


def _finite(value: Any) -> float | None:
    return None if value is None or not math.isfinite(float(value)) else float(value)


def _plain(value: Any) -> Any:
    """A row's value for JSON: a float that is not finite as None."""
    return _finite(value) if isinstance(value, float) else value


def long_rally_summary(
    job: EnduranceJob, log: RallyLog, row: dict[str, Any], command: str, starts: int
) -> dict[str, Any]:
    """The summary (docs/outputs.md) of the finished episode ``log`` of ``job`` and its
    endurance row ``row`` (:func:`~experiments.mujoco.endurance_job.endurance_row`), made by
    ``command`` in ``starts`` processes (1: never resumed)."""
    flight = flight_time(job)
    sets = int(row["consecutive_sets"])
    ratio = sets * flight / job.duration
    estimate = _finite(row["restitution_estimate_after_10"])
    error = None if estimate is None else abs(estimate - float(row["restitution_world"]))
    summary: dict[str, Any] = {
        "command": command,
        "starts": starts,
        **{key: _plain(row[key]) for key in ROW_KEYS},
        "real_time_factor": row["sim_time"] / row["wall_time"] if row["wall_time"] > 0 else None,
        "ended": log.ended,
        "sets": sets,
        "flight_time": flight,
        "sets_ratio": ratio,
        "reflex": log.reflex,
        "restitution_error_after_10": error,
    }
    p99, slope = summary["internal_force_p99"], summary["internal_force_slope_minute"]
    bars = [
        ("kept the whole duration with no reflex", float(bool(row["kept"])), 1.0, False),
        (f"sets >= {SETS_RATIO} x duration / flight time", ratio, SETS_RATIO, False),
        ("internal force p99 <= 10 N", p99, FORCE_P99, True),
        ("per-minute p95 slope <= 0.5 N/min", slope, FORCE_SLOPE, True),
        ("restitution estimate within 0.02 after 10 bounces", error, ESTIMATE_ERROR, True),
    ]
    summary["bars"] = [bar(*entry) for entry in bars]
    return summary


def write_long_rally(
    out: Path, row: dict[str, Any], summary: dict[str, Any], log: RallyLog | None = None
) -> None:
    """``summary.json``, ``row.csv`` (``row``), ``summary.md`` and ``internal_force.png`` into
    ``out``, and ``log.npz`` (the episode's time series) if ``log`` is given."""
    save_json(out / "summary.json", summary)
    write_bytes_atomically(out / "row.csv", rows_to_csv([row]))
    lines = [f"# The long rally\n\n`{summary['command']}`\n", "Bars of the issue:\n"]
    lines.extend(bar_line(entry) for entry in summary["bars"])
    lines += ["", "The endurance study's tables of the episode:", ""]
    text = "\n".join(lines) + "\n" + markdown_report(summarise_endurance([row]), [row])
    write_bytes_atomically(out / "summary.md", text.encode())
    plot_internal_force([row], out / "internal_force.png")
    if log is not None:
        save_log_arrays(out / "log.npz", log)
