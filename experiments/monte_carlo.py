"""Many seeded random throws over the setter's configurations: ``python -m experiments.monte_carlo``.

The grid is {normal-first, position-first} x {posture on, off} x solvers (default qp and
nullspace): 8 configurations, each on the same N throws (``make_throw("random", g, seed)``,
seeds ``seed_offset .. seed_offset + N - 1``).

Budget. A tick costs ~1.4 ms, so a 30 s episode is ~20 s of CPU. Episodes therefore stop as
soon as nothing more can be measured: every episode ends when the ball falls below the table top
(the run of bounces is over, or the throw was missed); the *bounce configuration* (by default
only normal-first / posture on / qp, the target's) runs up to ``--duration`` (30 s) or
``--max-bounces`` consecutive bounces; every other configuration ends at its first impact (its
``bounces`` is then 0 or 1 by construction, ``max_bounces`` says so in every row).

Outputs in ``--out``: ``rows.csv`` (one row per episode, checkpointed atomically while the sweep
runs, so an interrupt leaves a complete file of the finished rows; ``--resume`` skips them),
``summary.json`` and ``summary.md`` (per configuration: success rate with a 95% Wilson interval,
median and 95th percentile of each error over reachable throws), and ``cdf_*.png``.
"""

from __future__ import annotations

import argparse
import itertools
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
from experiments.setter.act.setter import LIMIT_MODES, ORDERINGS, SETTER_SOLVERS, SetterSettings
from experiments.setter.record.storage import save_json, write_bytes_atomically
from experiments.setter.studies.checkpoint import CheckpointOptions, read_rows, run_checkpointed
from experiments.setter.studies.episode_job import EpisodeJob, key_of_row
from experiments.setter.studies.sweep_results import (
    complete_seeds,
    markdown_table,
    plot_cdfs,
    summarise,
)

#: The target's configuration.
HEADLINE = ("normal-first", True, "qp")


def build_jobs(
    throws: int,
    gravity: float,
    solvers: Sequence[str] = ("qp", "nullspace"),
    duration: float = 30.0,
    max_bounces: int = 5,
    bounces_for: str = "headline",
    seed_offset: int = 0,
    limits: str = "panda",
) -> list[EpisodeJob]:
    """The sweep's jobs, seed-major (an interrupted sweep covers every configuration alike)."""
    configs = list(itertools.product(ORDERINGS, (True, False), solvers))
    jobs = []
    for seed in range(seed_offset, seed_offset + throws):
        for ordering, posture, solver in configs:
            counted = bounces_for == "all" or (ordering, posture, solver) == HEADLINE
            jobs.append(
                EpisodeJob(
                    "random", seed, gravity, ordering, posture, solver, duration,
                    max_bounces=max_bounces if counted else 1, limits=limits,
                )
            )  # fmt: skip
    return jobs


def run_sweep(
    jobs: Sequence[EpisodeJob],
    out: Path,
    workers: int | None = None,
    dask_address: str | None = None,
    resume: bool = False,
    progress: bool = True,
    time_budget: float | None = None,
) -> list[dict[str, Any]]:
    """Run (or finish) the sweep, checkpointing ``rows.csv`` atomically; returns every finished
    row in the order of the jobs. After ``time_budget`` seconds no further row is waited for."""
    keys = [job.key for job in jobs]
    options = CheckpointOptions(
        workers, dask_address, resume, progress, time_budget, f"sweep -> {out}"
    )
    return run_checkpointed(jobs, keys, key_of_row, out / "rows.csv", options)


def write_outputs(rows: Sequence[dict[str, Any]], out: Path, gravity: float) -> dict[str, Any]:
    """``summary.json``, ``summary.md`` and the CDF plots from the rows."""
    summary = summarise(rows)
    table = markdown_table(summary, gravity)
    save_json(out / "summary.json", {"gravity": gravity, "configurations": summary})
    write_bytes_atomically(out / "summary.md", table.encode())
    plot_cdfs(rows, out, gravity)
    return summary


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.monte_carlo",
        description="Many seeded random throws over the setter's configurations (orderings x "
        "posture on/off x solvers), each on the same throws. Writes rows.csv (checkpointed; "
        "--resume skips its finished rows), summary.json, summary.md and cdf_*.png into --out.",
    )
    parser.add_argument("--throws", type=count, default=200, help="throws per configuration")
    parser.add_argument("--gravity", type=float, default=1.0, help="m/s^2 (real: 9.81)")
    parser.add_argument(
        "--solvers", nargs="+", default=["qp", "nullspace"], choices=SETTER_SOLVERS,
        help="the solvers of the grid",
    )  # fmt: skip
    parser.add_argument("--duration", type=float, default=30.0, help="longest episode (s)")
    parser.add_argument("--max-bounces", type=count, default=5, help="end a counted episode here")
    parser.add_argument(
        "--bounces-for", choices=("headline", "all"), default="headline",
        help="configurations whose bounces are counted (the others stop at the first impact)",
    )  # fmt: skip
    parser.add_argument("--seed-offset", type=natural, default=0, help="first seed")
    parser.add_argument(
        "--limits", choices=LIMIT_MODES, default="panda",
        help="the qp hierarchy's joint limits (ideal: position and velocity only)",
    )  # fmt: skip
    parser.add_argument("--out", type=Path, default=OUT / "monte_carlo", help="output folder")
    parser.add_argument(
        "--workers", type=count, default=None, help="local processes (default: one per core)"
    )
    parser.add_argument("--dask", metavar="ADDRESS", help="run on this Dask scheduler instead")
    parser.add_argument("--resume", action="store_true", help="keep finished rows of rows.csv")
    parser.add_argument("--time-budget", type=float, help="stop waiting after this many s")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--summary-only", action="store_true", help="summarise the rows.csv in --out, run nothing"
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.gravity > 0:
        parser.error("--gravity must be > 0")
    check_duration(parser, args.duration, SetterSettings.dt)
    if args.summary_only or args.resume:
        check_rows(parser, args.out / "rows.csv", key_of_row)
    if args.summary_only:
        if not (args.out / "rows.csv").is_file():
            parser.error(f"--summary-only: no rows to summarise, {args.out / 'rows.csv'} missing")
        check_outputs(parser, files=[("--out", args.out / "summary.json")])
    else:
        check_outputs(parser, folders=[("--out", args.out)])
        check_cluster(parser, args.dask)
    jobs = build_jobs(
        args.throws, args.gravity, args.solvers, args.duration, args.max_bounces,
        args.bounces_for, args.seed_offset, args.limits,
    )  # fmt: skip
    if args.summary_only:
        rows = [row for row in read_rows(args.out / "rows.csv") if row["gravity"] == args.gravity]
    else:
        rows = run_sweep(
            jobs, args.out, args.workers, args.dask, args.resume, not args.no_progress,
            args.time_budget,
        )  # fmt: skip
    paired = complete_seeds(rows)
    if len(paired) < len(jobs):
        print(f"summary over {len(paired)} of {len(jobs)} planned rows (throws finished by "
              "every configuration)", file=sys.stderr)  # fmt: skip
    summary = write_outputs(paired, args.out, args.gravity)
    print(markdown_table(summary, args.gravity))
    print(json.dumps({"rows": len(rows), "out": str(args.out)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
