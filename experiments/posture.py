"""The posture task (report V.B, Table II, Figs. 4-7): ``python -m experiments.posture``.

With and without the fourth (posture) level, on the report throw, for each solver: mean and
standard deviation of the condition number of the stacked ``[J_p; J_s; J_t]`` over the episode,
the condition number of each level and of the stack over time (``condition_<solver>.png``), and
a still of the final pose from three views (``pose_<solver>_posture-<on|off>.png``; the report's
Figs. 6-7); ``--html`` also writes an offline meshcat replay of each episode (~30 MB each).
Writes ``table.md``, ``summary.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from experiments.cli import OUT, OneLineParser, check_duration, check_outputs, count
from experiments.setter.act.setter import LIMIT_MODES, SETTER_SOLVERS, SetterSettings
from experiments.setter.record.storage import save_json, write_bytes_atomically
from experiments.setter.studies.sweep import get_robot, open_executor, run_jobs

#: The report's Table II (mean, std of the stacked condition number).
REPORT_TABLE_II = {"on": (23.60, 2.352), "off": (35.81, 6.684)}
SOLVERS = SETTER_SOLVERS
PLOT_STRIDE = 5


@dataclass(frozen=True)
class PostureCase:
    """One episode: solver, posture level on/off."""

    solver: str
    posture: bool
    scenario: str = "report"
    duration: float = 10.0
    html: str | None = None
    limits: str = "panda"


def run_case(case: PostureCase) -> dict[str, Any]:
    """Run one case; condition statistics, thinned series and the final pose."""
    from experiments.setter.episode import run_episode
    from experiments.setter.physics.ball import BallWorld
    from experiments.setter.physics.scenarios import make_throw
    from experiments.setter.record.episode_log import TASK_NAMES

    robot = get_robot()
    scene = None
    if case.html:
        from experiments.setter.record.scene import SetterScene

        scene = SetterScene(robot, live=False, record=True)
    try:
        log = run_episode(
            robot, make_throw(case.scenario), SetterSettings(solver=case.solver,
            posture=case.posture, limits=case.limits), BallWorld(), case.duration, observer=scene,
            record_conditions=True,
        )  # fmt: skip
        if scene is not None and case.html:
            scene.save_replay(case.html)
    finally:
        if scene is not None:
            scene.close()
    summary = log.summary()
    a = log.arrays
    return {
        "solver": case.solver,
        "posture": case.posture,
        "condition_mean": summary["condition_number"]["mean"],
        "condition_std": summary["condition_number"]["std"],
        "condition_final": float(a["condition_stacked"][~a["braking"]][-1]),  # last control tick
        "caught": summary["caught"],
        "bounces": summary["bounces"],
        "xy_speed_after_first_impact": summary["xy_speed_after_first_impact"],
        "closed_chain_error_max": summary["closed_chain_error_max"],
        "executable": summary["executable"],
        "acceleration_ratio_max": summary["acceleration_ratio_max"],
        "final_q": a["q"][-1].tolist(),
        "final_paddle_position": a["paddle_position"][-1].tolist(),
        "final_paddle_normal": a["paddle_normal"][-1].tolist(),
        "t": a["t"][::PLOT_STRIDE].tolist(),
        "condition_stacked": a["condition_stacked"][::PLOT_STRIDE].tolist(),
        "condition_tasks": {
            name: a["condition_tasks"][::PLOT_STRIDE, column].tolist()
            for column, name in enumerate(TASK_NAMES)
        },
    }


def markdown_table(results: Sequence[dict[str, Any]]) -> str:
    """Table II, ours beside the report's."""
    lines = [
        "| solver | posture on: mean +/- std | posture off: mean +/- std | on lower mean? "
        "| on lower std? | final pose on / off | executable on / off | accel. ratio on / off |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        f"| **report, Table II** | {REPORT_TABLE_II['on'][0]:.2f} +/- {REPORT_TABLE_II['on'][1]:.2f} "
        f"| {REPORT_TABLE_II['off'][0]:.2f} +/- {REPORT_TABLE_II['off'][1]:.2f} | yes | yes "
        "| ~23 / ~40 | n/a | n/a |",
    ]
    by = {(r["solver"], r["posture"]): r for r in results}
    for solver in dict.fromkeys(r["solver"] for r in results):
        on, off = by.get((solver, True)), by.get((solver, False))
        if on is None or off is None:
            continue
        lines.append(
            f"| {solver} | {on['condition_mean']:.2f} +/- {on['condition_std']:.2f} "
            f"| {off['condition_mean']:.2f} +/- {off['condition_std']:.2f} "
            f"| {'yes' if on['condition_mean'] < off['condition_mean'] else 'no'} "
            f"| {'yes' if on['condition_std'] < off['condition_std'] else 'no'} "
            f"| {on['condition_final']:.1f} / {off['condition_final']:.1f} "
            f"| {'yes' if on['executable'] else 'no'} / {'yes' if off['executable'] else 'no'} "
            f"| {on['acceleration_ratio_max']:.3g} / {off['acceleration_ratio_max']:.3g} |"
        )
    return "\n".join(lines) + "\n"


def plot_conditions(on: dict[str, Any], off: dict[str, Any], path: Path, solver: str) -> Path:
    """Figs. 4-5 side by side: each level's and the stacked condition number over time."""
    from matplotlib.figure import Figure

    from experiments.setter.record.plots import save_figure

    figure = Figure(figsize=(13, 4))
    axes = figure.subplots(1, 2, sharey=True)
    for axis, result, name in ((axes[0], on, "on"), (axes[1], off, "off")):
        axis.plot(result["t"], result["condition_stacked"], label="stacked [J_p; J_s; J_t]",
                  linewidth=2)  # fmt: skip
        for task, values in result["condition_tasks"].items():
            if np.all(np.isnan(np.asarray(values, dtype=float))):
                continue
            axis.plot(result["t"], values, label=task, alpha=0.7)
        axis.set_yscale("log")
        axis.set_xlabel("time (s)")
        axis.set_title(
            f"{solver}, posture {name}: mean {result['condition_mean']:.2f} "
            f"+/- {result['condition_std']:.2f}"
        )
        axis.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("condition number")
    axes[0].legend(fontsize=8)
    figure.tight_layout()
    return save_figure(figure, path)


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.posture",
        description="The posture task (report V.B, Table II, Figs. 4-7): the report throw with "
        "and without the posture level, for each solver. Writes table.md, summary.json, "
        "condition_<solver>.png and pose_<solver>_posture-<on|off>.png into --out.",
    )
    parser.add_argument("--out", type=Path, default=OUT / "posture", help="output folder")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s per case")
    parser.add_argument(
        "--solvers", nargs="+", default=list(SOLVERS), choices=SETTER_SOLVERS, help="the solvers"
    )
    parser.add_argument(
        "--html", action="store_true", help="also write offline replays (~30 MB each)"
    )
    parser.add_argument(
        "--workers", type=count, default=None, help="local processes (default: one per core)"
    )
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
    from experiments.setter.record.plots import plot_pose

    args.out.mkdir(parents=True, exist_ok=True)
    cases = [
        PostureCase(
            solver,
            posture,
            duration=args.duration,
            limits=args.limits,
            html=str(args.out / f"replay_{solver}_posture-{'on' if posture else 'off'}.html")
            if args.html
            else None,
        )
        for solver in args.solvers
        for posture in (True, False)
    ]
    with open_executor(args.workers) as executor:
        results = run_jobs(
            cases, executor, not args.no_progress, description="posture",
            function=run_case,
        )  # fmt: skip
    robot = get_robot()
    for solver in args.solvers:
        on = next(r for r in results if r["solver"] == solver and r["posture"])
        off = next(r for r in results if r["solver"] == solver and not r["posture"])
        plot_conditions(on, off, args.out / f"condition_{solver}.png", solver)
        for result in (on, off):
            name = "on" if result["posture"] else "off"
            plot_pose(
                robot.model, np.array(result["final_q"]), result["final_paddle_position"],
                result["final_paddle_normal"], robot.paddle_radius,
                args.out / f"pose_{solver}_posture-{name}.png",
                title=f"final pose, {solver}, posture {name} "
                f"(cond {result['condition_final']:.1f})",
            )  # fmt: skip
    table = markdown_table(results)
    write_bytes_atomically(args.out / "table.md", table.encode())
    compact = [
        {k: v for k, v in r.items() if k not in ("t", "condition_stacked", "condition_tasks")}
        for r in results
    ]
    targets = {
        solver: {
            "lower_mean": on["condition_mean"] < off["condition_mean"],
            "lower_std": on["condition_std"] < off["condition_std"],
        }
        for solver in args.solvers
        for on in [next(r for r in results if r["solver"] == solver and r["posture"])]
        for off in [next(r for r in results if r["solver"] == solver and not r["posture"])]
    }
    save_json(args.out / "summary.json", {"results": compact, "targets": targets,
                                          "report_table_II": REPORT_TABLE_II})  # fmt: skip
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
