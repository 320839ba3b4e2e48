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
import csv
import io
import itertools
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.cli import OneLineParser
from experiments.setter.setter import ORDERINGS, SETTER_SOLVERS
from experiments.setter.storage import save_json, write_bytes_atomically
from experiments.setter.sweep import TIMING_COLUMNS, EpisodeJob, open_executor, run_jobs

#: Success: the ball leaves the first impact with an x-y speed below this (m/s).
SUCCESS_XY_SPEED = 0.05
#: The target's configuration.
HEADLINE = ("normal-first", True, "qp")
#: Error columns summarised (median, 95th percentile) over reachable throws.
ERROR_COLUMNS = (
    "xy_speed_after", "position_error", "normal_error", "closed_chain_error_max",
    "joint_limit_violation_max", "condition_mean",
)  # fmt: skip
CHECKPOINT_PERIOD = 20.0  # s


class BudgetExceededError(Exception):
    """The sweep's time budget ran out; the finished rows are kept."""


def build_jobs(
    throws: int,
    gravity: float,
    solvers: Sequence[str] = ("qp", "nullspace"),
    duration: float = 30.0,
    max_bounces: int = 5,
    bounces_for: str = "headline",
    seed_offset: int = 0,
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
                    max_bounces=max_bounces if counted else 1,
                )
            )  # fmt: skip
    return jobs


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion (NaN when there are no trials)."""
    if trials == 0:
        return math.nan, math.nan
    p = successes / trials
    denominator = 1 + z * z / trials
    center = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    return max(0.0, center - half), min(1.0, center + half)


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per configuration: counts, success rate and its interval, error quantiles."""
    out: dict[str, dict[str, Any]] = {}
    for config in dict.fromkeys(row["config"] for row in rows):
        group = [row for row in rows if row["config"] == config]
        reachable = [row for row in group if row["reachable"]]
        caught = [row for row in reachable if row["caught"]]
        successes = sum(1 for row in caught if row["xy_speed_after"] < SUCCESS_XY_SPEED)
        low, high = wilson_interval(successes, len(reachable))
        entry: dict[str, Any] = {
            "throws": len(group),
            "reachable": len(reachable),
            "caught": len(caught),
            "successes": successes,
            "success_rate": successes / len(reachable) if reachable else math.nan,
            "success_ci95": [low, high],
            "max_bounces": max(int(row["max_bounces"] or 0) for row in group),
        }
        for column in ERROR_COLUMNS:
            values = np.array([row[column] for row in caught], dtype=float)
            values = values[np.isfinite(values)]
            entry[column] = {
                "median": float(np.median(values)) if values.size else math.nan,
                "p95": float(np.percentile(values, 95)) if values.size else math.nan,
            }
        bounces = np.array([row["bounces"] for row in reachable], dtype=float)
        entry["bounces"] = {
            "median": float(np.median(bounces)) if bounces.size else math.nan,
            "p05": float(np.percentile(bounces, 5)) if bounces.size else math.nan,
            "at_cap": int(np.sum(bounces >= entry["max_bounces"])),
        }
        speed = np.array([row["ticks_per_second"] for row in group], dtype=float)
        entry["ticks_per_second_median"] = float(np.median(speed))
        out[config] = entry
    return out


def markdown_table(summary: dict[str, dict[str, Any]], gravity: float) -> str:
    """The summary as one markdown table."""
    lines = [
        f"Random throws at g = {gravity:g} m/s^2. Success: x-y speed after the first impact "
        f"< {SUCCESS_XY_SPEED} m/s, over reachable throws (95% Wilson interval). Errors: median "
        "/ 95th percentile over reachable, caught throws. Bounces: consecutive paddle bounces "
        "(median / 5th percentile), counted only where max bounces > 1.",
        "",
        "| configuration | throws | reachable | caught | success | 95% CI | x-y speed (m/s) "
        "| position error (m) | closed-chain error | joint-limit violation (rad) | cond. mean "
        "| bounces (max) | ticks/s |",
        "| --- | ---: | ---: | ---: | ---: | --- | --- | --- | --- | --- | --- | --- | ---: |",
    ]
    for config, e in summary.items():
        low, high = e["success_ci95"]
        bounces = (
            f"{e['bounces']['median']:.0f} / {e['bounces']['p05']:.0f} ({e['max_bounces']})"
            if e["max_bounces"] > 1
            else "n/a"
        )
        lines.append(
            f"| {config} | {e['throws']} | {e['reachable']} | {e['caught']} "
            f"| {100 * e['success_rate']:.1f}% | [{100 * low:.1f}, {100 * high:.1f}]% "
            + " ".join(
                f"| {_g(e[c]['median'])} / {_g(e[c]['p95'])}"
                for c in (
                    "xy_speed_after",
                    "position_error",
                    "closed_chain_error_max",
                    "joint_limit_violation_max",
                )
            )
            + f" | {e['condition_mean']['median']:.1f} | {bounces} "
            f"| {e['ticks_per_second_median']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def _g(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.2e}"


def rows_to_csv(rows: Sequence[dict[str, Any]]) -> bytes:
    """Every row, one CSV line each (columns of the first row)."""
    buffer = io.StringIO()
    if rows:
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    return buffer.getvalue().encode()


def _parse(value: str) -> Any:
    if value in ("True", "False"):
        return value == "True"
    if value in ("", "None"):
        return None
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


def read_rows(path: Path) -> list[dict[str, Any]]:
    """Rows back from a ``rows.csv`` (types restored)."""
    with path.open(newline="") as stream:
        return [{k: _parse(v) for k, v in row.items()} for row in csv.DictReader(stream)]


def _job_key(row: dict[str, Any]) -> tuple[Any, ...]:
    return (row["config"], int(row["seed"]), float(row["gravity"]), row["max_bounces"])


def plot_cdfs(rows: Sequence[dict[str, Any]], out: Path, gravity: float) -> list[Path]:
    """CDFs of the x-y speed and the position error at the first impact, one curve per
    configuration (reachable, caught throws)."""
    from matplotlib.figure import Figure

    paths = []
    for column, label in (
        ("xy_speed_after", "x-y speed after the first impact (m/s)"),
        ("position_error", "paddle position error at the first impact (m)"),
    ):
        figure = Figure(figsize=(8, 4.5))
        axis = figure.subplots()
        for config in dict.fromkeys(row["config"] for row in rows):
            values = np.sort(
                [
                    row[column]
                    for row in rows
                    if row["config"] == config and row["reachable"] and row["caught"]
                ]
            )
            values = values[np.isfinite(values)]
            if values.size:
                floor = np.maximum(values, 1e-12)
                axis.step(floor, np.arange(1, values.size + 1) / values.size, where="post",
                          label=config)  # fmt: skip
        if column == "xy_speed_after":
            axis.axvline(SUCCESS_XY_SPEED, color="k", linestyle=":", label="success threshold")
        axis.set_xscale("log")
        axis.set_xlabel(label)
        axis.set_ylabel("fraction of caught reachable throws")
        axis.set_title(f"CDF, g = {gravity:g}")
        axis.grid(alpha=0.3, which="both")
        axis.legend(fontsize=7)
        figure.tight_layout()
        path = out / f"cdf_{column}.png"
        buffer = io.BytesIO()
        figure.savefig(buffer, dpi=110, format="png")
        paths.append(write_bytes_atomically(path, buffer.getvalue()))
    return paths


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
    csv_path = out / "rows.csv"
    done: dict[tuple[Any, ...], dict[str, Any]] = {}
    if resume and csv_path.exists():
        done = {_job_key(row): row for row in read_rows(csv_path)}
    keys = [
        (job.config_name, job.seed, float(job.gravity), job.max_bounces) for job in jobs
    ]  # fmt: skip
    todo = [job for job, key in zip(jobs, keys, strict=True) if key not in done]
    last_write = started = time.monotonic()

    def ordered() -> list[dict[str, Any]]:
        return [done[key] for key in keys if key in done]

    def on_row(_: int, row: dict[str, Any]) -> None:
        nonlocal last_write
        done[_job_key(row)] = row
        if time_budget is not None and time.monotonic() - started > time_budget:
            raise BudgetExceededError
        if time.monotonic() - last_write > CHECKPOINT_PERIOD:
            write_bytes_atomically(csv_path, rows_to_csv(ordered()))
            last_write = time.monotonic()

    if todo:
        with open_executor(workers, dask_address) as executor:
            try:
                run_jobs(todo, executor, progress, on_row, description=f"sweep -> {out}")
            except BudgetExceededError:
                print(f"time budget of {time_budget} s reached: {len(done)} rows kept",
                      file=sys.stderr)  # fmt: skip
            finally:
                write_bytes_atomically(csv_path, rows_to_csv(ordered()))
    return ordered()


def write_outputs(rows: Sequence[dict[str, Any]], out: Path, gravity: float) -> dict[str, Any]:
    """``summary.json``, ``summary.md`` and the CDF plots from the rows."""
    summary = summarise(rows)
    table = markdown_table(summary, gravity)
    save_json(out / "summary.json", {"gravity": gravity, "configurations": summary})
    write_bytes_atomically(out / "summary.md", table.encode())
    plot_cdfs(rows, out, gravity)
    return summary


def complete_seeds(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Only the throws that every configuration finished (an interrupted sweep stays paired)."""
    configs = set(row["config"] for row in rows)
    per_seed: dict[int, set[str]] = {}
    for row in rows:
        per_seed.setdefault(int(row["seed"]), set()).add(row["config"])
    return [row for row in rows if per_seed[int(row["seed"])] == configs]


def comparable(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows without the timing columns (what must not depend on the executor)."""
    return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in rows]


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.monte_carlo", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--throws", type=int, default=200, help="throws per configuration")
    parser.add_argument("--gravity", type=float, default=1.0, help="m/s^2 (real: 9.81)")
    parser.add_argument("--solvers", nargs="+", default=["qp", "nullspace"], choices=SETTER_SOLVERS)
    parser.add_argument("--duration", type=float, default=30.0, help="longest episode (s)")
    parser.add_argument("--max-bounces", type=int, default=5, help="end a counted episode here")
    parser.add_argument("--bounces-for", choices=("headline", "all"), default="headline")
    parser.add_argument("--seed-offset", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("results/monte_carlo"))
    parser.add_argument("--workers", type=int, default=None, help="local processes (cores)")
    parser.add_argument("--dask", metavar="ADDRESS", help="run on this Dask scheduler instead")
    parser.add_argument("--resume", action="store_true", help="keep finished rows of rows.csv")
    parser.add_argument("--time-budget", type=float, help="stop waiting after this many s")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument(
        "--summary-only", action="store_true", help="summarise the rows.csv in --out, run nothing"
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    args = build_parser().parse_args(argv)
    if args.throws < 1 or args.max_bounces < 1 or args.gravity <= 0 or args.duration <= 0:
        print("monte_carlo: error: --throws, --max-bounces, --gravity, --duration must be > 0",
              file=sys.stderr)  # fmt: skip
        return 2
    jobs = build_jobs(
        args.throws, args.gravity, args.solvers, args.duration, args.max_bounces,
        args.bounces_for, args.seed_offset,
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
