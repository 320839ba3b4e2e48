"""The rally study (issue 14): ``python -m experiments.rally``.

Seeded random throws (``make_throw("random", g, seed)``) set again and again to an apex
``--height`` m above each impact, at g = 9.81, restitution 0.8, under the Panda's limits, for each
sensing level: the exact ball state (``exact``) and a camera at ``--rate`` Hz with ``--latency`` s
and each of ``--noise`` (mm). Episodes last ``--duration`` s at most (they end when the ball falls
below the table top).

Outputs in ``--out``: ``rows.csv`` (one row per episode, checkpointed atomically; ``--resume``
skips its finished rows), ``summary.json``, ``summary.md`` (per level: throws kept for the whole
episode and with >= 3 sets in the apex band, 95% Wilson intervals; consecutive sets median / 5th
percentile; apex height and x-y error quantiles over all impacts), ``apex_error_cdf.png`` and
``sets_vs_noise.png``. ``--dask ADDRESS`` runs the episodes on a Dask scheduler. ``--html PATH``
writes an offline replay page of the first episode (the first seed at the first sensing level,
run once more in this process: the same seed gives the same episode).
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
    check_cluster,
    check_duration,
    check_outputs,
    check_rows,
    count,
    natural,
)
from experiments.mujoco.signals import SIMS, sim_refusal
from experiments.setter.act.setter import LIMIT_MODES, SetterSettings
from experiments.setter.record.storage import save_json, write_bytes_atomically
from experiments.setter.studies.checkpoint import CheckpointOptions, read_rows, run_checkpointed
from experiments.setter.studies.rally_results import markdown_table, plot_rally, summarise_rally
from experiments.setter.studies.rally_sweep import RallyJob, key_of_row


def rally_job(
    args: argparse.Namespace, seed: int, noise: float | None, sim: str, limits: str
) -> RallyJob:
    """The job of ``seed`` at camera ``noise`` (m; None: exact) in ``sim`` under ``limits``, with
    the world and camera of :func:`add_world_arguments`."""
    return RallyJob(
        seed, noise, args.gravity, args.restitution, args.height, args.rate, args.latency,
        args.duration, limits, sim,
    )  # fmt: skip


def build_jobs(args: argparse.Namespace) -> list[RallyJob]:
    """Seed-major jobs (an interrupted study covers every level alike)."""
    levels: list[float | None] = ([] if args.no_exact else [None]) + [
        1e-3 * mm for mm in args.noise
    ]
    return [
        rally_job(args, seed, noise, args.sim, args.limits)
        for seed in range(args.seed_offset, args.seed_offset + args.throws)
        for noise in levels
    ]


def run_study(
    jobs: Sequence[RallyJob], out: Path, workers: int | None, dask: str | None, resume: bool,
    progress: bool, time_budget: float | None,
) -> list[dict[str, Any]]:  # fmt: skip
    """Run (or finish) the study, checkpointing ``rows.csv``; rows in the order of the jobs."""
    keys = [job.key for job in jobs]
    options = CheckpointOptions(workers, dask, resume, progress, time_budget, f"rally -> {out}")
    return run_checkpointed(jobs, keys, key_of_row, out / "rows.csv", options)


def add_world_arguments(parser: argparse.ArgumentParser) -> None:
    """The rally's camera and world: --rate, --latency, --gravity, --restitution, --height and
    --duration (checked by :func:`check_world_arguments`)."""
    parser.add_argument("--rate", type=float, default=100.0, help="camera rate (Hz)")
    parser.add_argument("--latency", type=float, default=0.01, help="camera latency (s)")
    parser.add_argument("--gravity", type=float, default=9.81, help="m/s^2")
    parser.add_argument("--restitution", type=float, default=0.8, help="ball-paddle and table")
    parser.add_argument("--height", type=float, default=0.6, help="apex above the impact (m)")
    parser.add_argument("--duration", type=float, default=30.0, help="longest episode (s)")


def check_world_arguments(
    parser: argparse.ArgumentParser, args: argparse.Namespace, sim: str, limits: str
) -> None:
    """Refuse a bad :func:`add_world_arguments` value (one line, status 2), and what ``sim``
    cannot run under ``limits``."""
    if not (args.gravity > 0 and args.height > 0 and args.rate > 0):
        parser.error("--gravity, --height and --rate must be > 0")
    if not 0 <= args.restitution <= 1:
        parser.error(f"--restitution must lie in [0, 1], got {args.restitution}")
    if not args.latency >= 0:
        parser.error("--latency must be >= 0")
    check_duration(parser, args.duration, SetterSettings.dt)
    refusal = sim_refusal(sim, SetterSettings.dt, limits=limits,
                          restitution=args.restitution, gravity=args.gravity)  # fmt: skip
    if refusal is not None:
        parser.error(refusal)


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.rally",
        description="Rally study: random throws set again and again to a chosen apex, for each "
        "sensing level (exact, then a noisy camera). Writes rows.csv (checkpointed; --resume), "
        "summary.json, summary.md and the plots into --out.",
    )
    parser.add_argument("--throws", type=count, default=200, help="throws per sensing level")
    parser.add_argument("--noise", type=float, nargs="+", default=[0.0, 1.0, 3.0, 10.0],
                        help="camera noise levels (mm, per axis)")  # fmt: skip
    parser.add_argument("--no-exact", action="store_true", help="skip the exact-sensing level")
    add_world_arguments(parser)
    parser.add_argument("--limits", choices=LIMIT_MODES, default="panda", help="joint limits")
    parser.add_argument("--sim", choices=SIMS, default="kinematic",
                        help="the world: kinematic or mujoco (Panda dynamics, MuJoCo's bounce)")  # fmt: skip
    parser.add_argument("--seed-offset", type=natural, default=0, help="first seed")
    parser.add_argument("--out", type=Path, default=OUT / "rally", help="output folder")
    parser.add_argument("--workers", type=count, default=None, help="local processes")
    parser.add_argument("--dask", metavar="ADDRESS", help="run on this Dask scheduler instead")
    parser.add_argument("--resume", action="store_true", help="keep finished rows of rows.csv")
    parser.add_argument("--time-budget", type=float, help="stop waiting after this many s")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--summary-only", action="store_true", help="summarise rows.csv only")
    parser.add_argument("--html", type=Path, help="write the first episode's replay page here")
    return parser


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse bad values before anything runs (one line, status 2)."""
    if any(mm < 0 for mm in args.noise):
        parser.error("--noise must be >= 0")
    check_world_arguments(parser, args, args.sim, args.limits)
    if args.summary_only and not (args.out / "rows.csv").is_file():
        parser.error(f"--summary-only: no rows to summarise, {args.out / 'rows.csv'} missing")
    if args.summary_only or args.resume:
        check_rows(parser, args.out / "rows.csv", key_of_row)
    check_outputs(parser, files=[("--html", args.html)], folders=[("--out", args.out)])
    if not args.summary_only:
        check_cluster(parser, args.dask)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    parser = build_parser()
    args = parser.parse_args(argv)
    check_arguments(parser, args)
    jobs = build_jobs(args)
    if args.summary_only:
        rows = read_rows(args.out / "rows.csv")
    else:
        rows = run_study(jobs, args.out, args.workers, args.dask, args.resume,
                         not args.no_progress, args.time_budget)  # fmt: skip
    summary = summarise_rally(rows)
    table = markdown_table(summary, args)
    save_json(args.out / "summary.json", {"arguments": _arguments(args), "levels": summary})
    write_bytes_atomically(args.out / "summary.md", table.encode())
    plot_rally(rows, args.out)
    print(table)
    if args.html:
        write_replay(jobs[0], args.html)
        print(f"wrote {args.html}")
    print(json.dumps({"rows": len(rows), "out": str(args.out)}))
    return 0


def write_replay(job: RallyJob, path: Path) -> None:
    """The offline replay page of ``job``'s episode at ``path``."""
    from experiments.setter.record.scene import SetterScene
    from experiments.setter.studies.rally_sweep import run_rally_job
    from experiments.setter.studies.sweep import setter_models

    models = setter_models()
    scene = SetterScene(models.robot, live=False, record=True, apexes=True)
    try:
        run_rally_job(job, models, observer=scene)
        scene.save_replay(str(path))
    finally:
        scene.close()


def _arguments(args: argparse.Namespace) -> dict[str, Any]:
    skip = ("out", "workers", "dask", "resume", "no_progress", "summary_only", "time_budget",
            "html")  # fmt: skip
    return {k: v for k, v in vars(args).items() if k not in skip}


if __name__ == "__main__":
    sys.exit(main())
