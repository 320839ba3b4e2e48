"""Soak test: many random throws through the sweep runner, counting every kind of failure.

``python -m experiments.soak`` (``make soak``; not part of ``make test``) runs ``--throws``
seeded random throws (default 1000, seeds from ``--seed-offset`` so they differ from the Monte
Carlo sweep's) with the default setter (normal first, posture on, ``qp``), each to its first
impact or until the ball falls below the table top, and counts: crashes (an exception anywhere
in the episode), non-finite values in q or q_dot, ticks whose joint positions leave the limits,
episodes whose closed-chain error exceeds 1e-3 m, ticks where a level was not solved (the
controller then applied its safe fallback), and -- the issue-11 check -- commands that break a
Panda limit (``check_commands``: velocity, acceleration, jerk from rest, positions, the last
command exactly zero after the braking phase), episodes a Panda would abort, and episodes whose
setter collision pairs came closer than 5 mm (``closest_approach`` over the logged q). It prints the counts, writes every row to
``--out``/rows.csv (checkpointed; ``--resume`` keeps its rows; ``--dask`` runs on a cluster) and the counts to counts.json, and exits 1 if any hard count is non-zero.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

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
from experiments.setter.act.setter import LIMIT_MODES, SETTER_SOLVERS, SetterSettings
from experiments.setter.record.collisions import closest_approach
from experiments.setter.studies.checkpoint import CheckpointOptions, run_checkpointed
from experiments.setter.studies.episode_job import EpisodeJob
from experiments.setter.studies.sweep import SetterModels, setter_models

CHAIN_LIMIT = 1e-3  # m
CLEARANCE_LIMIT = 0.005  # m: the setter's pairs closer than this count
LIMIT_TOLERANCE = 1e-9  # rad
ROW_COLUMNS = (
    "reachable", "caught", "ticks", "nan_ticks", "limit_violation_ticks",
    "joint_limit_violation_max", "closed_chain_position_error_max", "unsolved_ticks",
    "executable", "command_violations", "first_violation", "velocity_ratio_max",
    "acceleration_ratio_max", "jerk_ratio_max", "braking_ticks", "braking_chain_error_max",
    "clearance_min", "clearance_pair", "wall_time",
)  # fmt: skip


@dataclass(frozen=True)
class SoakJob(EpisodeJob):
    """An episode job whose row is the soak's (:func:`soak_job`)."""

    def run(self, models: SetterModels) -> dict[str, Any]:
        """Run the episode in this process; its soak row (never raises)."""
        return soak_job(self, models)


def key_of_row(row: dict[str, Any]) -> tuple[int, float]:
    """The job of a soak row: its seed and gravity."""
    return int(row["seed"]), float(row["gravity"])


def soak_job(job: EpisodeJob, models: SetterModels | None = None) -> dict[str, Any]:
    """Run one episode (with ``models``, default this process's :func:`setter_models`) and
    report its failures; never raises (a crash is a row too)."""
    row: dict[str, Any] = {"seed": job.seed, "gravity": job.gravity, "crash": ""}
    row.update(dict.fromkeys(ROW_COLUMNS))  # a crashed row has every column too
    models = models or setter_models()
    try:
        log = job.episode(models)
        closest = closest_approach(models.robot, log.arrays["q"], models.collision_model)
    except Exception:
        row["crash"] = traceback.format_exc(limit=3).strip().splitlines()[-1]
        return row
    arrays = log.arrays
    finite = np.isfinite(arrays["q"]).all(axis=1) & np.isfinite(arrays["q_dot"]).all(axis=1)
    summary = log.summary()
    row.update(
        reachable=summary["reachable"],
        caught=summary["caught"],
        ticks=log.ticks,
        nan_ticks=int(np.sum(~finite)),
        limit_violation_ticks=int(np.sum(arrays["joint_limit_violation"] > LIMIT_TOLERANCE)),
        joint_limit_violation_max=summary["joint_limit_violation_max"],
        closed_chain_position_error_max=summary["closed_chain_position_error_max"],
        unsolved_ticks=summary["unsolved_ticks"],
        executable=summary["executable"],
        command_violations=summary["command_violations"],
        first_violation=_violation_text(summary["first_violation"]),
        braking_ticks=summary["braking_ticks"],
        braking_chain_error_max=summary["braking_chain_error_max"],
        clearance_min=closest.distance,
        clearance_pair=f"{closest.first} {closest.second}",
        wall_time=log.wall_time,
        **{
            f"{k}_ratio_max": summary[f"{k}_ratio_max"]
            for k in ("velocity", "acceleration", "jerk")
        },
    )
    return row


def _violation_text(violation: dict[str, Any] | None) -> str:
    if violation is None:
        return ""
    return f"{violation['limit']} joint {violation['joint']} t={violation['time']:.4g}"


def count_failures(rows: Sequence[dict[str, Any]]) -> dict[str, int]:
    """The soak's counts over all rows."""
    done = [row for row in rows if not row["crash"]]
    return {
        "throws": len(rows),
        "crashes": len(rows) - len(done),
        "nan_ticks": sum(row["nan_ticks"] for row in done),
        "joint_limit_violation_ticks": sum(row["limit_violation_ticks"] for row in done),
        "episodes_chain_error_over_1mm": sum(
            row["closed_chain_position_error_max"] > CHAIN_LIMIT for row in done
        ),
        "unsolved_ticks": sum(row["unsolved_ticks"] for row in done),
        "command_violations": sum(row["command_violations"] for row in done),
        "episodes_not_executable": sum(not row["executable"] for row in done),
        "episodes_clearance_under_5mm": sum(row["clearance_min"] < CLEARANCE_LIMIT for row in done),
        "ticks": sum(row["ticks"] for row in done),
        "reachable": sum(bool(row["reachable"]) for row in done),
        "caught": sum(bool(row["caught"]) for row in done),
    }


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.soak",
        description="Soak test: many seeded random throws with the default setter, each to its "
        "first impact, counting crashes, non-finite values, joint-limit violations, closed-chain "
        "errors above 1 mm, unsolved ticks, commands that break a Panda limit and collision "
        "pairs closer than 5 mm. Writes rows.csv (checkpointed; --resume) and counts.json into "
        "--out; exit status 1 if any hard count is non-zero.",
    )
    parser.add_argument("--throws", type=count, default=1000, help="number of random throws")
    parser.add_argument("--gravity", type=float, default=1.0, help="m/s^2 (real: 9.81)")
    parser.add_argument(
        "--seed-offset", type=natural, default=100_000, help="first seed (apart from Monte Carlo's)"
    )
    parser.add_argument("--solver", choices=SETTER_SOLVERS, default="qp", help="the hierarchy")
    parser.add_argument(
        "--limits", choices=LIMIT_MODES, default="panda", help="the qp hierarchy's joint limits"
    )
    parser.add_argument("--duration", type=float, default=15.0, help="longest episode (s)")
    parser.add_argument(
        "--workers", type=count, default=None, help="local processes (default: one per core)"
    )
    parser.add_argument("--dask", metavar="ADDRESS", help="run on this Dask scheduler instead")
    parser.add_argument("--resume", action="store_true", help="keep finished rows of rows.csv")
    parser.add_argument("--out", type=Path, default=OUT / "soak", help="output folder")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; exit status 1 when a crash, NaN, limit violation or chain error occurred."""
    from experiments.setter.record.storage import save_json

    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.gravity > 0:
        parser.error("--gravity must be > 0")
    check_duration(parser, args.duration, SetterSettings.dt)
    if args.resume:
        check_rows(parser, args.out / "rows.csv", key_of_row)
    check_outputs(parser, folders=[("--out", args.out)])
    check_cluster(parser, args.dask)
    jobs = [
        SoakJob(seed=args.seed_offset + index, gravity=args.gravity, solver=args.solver,
                duration=args.duration, max_bounces=1, record_conditions=False,
                limits=args.limits)
        for index in range(args.throws)
    ]  # fmt: skip
    options = CheckpointOptions(
        args.workers, args.dask, args.resume, not args.no_progress, description="soak"
    )
    keys = [(job.seed, float(job.gravity)) for job in jobs]
    rows = run_checkpointed(jobs, keys, key_of_row, args.out / "rows.csv", options)
    counts = count_failures(rows)
    save_json(args.out / "counts.json", counts)
    width = max(len(name) for name in counts)
    for name, value in counts.items():
        print(f"{name:<{width}}  {value}")
    hard = (
        "crashes", "nan_ticks", "joint_limit_violation_ticks", "episodes_chain_error_over_1mm",
        "command_violations", "episodes_not_executable", "episodes_clearance_under_5mm",
    )  # fmt: skip
    return 1 if any(counts[name] for name in hard) else 0


if __name__ == "__main__":
    sys.exit(main())
