"""A resumable run of many episode jobs: rows checkpointed to a CSV file, on a process pool or a
Dask cluster, within an optional time budget (the Monte Carlo sweep and the rally study)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .storage import write_bytes_atomically
from .sweep import open_executor, run_job, run_jobs
from .sweep_results import read_rows, rows_to_csv

#: How often (s) a checkpointed run rewrites its rows file.
CHECKPOINT_PERIOD = 20.0


class BudgetExceededError(Exception):
    """The run's time budget is spent: no further row is waited for."""


@dataclass(frozen=True)
class CheckpointOptions:
    """How :func:`run_checkpointed` runs: ``workers`` processes (or the Dask cluster at
    ``dask_address``), resuming or not, a progress bar, an optional time budget (s)."""

    workers: int | None = None
    dask_address: str | None = None
    resume: bool = False
    progress: bool = True
    time_budget: float | None = None
    description: str = "episodes"


def run_checkpointed(
    jobs: Sequence[Any],
    keys: Sequence[Hashable],
    key_of_row: Callable[[dict[str, Any]], Hashable],
    csv_path: Path,
    options: CheckpointOptions,
    function: Callable[[Any], dict[str, Any]] = run_job,
) -> list[dict[str, Any]]:
    """Run (or finish) ``jobs`` (``keys[i]`` names job i; ``key_of_row`` names a row's job),
    checkpointing the rows to ``csv_path`` atomically; returns every finished row in the order
    of the jobs. With ``options.resume`` the rows already in ``csv_path`` are kept and their
    jobs skipped; after ``options.time_budget`` seconds no further row is waited for."""
    done: dict[Hashable, dict[str, Any]] = {}
    if options.resume and csv_path.exists():
        done = {key_of_row(row): row for row in read_rows(csv_path)}
    todo = [job for job, key in zip(jobs, keys, strict=True) if key not in done]
    last_write = started = time.monotonic()

    def ordered() -> list[dict[str, Any]]:
        return [done[key] for key in keys if key in done]

    def on_row(_: int, row: dict[str, Any]) -> None:
        nonlocal last_write
        done[key_of_row(row)] = row
        budget = options.time_budget
        if budget is not None and time.monotonic() - started > budget:
            raise BudgetExceededError
        if time.monotonic() - last_write > CHECKPOINT_PERIOD:
            write_bytes_atomically(csv_path, rows_to_csv(ordered()))
            last_write = time.monotonic()

    if todo:
        with open_executor(options.workers, options.dask_address) as executor:
            try:
                run_jobs(todo, executor, options.progress, on_row, options.description, function)
            except BudgetExceededError:
                print(f"time budget of {options.time_budget} s reached: {len(done)} rows kept",
                      file=sys.stderr)  # fmt: skip
            finally:
                write_bytes_atomically(csv_path, rows_to_csv(ordered()))
    return ordered()
