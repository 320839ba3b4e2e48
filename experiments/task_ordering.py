"""Task ordering (report V.A, Table I, Figs. 2-3): ``python -m experiments.task_ordering``.

Normal-first vs position-first, for each solver (``qp``: ours; ``nullspace``: wbc's generic damped
projections; ``nullspace-arm-split``: the report's own construction), on the ``singular``,
``report`` and ``edge`` throws. Per case: the x-y speed of the ball just after the first impact,
the paddle position error at that impact (impact point to paddle centre), the normal error,
consecutive bounces, closed-chain error; the ball's velocity over time. Writes ``table.md``,
``rows.csv``, ``summary.json`` and ``ball_velocity_<scenario>.png`` into ``--out``.

Every case uses ``attempt_unreachable=True``: the ``edge`` throw lies beyond the reach probe's
tolerance, and the point is to see which task each ordering gives up. The other two throws are
reachable, so the flag changes nothing for them.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from experiments.cli import OUT, OneLineParser, check_cluster, check_duration, check_outputs, count
from experiments.setter.act.setter import LIMIT_MODES, ORDERINGS, SETTER_SOLVERS, SetterSettings
from experiments.setter.record.storage import save_json, write_bytes_atomically
from experiments.setter.studies.episode_job import EpisodeJob, summary_row
from experiments.setter.studies.sweep import get_robot, open_executor, run_jobs

#: The report's Table I (near-singular throw, its damped arm-split null-space method).
REPORT_TABLE_I = {
    "normal-first": {"xy_speed_after": 0.4334e-2, "position_error": 0.5288e-1},
    "position-first": {"xy_speed_after": 0.4591, "position_error": 0.2531},
}
SCENARIOS = ("singular", "report", "edge")
SOLVERS = SETTER_SOLVERS
#: Keep every n-th tick of the velocity series for the figures.
PLOT_STRIDE = 5


@dataclass(frozen=True)
class Case:
    """One episode of the comparison."""

    scenario: str
    solver: str
    ordering: str
    duration: float = 10.0
    gravity: float = 1.0
    limits: str = "panda"


def run_case(case: Case) -> dict[str, Any]:
    """Run one case; its row plus the (thinned) ball velocity series."""
    from experiments.setter.episode import run_episode
    from experiments.setter.physics.ball import BallWorld
    from experiments.setter.physics.scenarios import make_throw

    job = EpisodeJob(
        case.scenario, 0, case.gravity, case.ordering, True, case.solver, case.duration,
        max_bounces=None, stop_below=None, attempt_unreachable=True, limits=case.limits,
    )  # fmt: skip
    settings = SetterSettings(
        ordering=case.ordering, solver=case.solver, attempt_unreachable=True, limits=case.limits
    )
    log = run_episode(
        get_robot(), make_throw(case.scenario, case.gravity), settings,
        BallWorld(gravity=case.gravity), case.duration,
    )  # fmt: skip
    row = summary_row(job, log)
    return {
        "row": row,
        "t": log.arrays["t"][::PLOT_STRIDE].tolist(),
        "ball_velocity": log.arrays["ball_velocity"][::PLOT_STRIDE].tolist(),
        "impacts": [float(impact["t"]) for impact in log.impacts],
    }


def _fmt(value: float) -> str:
    return "not caught" if value is None or not math.isfinite(value) else f"{value:.3g}"


def _yes(value: bool) -> str:
    return "yes" if value else "no"


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """Table I, ours beside the report's: one line per scenario and solver."""
    lines = [
        "| throw | solver | x-y speed after impact, normal-first (m/s) | position-first (m/s) "
        "| ratio PF/NF | position error, normal-first (m) | position-first (m) "
        "| bounces NF / PF | closed-chain error max NF / PF | executable NF / PF "
        "| accel. ratio NF / PF |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | --- | --- | --- | --- |",
    ]
    report = REPORT_TABLE_I
    lines.append(
        f"| singular | **report, Table I** | {report['normal-first']['xy_speed_after']:.4g} "
        f"| {report['position-first']['xy_speed_after']:.4g} "
        f"| {report['position-first']['xy_speed_after'] / report['normal-first']['xy_speed_after']:.0f} "
        f"| {report['normal-first']['position_error']:.4g} "
        f"| {report['position-first']['position_error']:.4g} | 'several' / 1 | n/a | n/a | n/a |"
    )
    by_key = {(r["scenario"], r["solver"], r["ordering"]): r for r in rows}
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        for solver in dict.fromkeys(r["solver"] for r in rows):
            nf = by_key.get((scenario, solver, "normal-first"))
            pf = by_key.get((scenario, solver, "position-first"))
            if nf is None or pf is None:
                continue
            ratio = pf["xy_speed_after"] / nf["xy_speed_after"]
            lines.append(
                f"| {scenario}{'' if nf['reachable'] else ' (beyond reach)'} | {solver} "
                f"| {_fmt(nf['xy_speed_after'])} | {_fmt(pf['xy_speed_after'])} "
                f"| {_fmt(ratio)} | {_fmt(nf['position_error'])} | {_fmt(pf['position_error'])} "
                f"| {nf['bounces']} / {pf['bounces']} "
                f"| {nf['closed_chain_error_max']:.1e} / {pf['closed_chain_error_max']:.1e} "
                f"| {_yes(nf['executable'])} / {_yes(pf['executable'])} "
                f"| {nf['acceleration_ratio_max']:.3g} / {pf['acceleration_ratio_max']:.3g} |"
            )
    return "\n".join(lines) + "\n"


def check_targets(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The issue's targets, each with the numbers behind it."""
    by_key = {(r["scenario"], r["solver"], r["ordering"]): r for r in rows}
    out: dict[str, Any] = {}
    qp = by_key.get(("singular", "qp", "normal-first"))
    if qp is not None:
        out["qp_normal_first_beats_table_I"] = {
            "xy_speed_after": qp["xy_speed_after"],
            "position_error": qp["position_error"],
            "met": bool(qp["xy_speed_after"] <= 4.3e-3 and qp["position_error"] <= 5.3e-2),
        }
    for solver in ("nullspace", "nullspace-arm-split"):
        nf = by_key.get(("singular", solver, "normal-first"))
        pf = by_key.get(("singular", solver, "position-first"))
        if nf is None or pf is None:
            continue
        ratio = pf["xy_speed_after"] / nf["xy_speed_after"]
        out[f"{solver}_position_first_10x_worse"] = {
            "normal_first": nf["xy_speed_after"],
            "position_first": pf["xy_speed_after"],
            "ratio": ratio,
            "met": bool(math.isfinite(ratio) and ratio >= 10.0),
        }
    return out


def rows_csv(rows: Sequence[dict[str, Any]]) -> bytes:
    from experiments.setter.studies.checkpoint import rows_to_csv

    return rows_to_csv(rows)


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.task_ordering",
        description="Task ordering (report V.A, Table I, Figs. 2-3): normal-first vs "
        "position-first for each solver on the singular, report and edge throws. Writes "
        "table.md, rows.csv, summary.json and ball_velocity_<scenario>.png into --out.",
    )
    parser.add_argument("--out", type=Path, default=OUT / "task_ordering", help="output folder")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s per case")
    parser.add_argument(
        "--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS, help="the throws"
    )
    parser.add_argument(
        "--solvers", nargs="+", default=list(SOLVERS), choices=SETTER_SOLVERS, help="the solvers"
    )
    parser.add_argument(
        "--workers", type=count, default=None, help="local processes (default: one per core)"
    )
    parser.add_argument("--dask", metavar="ADDRESS", help="run on this Dask scheduler instead")
    parser.add_argument(
        "--limits", choices=LIMIT_MODES, default="panda", help="the qp hierarchy's joint limits"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    parser = build_parser()
    args = parser.parse_args(argv)
    check_duration(parser, args.duration, SetterSettings.dt)
    check_outputs(parser, folders=[("--out", args.out)])
    check_cluster(parser, args.dask)
    from experiments.setter.record.plots import plot_velocity_grid

    cases = [
        Case(scenario, solver, ordering, args.duration, limits=args.limits)
        for scenario in args.scenarios
        for solver in args.solvers
        for ordering in ORDERINGS
    ]
    with open_executor(args.workers, args.dask) as executor:
        results = run_jobs(
            cases, executor, not args.no_progress, description="task ordering",
            function=run_case,
        )  # fmt: skip
    rows = [result["row"] for result in results]
    for case, row in zip(cases, rows, strict=True):
        row["solver"], row["ordering"] = case.solver, case.ordering
    table = markdown_table(rows)
    targets = check_targets(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    write_bytes_atomically(args.out / "table.md", table.encode())
    write_bytes_atomically(args.out / "rows.csv", rows_csv(rows))
    save_json(args.out / "summary.json", {"rows": rows, "targets": targets,
                                          "report_table_I": REPORT_TABLE_I})  # fmt: skip
    for scenario in args.scenarios:
        panels = [
            {
                "title": f"{scenario}: {case.solver}, {case.ordering}",
                "t": np.asarray(result["t"]),
                "ball_velocity": result["ball_velocity"],
                "impacts": result["impacts"],
            }
            for case, result in zip(cases, results, strict=True)
            if case.scenario == scenario
        ]
        plot_velocity_grid(
            panels, args.out / f"ball_velocity_{scenario}.png",
            title=f"Ball velocity, {scenario} throw (left: normal-first, right: position-first)",
        )  # fmt: skip
    print(table)
    print(json_targets(targets))
    return 0


def json_targets(targets: dict[str, Any]) -> str:
    import json

    return json.dumps(targets, indent=2)


if __name__ == "__main__":
    sys.exit(main())
