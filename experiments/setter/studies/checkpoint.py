"""A study's rows checkpointed to ``rows.csv`` as they come, read back, resumed, interrupted.

:func:`run_checkpointed` runs a study's jobs (:mod:`experiments.setter.studies.sweep`'s executors) and
writes the finished rows atomically every :data:`CHECKPOINT_PERIOD` s and at the end;
``resume`` skips the rows already there; SIGINT or SIGTERM ends the run with the finished rows
kept. :func:`read_rows` reads a rows file back, naming the file and its line when it is corrupt
(:class:`~experiments.setter.errors.CheckpointError`).
"""

from __future__ import annotations

import contextlib
import csv
import io
import signal
import sys
import threading
import time
from collections.abc import Callable, Hashable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from experiments.setter.errors import CheckpointError
from experiments.setter.record.storage import write_bytes_atomically

from .sweep import Row, open_executor, run_job, run_jobs

#: How often (s) a checkpointed run rewrites its rows file.
CHECKPOINT_PERIOD = 20.0


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[list[int]]:
    """While a study waits for rows, SIGTERM raises ``KeyboardInterrupt`` as SIGINT does; the
    list yielded holds the signal that came (in the main thread only: elsewhere, nothing)."""
    came: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield came
        return

    def interrupt(number: int, frame: object) -> None:
        came.append(number)
        raise KeyboardInterrupt

    previous = {
        number: signal.signal(number, interrupt) for number in (signal.SIGINT, signal.SIGTERM)
    }
    try:
        yield came
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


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
    key_of_row: Callable[[Row], Hashable],
    csv_path: Path,
    options: CheckpointOptions,
    function: Callable[[Any], Row] = run_job,
) -> list[Row]:
    """Run (or finish) ``jobs`` (``keys[i]`` names job i; ``key_of_row`` names a row's job),
    checkpointing the rows to ``csv_path`` atomically; returns every finished row in the order
    of the jobs. With ``options.resume`` the rows already in ``csv_path`` are kept and their
    jobs skipped; after ``options.time_budget`` seconds no further row is waited for.

    SIGINT or SIGTERM (in the main thread) ends the run: the finished rows are written, the
    running jobs dropped (the local workers ended), one line goes to stderr and the process
    exits with 128 + the signal's number (``SystemExit``); ``--resume`` goes on from there."""
    done: dict[Hashable, Row] = {}
    if options.resume and csv_path.exists():
        done = {key_of_row(row): row for row in read_rows(csv_path, key_of_row)}
    todo = [job for job, key in zip(jobs, keys, strict=True) if key not in done]
    last_write = started = time.monotonic()

    def ordered() -> list[Row]:
        return [done[key] for key in keys if key in done]

    def on_row(_: int, row: Row) -> None:
        nonlocal last_write
        done[key_of_row(row)] = row
        budget = options.time_budget
        if budget is not None and time.monotonic() - started > budget:
            raise BudgetExceededError
        if time.monotonic() - last_write > CHECKPOINT_PERIOD:
            write_bytes_atomically(csv_path, rows_to_csv(ordered()))
            last_write = time.monotonic()

    if todo:
        with terminate_as_interrupt() as came:
            try:
                with open_executor(options.workers, options.dask_address) as executor:
                    try:
                        run_jobs(todo, executor, options.progress, on_row, options.description,
                                 function)  # fmt: skip
                    except BudgetExceededError:
                        print(f"time budget of {options.time_budget} s reached: {len(done)} "
                              "rows kept", file=sys.stderr)  # fmt: skip
                    finally:
                        write_bytes_atomically(csv_path, rows_to_csv(ordered()))
            except KeyboardInterrupt:  # the study's ending: one line, status 128 + N
                number = came[0] if came else signal.SIGINT
                print(f"interrupted by {signal.Signals(number).name}: {len(done)} finished rows "
                      f"kept in {csv_path}; --resume runs the other {len(keys) - len(done)}",
                      file=sys.stderr, flush=True)  # fmt: skip
                raise SystemExit(128 + int(number)) from None
    return ordered()


def rows_to_csv(rows: Sequence[Row]) -> bytes:
    """Every row, one CSV line each (columns of the first row)."""
    buffer = io.StringIO()
    if rows:
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    return buffer.getvalue().encode()


def _parse(value: str) -> Any:
    """One CSV field back to a bool, None, int, float or (else) the string itself."""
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


def read_rows(path: Path, key_of_row: Callable[[Row], Hashable] | None = None) -> list[Row]:
    """Rows back from a ``rows.csv`` (types restored).

    Raises :class:`~experiments.setter.errors.CheckpointError`, naming the file and its line, if
    a line does not have one field per column (a file cut short, or written by something else),
    or if ``key_of_row`` (a study's row key) cannot read a row.
    """
    rows = []
    try:
        with path.open(newline="") as stream:
            reader = csv.DictReader(stream)
            for row in reader:
                where = f"{path}, line {reader.line_num}"
                if None in row or None in row.values():  # extra fields, or missing ones
                    fields = sum(v is not None for k, v in row.items() if k is not None)
                    fields += len(row.get(None) or ())
                    raise CheckpointError(
                        f"{where}: {fields} fields for "
                        f"{len(reader.fieldnames or ())} columns; delete the file or that line"
                    )
                parsed = {k: _parse(v) for k, v in row.items()}
                if key_of_row is not None:
                    try:
                        key_of_row(parsed)
                    except (KeyError, TypeError, ValueError) as error:
                        raise CheckpointError(
                            f"{where}: not a row of this study ({type(error).__name__}: "
                            f"{error}); delete the file or that line"
                        ) from None
                rows.append(parsed)
    except (UnicodeDecodeError, csv.Error) as error:
        raise CheckpointError(f"{path} is not a rows file ({error}); delete it") from None
    return rows
