"""The kinematic-against-MuJoCo study's results: statistics per world and sensing level, the
issue's bars measured, and the markdown report (:mod:`experiments.mujoco_study`).

Per world and level: throws kept (>= ``min_sets`` consecutive sets and no collision reflex; 95%
Wilson interval), the reflexes, the consecutive sets (median, min), the apex height error |dz| over every impact of every throw
(median, p95), the throws whose commands pass the Panda checker, and for MuJoCo the largest
|joint torque| / tau_max over every physics step (before the tau_max clamp: > 1 means a joint
asked for more than it has), the servo's largest tracking error, the weld's force (per-episode
p95: median and max over the episodes; the largest) and the real-time factor (simulated over
wall time, summed over the episodes, all run in one process).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from experiments.setter.stats import bar, bar_line, wilson_interval
from experiments.setter.studies.rally_sweep import errors_of, finite_column, physics_statistics


def _finite(rows: Sequence[dict[str, Any]], column: str) -> list[float]:
    return finite_column(rows, column)


def _top(values: list[float], fn: Any = np.max) -> float | None:
    return float(fn(values)) if values else None


def summarise_group(rows: Sequence[dict[str, Any]], min_sets: int) -> dict[str, Any]:
    """One world and sensing level's statistics (see the module's docstring)."""
    sets = np.array([row["consecutive_sets"] for row in rows], dtype=float)
    heights = np.array([abs(v) for row in rows for v in errors_of(row, "apex_height_errors")])
    reflexes = np.array([str(row.get("reflex")) == "True" for row in rows], dtype=bool)
    kept = int(np.sum((sets >= min_sets) & ~reflexes))
    return {
        "throws": len(rows),
        "kept": {
            "count": kept,
            "rate": kept / len(rows),
            "ci95": list(wilson_interval(kept, len(rows))),
        },
        "reflexes": int(np.sum(reflexes)),
        "consecutive_sets": {"median": float(np.median(sets)), "min": float(np.min(sets))},
        "impacts_measured": int(heights.size),
        "apex_height_error": {
            "median": float(np.median(heights)) if heights.size else None,
            "p95": float(np.percentile(heights, 95)) if heights.size else None,
        },
        "executable": sum(1 for row in rows if row["executable"]),
        **physics_statistics(rows),
        "real_time_factor": sum(_finite(rows, "sim_time")) / sum(_finite(rows, "wall_time")),
    }


def _paired_ratios(rows: Sequence[dict[str, Any]]) -> list[float]:
    """Per seed and level: the MuJoCo episode's real-time factor over the kinematic one's."""
    speed = {(r["sim"], r["level"], int(r["seed"])): float(r["sim_time"]) / float(r["wall_time"])
             for r in rows}  # fmt: skip
    return [
        value / speed[("kinematic", level, seed)]
        for (sim, level, seed), value in speed.items()
        if sim == "mujoco" and ("kinematic", level, seed) in speed
    ]


def _report_entry(summary: dict[str, Any]) -> dict[str, Any]:
    keys = (
        "caught",
        "bounces",
        "xy_speed_after_first_impact",
        "executable",
        "real_time_factor",
        "torque_demand_ratio_max",
    )
    entry = {key: summary.get(key) for key in keys}
    entry["weld_force_p95"] = (summary.get("weld_force") or {}).get("p95")
    return entry


def summarise_study(
    rows: Sequence[dict[str, Any]], reports: dict[str, dict[str, Any]], min_sets: int
) -> dict[str, Any]:
    """``groups`` (``"<sim>/<level>"``), ``report`` (the report throw per world), the
    ``bars`` of the issue measured, and the MuJoCo-to-kinematic real-time-factor ratio, over
    the ``seeds`` finished in every world and level (an interrupted study's last seed may not
    be)."""
    names = list(dict.fromkeys(f"{row['sim']}/{row['level']}" for row in rows))
    finished = [{int(r["seed"]) for r in rows if f"{r['sim']}/{r['level']}" == n} for n in names]
    seeds = set.intersection(*finished) if finished else set()
    rows = [row for row in rows if int(row["seed"]) in seeds]
    groups = {
        name: summarise_group([r for r in rows if f"{r['sim']}/{r['level']}" == name], min_sets)
        for name in names
    }
    speed = {
        sim: sum(_finite([r for r in rows if r["sim"] == sim], "sim_time"))
        / max(sum(_finite([r for r in rows if r["sim"] == sim], "wall_time")), 1e-12)
        for sim in ("kinematic", "mujoco")
    }
    ratio = speed["mujoco"] / speed["kinematic"] if speed["kinematic"] > 0 else None
    paired = _paired_ratios(rows)
    report = {sim: _report_entry(summary) for sim, summary in reports.items()}
    exact, camera = groups.get("mujoco/exact", {}), groups.get("mujoco/3mm", {})
    mujoco = [g for name, g in groups.items() if name.startswith("mujoco/")]
    demand = [g["torque_demand_ratio_max"] for g in mujoco if g["torque_demand_ratio_max"]]
    height = exact.get("apex_height_error", {})
    bars = [
        bar(
            f"exact: >= 90% keep >= {min_sets} sets", exact.get("kept", {}).get("rate"), 0.9, False
        ),
        bar("exact: apex height error median <= 2 cm", height.get("median"), 0.02, True),
        bar("exact: apex height error p95 <= 5 cm", height.get("p95"), 0.05, True),
        bar(
            "every joint torque within tau_max on every physics step (max demand / tau_max)",
            max(demand) if demand else None,
            1.0,
            True,
        ),
        bar(
            "commands Panda-executable (fraction of MuJoCo episodes)",
            sum(g["executable"] for g in mujoco) / max(sum(g["throws"] for g in mujoco), 1),
            1.0,
            False,
        ),
        bar(
            f"3 mm camera: >= 80% keep >= {min_sets} sets",
            camera.get("kept", {}).get("rate"),
            0.8,
            False,
        ),
        bar(
            "report throw at g = 1: >= 3 impacts", report.get("mujoco", {}).get("bounces"), 3, False
        ),
        bar("MuJoCo real-time factor >= 0.8x the kinematic one", ratio, 0.8, False),
    ]
    return {
        "seeds": sorted(seeds),
        "groups": groups,
        "report": report,
        "real_time_factor": {
            **speed,
            "ratio": ratio,
            "paired": {
                "median": _top(paired, np.median),
                "min": _top(paired, np.min),
                "max": _top(paired, np.max),
            },
        },
        "bars": bars,
    }


def _n(value: Any, scale: float = 1.0, digits: str = ".3g") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return format(scale * value, digits)


def markdown_report(summary: dict[str, Any], args: argparse.Namespace) -> str:
    """The study's tables and bars."""
    lines = [
        f"Random throws ({len(summary['seeds'])} seeds, each in every world and level) at "
        f"g = {args.gravity:g} m/s^2, restitution {args.restitution:g}, apex {args.height:g} m "
        f"above each impact, Panda limits, episodes of at most {args.duration:g} s, in the "
        "kinematic world and in MuJoCo (Panda joint-impedance servo, tau_max, welded paddle, "
        f"MuJoCo's bounce; 1 ms physics, 2 ms control). Camera: {args.noise:g} mm per axis, "
        f"{args.rate:g} Hz, {1e3 * args.latency:g} ms latency. Kept: >= {args.min_sets} "
        "consecutive sets (95% Wilson interval). Apex errors over every impact of every throw. "
        "Torque: the largest |joint torque| / tau_max on any physics step, before the clamp. "
        "RTF: simulated / wall time, every episode in one process.",
        "",
        "| world / sensing | throws | kept | sets median (min) | impacts | apex height error "
        "(cm) median / p95 | executable | torque / tau_max | tracking error max (mrad) "
        "| weld force p95 (N) median / max | weld force max (N) | RTF |",
        "| --- | ---: | --- | --- | ---: | --- | ---: | ---: | ---: | --- | ---: | ---: |",
    ]
    for name, g in summary["groups"].items():
        low, high = g["kept"]["ci95"]
        h = g["apex_height_error"]
        lines.append(
            f"| {name} | {g['throws']} | {100 * g['kept']['rate']:.0f}% [{100 * low:.0f}, "
            f"{100 * high:.0f}] | {g['consecutive_sets']['median']:.0f} "
            f"({g['consecutive_sets']['min']:.0f}) | {g['impacts_measured']} "
            f"| {_n(h['median'], 100, '.2f')} / {_n(h['p95'], 100, '.2f')} "
            f"| {g['executable']} / {g['throws']} | {_n(g['torque_demand_ratio_max'])} "
            f"| {_n(g['tracking_error_max'], 1e3)} | {_n(g['weld_force_p95']['median'])} / "
            f"{_n(g['weld_force_p95']['max'])} | {_n(g['weld_force_max'])} "
            f"| {g['real_time_factor']:.2f} |"
        )
    lines += [
        "",
        "The report throw (`set_ball --scenario report`, g = 1, restitution 1):",
        "",
        "| world | caught | impacts | x-y speed after the 1st impact (m/s) | executable "
        "| torque / tau_max | weld force p95 (N) | RTF |",
        "| --- | --- | ---: | ---: | --- | ---: | ---: | ---: |",
    ]
    for sim, r in summary["report"].items():
        lines.append(
            f"| {sim} | {r['caught']} | {r['bounces']} | {_n(r['xy_speed_after_first_impact'])} "
            f"| {r['executable']} | {_n(r['torque_demand_ratio_max'])} "
            f"| {_n(r['weld_force_p95'])} | {_n(r['real_time_factor'])} |"
        )
    rtf = summary["real_time_factor"]
    lines += [
        "",
        f"Real-time factor over the rally episodes: kinematic {_n(rtf['kinematic'])}, "
        f"MuJoCo {_n(rtf['mujoco'])} (ratio {_n(rtf['ratio'])}; per seed and level, MuJoCo's "
        f"over the kinematic episode's run just before it: median {_n(rtf['paired']['median'])}, "
        f"{_n(rtf['paired']['min'])} to {_n(rtf['paired']['max'])}).",
        "",
        "Bars of the issue (MuJoCo):",
        "",
    ]
    lines.extend(bar_line(entry) for entry in summary["bars"])
    return "\n".join(lines) + "\n"
