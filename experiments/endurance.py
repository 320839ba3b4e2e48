"""The endurance study in MuJoCo (issue 29): ``python -m experiments.endurance``.

Minutes of rally, not seconds: ``--seeds`` seeded random throws of ``--duration`` s in the
nominal world (g = 9.81, e = 0.8, apex 0.6 m above each impact, a 3 mm / 100 Hz / 10 ms camera),
then ``--mismatch-seeds`` throws of ``--mismatch-duration`` s in a world the setter does not know
exactly (restitution 0.75 against its model of 0.8, 20 ms latency, 5% of the pictures dropped,
servo stiffness x0.8; :data:`~experiments.mujoco.endurance_job.CONDITIONS`). The collision
reflex is on (libfranka's example thresholds) and ends an episode; the joints have Menagerie's
armature and damping, unknown to the setter.

Outputs in ``--out``: ``rows.csv`` (one row per episode, checkpointed; ``--resume`` keeps the
finished rows), ``summary.json`` and ``summary.md`` (per condition: seeds kept, reflexes, the
internal force's p50 / p99 / per-minute p95 and its slope, the apex error against the plan,
the contact's duration and depth when the world reports them, the restitution estimate; the
issue's bars) and ``internal_force.png`` (each seed's internal force over time against the
thresholds; :mod:`experiments.mujoco.endurance_results`). With ``--keep-logs``, each episode's
log next to its row in ``logs/`` (``<condition>_seed<seed>_<duration>s.npz``, every time series,
and ``.json``, its summary with the impacts, plans and reflex:
:func:`~experiments.mujoco.endurance_job.keep_log`), to examine a reflex or a lost rally.
"""

from __future__ import annotations

import argparse
import json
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
from experiments.mujoco.endurance_job import EnduranceJob, key_of_row
from experiments.mujoco.endurance_results import (
    markdown_report,
    plot_internal_force,
    summarise_endurance,
)
from experiments.setter.act.setter import SetterSettings
from experiments.setter.record.storage import save_json, write_bytes_atomically
from experiments.setter.studies.checkpoint import CheckpointOptions, read_rows, run_checkpointed


def build_jobs(args: argparse.Namespace) -> list[EnduranceJob]:
    """Seed-major, from ``--seed-offset``: each seed's nominal episode, then its mismatch one,
    so that a study cut short (``--time-budget``) still has both conditions."""
    first = args.seed_offset
    logs = str(args.out / "logs") if args.keep_logs else None
    jobs = []
    for seed in range(first, first + max(args.seeds, args.mismatch_seeds)):
        if seed < first + args.seeds:
            jobs.append(EnduranceJob("nominal", seed, args.duration, log_folder=logs))
        if seed < first + args.mismatch_seeds:
            jobs.append(EnduranceJob("mismatch", seed, args.mismatch_duration, log_folder=logs))
    return jobs


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.endurance",
        description="Endurance study in MuJoCo: minutes-long rallies in the nominal world and in "
        "a world the setter does not know exactly, with the Panda's collision reflex. Writes "
        "rows.csv (checkpointed; --resume), summary.json, summary.md and internal_force.png "
        "into --out.",
    )
    parser.add_argument("--seeds", type=natural, default=20, help="nominal throws (seeds)")
    parser.add_argument("--duration", type=float, default=300.0, help="nominal episode (s)")
    parser.add_argument("--mismatch-seeds", type=natural, default=20, help="mismatch throws")
    parser.add_argument("--mismatch-duration", type=float, default=300.0, help="mismatch (s)")
    parser.add_argument("--seed-offset", type=natural, default=0, help="first seed")
    parser.add_argument("--out", type=Path, default=OUT / "endurance", help="output folder")
    parser.add_argument("--workers", type=count, default=1, help="local processes")
    parser.add_argument("--resume", action="store_true", help="keep finished rows of rows.csv")
    parser.add_argument("--time-budget", type=float, help="stop waiting after this many s")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--summary-only", action="store_true", help="summarise rows.csv only")
    parser.add_argument("--keep-logs", action="store_true",
                        help="keep each episode's log in --out/logs (npz + json; ~130 MB per "
                        "300 s episode)")  # fmt: skip
    return parser


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse bad values before anything runs (one line, status 2)."""
    if args.seeds + args.mismatch_seeds < 1:
        parser.error("--seeds and --mismatch-seeds must not both be 0")
    check_duration(parser, args.duration, SetterSettings.dt)
    check_duration(parser, args.mismatch_duration, SetterSettings.dt)
    if args.summary_only and not (args.out / "rows.csv").is_file():
        parser.error(f"--summary-only: no rows to summarise, {args.out / 'rows.csv'} missing")
    if args.summary_only or args.resume:
        check_rows(parser, args.out / "rows.csv", key_of_row)
    check_outputs(parser, folders=[("--out", args.out)])


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    parser = build_parser()
    args = parser.parse_args(argv)
    check_arguments(parser, args)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.summary_only:
        rows = read_rows(args.out / "rows.csv")
    else:
        jobs = build_jobs(args)
        options = CheckpointOptions(args.workers, None, args.resume, not args.no_progress,
                                    args.time_budget, f"endurance -> {args.out}")  # fmt: skip
        rows = run_checkpointed(jobs, [job.key for job in jobs], key_of_row,
                                args.out / "rows.csv", options)  # fmt: skip
    summary = summarise_endurance(rows)
    save_json(args.out / "summary.json", {"arguments": _arguments(args), "conditions": summary})
    text = markdown_report(summary, rows)
    write_bytes_atomically(args.out / "summary.md", text.encode())
    if rows:
        plot_internal_force(rows, args.out / "internal_force.png")
    print(text)
    print(json.dumps({"rows": len(rows), "out": str(args.out)}))
    return 0


def _arguments(args: argparse.Namespace) -> dict[str, Any]:
    skip = ("out", "workers", "resume", "no_progress", "summary_only", "time_budget", "keep_logs")
    return {k: v for k, v in vars(args).items() if k not in skip}


if __name__ == "__main__":
    sys.exit(main())
