"""Kinematic against MuJoCo (issue 24): ``python -m experiments.mujoco_study``.

The same seeded random throws (``make_throw("random", 9.81, seed)``) set again and again to an
apex ``--height`` m above each impact at g = 9.81, e = 0.8, Panda limits, for ``--duration`` s,
in both worlds (``--sim kinematic`` and ``--sim mujoco``) and at both sensing levels (the exact
ball state, and the camera of ``--noise`` mm at ``--rate`` Hz with ``--latency`` s). The jobs run
seed-major, in one process by default, so an interrupted study covers every world and level
alike, and each MuJoCo episode's real-time factor is measured in the same process as the
kinematic one of its seed. Then the report throw (``set_ball --scenario report``, g = 1) in
both worlds.

Outputs in ``--out``: ``rows.csv`` (one row per episode, checkpointed; ``--resume`` keeps its
finished rows), ``report_kinematic.json`` / ``report_mujoco.json`` (the report throw's
summaries), ``summary.json`` and ``summary.md`` (the issue's bars, measured:
:mod:`experiments.mujoco.study_results`).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from experiments.cli import (
    OUT,
    OneLineParser,
    check_duration,
    check_outputs,
    check_rows,
    count,
    natural,
)
from experiments.mujoco.study_results import markdown_report, summarise_study
from experiments.rally import add_world_arguments, check_world_arguments, rally_job
from experiments.setter.act.setter import SetterSettings
from experiments.setter.record.storage import save_json, write_bytes_atomically
from experiments.setter.studies.checkpoint import CheckpointOptions, read_rows, run_checkpointed
from experiments.setter.studies.rally_sweep import RallyJob

#: The two worlds the study compares, on the same seeds.
WORLDS = ("kinematic", "mujoco")


def build_jobs(args: argparse.Namespace) -> list[RallyJob]:
    """Seed-major: for each seed, each sensing level in each world."""
    levels: list[float | None] = [None, 1e-3 * args.noise]
    return [
        rally_job(args, seed, noise, sim, "panda")
        for seed in range(args.seed_offset, args.seed_offset + args.throws)
        for noise in levels
        for sim in WORLDS
    ]


def _key(row: dict[str, Any]) -> tuple[str, str, int]:
    return str(row["sim"]), str(row["level"]), int(row["seed"])


def run_report_throw(sim: str, duration: float, path: Path) -> dict[str, Any]:
    """The report throw (g = 1) in ``sim`` through ``set_ball``; its summary, saved at ``path``."""
    from experiments import set_ball

    argv = [
        "--scenario",
        "report",
        "--sim",
        sim,
        "--duration",
        f"{duration:g}",
        "--json",
        str(path),
    ]
    with contextlib.redirect_stdout(io.StringIO()) as printed:
        status = set_ball.main(argv)
    if status in (128 + signal.SIGINT, 128 + signal.SIGTERM):  # interrupted: the rows are kept
        print(printed.getvalue().strip() + f" (the report throw in {sim}; --resume keeps the rows)",
              file=sys.stderr)  # fmt: skip
        raise SystemExit(status)
    if status != 0:
        raise RuntimeError(f"set_ball {' '.join(argv)} exited with {status}")
    summary: dict[str, Any] = json.loads(path.read_text())
    return summary


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.mujoco_study",
        description="The rally and the report throw in the kinematic world and in MuJoCo, on "
        "the same seeds. Writes rows.csv (checkpointed; --resume), report_*.json, summary.json "
        "and summary.md into --out.",
    )
    parser.add_argument("--throws", type=count, default=20, help="random throws (seeds)")
    parser.add_argument("--seed-offset", type=natural, default=0, help="first seed")
    parser.add_argument("--noise", type=float, default=3.0, help="camera noise (mm, per axis)")
    add_world_arguments(parser)
    parser.add_argument("--min-sets", type=count, default=15, help="consecutive sets that keep")
    parser.add_argument("--report-duration", type=float, default=20.0, help="report throw (s)")
    parser.add_argument("--out", type=Path, default=OUT / "mujoco", help="output folder")
    parser.add_argument("--workers", type=count, default=1, help="local processes")
    parser.add_argument("--resume", action="store_true", help="keep finished rows of rows.csv")
    parser.add_argument("--time-budget", type=float, help="stop waiting after this many s")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--summary-only", action="store_true", help="summarise the outputs only")
    return parser


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse bad values before anything runs (one line, status 2)."""
    if not args.noise >= 0:
        parser.error("--noise must be >= 0")
    check_world_arguments(parser, args, "mujoco", "panda")
    check_duration(parser, args.report_duration, SetterSettings.dt)
    needed = [args.out / "rows.csv"] + [args.out / f"report_{sim}.json" for sim in WORLDS]
    if args.summary_only and not all(path.is_file() for path in needed):
        parser.error(f"--summary-only needs {', '.join(str(path) for path in needed)}")
    if args.summary_only or args.resume:
        check_rows(parser, args.out / "rows.csv", _key)
    check_outputs(parser, folders=[("--out", args.out)])


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    parser = build_parser()
    args = parser.parse_args(argv)
    check_arguments(parser, args)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.summary_only:
        rows = read_rows(args.out / "rows.csv")
        reports = {sim: json.loads((args.out / f"report_{sim}.json").read_text()) for sim in WORLDS}
    else:
        jobs = build_jobs(args)
        keys = [(job.sim, job.level, job.seed) for job in jobs]
        options = CheckpointOptions(
            args.workers,
            None,
            args.resume,
            not args.no_progress,
            args.time_budget,
            f"mujoco study -> {args.out}",
        )
        rows = run_checkpointed(jobs, keys, _key, args.out / "rows.csv", options)
        reports = {
            sim: run_report_throw(sim, args.report_duration, args.out / f"report_{sim}.json")
            for sim in WORLDS
        }
    summary = summarise_study(rows, reports, args.min_sets)
    save_json(args.out / "summary.json", {"arguments": _arguments(args), **summary})
    text = markdown_report(summary, args)
    write_bytes_atomically(args.out / "summary.md", text.encode())
    print(text)
    print(json.dumps({"rows": len(rows), "out": str(args.out)}))
    return 0


def _arguments(args: argparse.Namespace) -> dict[str, Any]:
    return {
        key: str(value) if isinstance(value, Path) else value for key, value in vars(args).items()
    }


if __name__ == "__main__":
    sys.exit(main())
