"""The one sweep module: many episodes as jobs on a local process pool or Dask, resumable, and the
statistics every study shares (the Monte Carlo sweep, the rally study, the soak, the report's
scans).

A job is plain, picklable data with a ``run(models)`` method (:class:`Job`): :func:`run_job` runs
it in whichever process receives it, with that process's :func:`setter_models` (loaded once per
process, so once per worker), and returns one flat row (a dict of numbers and strings). The rows
depend only on the jobs, never on the executor or the order of completion: :func:`run_jobs`
returns them in the order of the jobs; :func:`run_checkpointed` writes them to a CSV file as they
come (``resume`` skips the rows already there) within an optional time budget. Only the timing
columns (:data:`TIMING_COLUMNS`) differ from run to run.

Statistics: :func:`wilson_interval` / :func:`rate` (a proportion and its 95% interval),
:func:`quantiles`, :func:`run_length` (consecutive impacts before the ball falls), :func:`groups`
and :func:`table` (a markdown table).
"""

from __future__ import annotations

import contextlib
import csv
import functools
import io
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Hashable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from .errors import CheckpointError
from .storage import write_bytes_atomically

if TYPE_CHECKING:
    import pinocchio as pin

    from robots import DualPanda

#: Height of the table top (m): a ball below it after an impact has ended its run of bounces.
TABLE_TOP = 1.0
#: Columns that measure the machine, not the experiment.
TIMING_COLUMNS = ("wall_time", "ticks_per_second", "tick_time_median")
#: How often (s) a checkpointed run rewrites its rows file.
CHECKPOINT_PERIOD = 20.0

Row = dict[str, Any]


@dataclass(frozen=True)
class SetterModels:
    """What every episode of a process shares, read only: the dual Panda and the setter's convex
    collision model (:func:`robots.setter_collision_model`)."""

    robot: DualPanda
    collision_model: pin.GeometryModel


@functools.cache
def setter_models(paddle_radius: float = 0.15) -> SetterModels:
    """The models of a process, loaded on the first call (~2 s: the Panda's URDF and meshes and
    the home configuration) and cached (``functools.cache``) for the process's life: the loader
    is pure and nothing mutates the models (an episode builds its own configuration, data and
    copies of the geometry), so each worker of a sweep loads them for its first job only."""
    from robots import load_dual_panda, setter_collision_model

    robot = load_dual_panda(paddle_radius=paddle_radius)
    return SetterModels(robot, setter_collision_model(robot))


def get_robot(paddle_radius: float = 0.15) -> DualPanda:
    """The dual Panda of :func:`setter_models`."""
    return setter_models(paddle_radius).robot


class Job(Protocol):
    """One episode to run: plain, picklable data."""

    def run(self, models: SetterModels) -> Row:
        """Run the episode in this process with ``models``; its flat row."""
        ...


def run_job(job: Job) -> Row:
    """Run one job in this process (with the process's :func:`setter_models`); its row."""
    return job.run(setter_models())


@contextlib.contextmanager
def open_executor(
    workers: int | None = None, dask_address: str | None = None
) -> Iterator[Executor]:
    """A process pool sized to the cores (or ``workers``), or an executor on the Dask cluster at
    ``dask_address`` (``pip install .[cluster]``)."""
    if dask_address:
        try:
            from distributed import Client
        except ImportError as error:  # pragma: no cover - depends on the extra
            raise RuntimeError(
                "--dask needs dask.distributed: pip install -e '.[cluster]'"
            ) from error
        with Client(dask_address) as client:
            yield client.get_executor(pure=False)
        return
    import multiprocessing

    count = workers or os.cpu_count() or 1
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(
        count, mp_context=context, initializer=_leave_signals_to_parent
    ) as pool:
        try:
            yield pool
        except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the running jobs are dropped
            pool.shutdown(wait=False, cancel_futures=True)
            for child in multiprocessing.active_children():
                child.terminate()
            raise
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)  # the running jobs still finish
            raise


def _leave_signals_to_parent() -> None:
    """A worker's start: Ctrl-C (sent to the terminal's whole process group) is the parent's to
    handle; the parent ends the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[list[int]]:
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


def run_jobs(
    jobs: Sequence[Any],
    executor: Executor,
    progress: bool = True,
    on_row: Callable[[int, Row], None] | None = None,
    description: str = "episodes",
    function: Callable[[Any], Row] = run_job,
) -> list[Row]:
    """Run every job on ``executor``; rows in the order of ``jobs``. ``on_row(index, row)`` is
    called as each finishes (e.g. to checkpoint). A tqdm bar shows progress."""
    from tqdm import tqdm

    futures: dict[Future[Row], int] = {
        executor.submit(function, job): index for index, job in enumerate(jobs)
    }
    rows: list[Row | None] = [None] * len(jobs)
    with tqdm(total=len(jobs), desc=description, disable=not progress, smoothing=0.05) as bar:
        for future in as_completed(futures):
            index = futures[future]
            rows[index] = future.result()
            if on_row is not None:
                on_row(index, rows[index])  # type: ignore[arg-type]
            bar.update()
    return [row for row in rows if row is not None]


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
        with _terminate_as_interrupt() as came:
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


def comparable(rows: Sequence[Row]) -> list[Row]:
    """Rows without the timing columns (what must not depend on the executor)."""
    return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in rows]


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion (NaN when there are no trials)."""
    if trials == 0:
        return math.nan, math.nan
    p = successes / trials
    denominator = 1 + z * z / trials
    center = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    return max(0.0, center - half), min(1.0, center + half)


def rate(successes: int, trials: int) -> dict[str, Any]:
    """``count``, ``rate`` (NaN without trials) and its 95% Wilson interval ``ci95``."""
    return {
        "count": successes,
        "rate": successes / trials if trials else math.nan,
        "ci95": list(wilson_interval(successes, trials)),
    }


#: The statistics :func:`quantiles` knows, by name.
_STATISTICS: dict[str, Callable[[np.ndarray], float]] = {
    "median": lambda a: float(np.median(a)),
    "p05": lambda a: float(np.percentile(a, 5)),
    "p95": lambda a: float(np.percentile(a, 95)),
    "min": lambda a: float(np.min(a)),
    "max": lambda a: float(np.max(a)),
}


def quantiles(
    values: Sequence[float] | np.ndarray,
    names: Sequence[str] = ("median", "p95"),
    empty: float | None = math.nan,
) -> dict[str, float | None]:
    """The named statistics of ``values`` (any of median, p05, p95, min, max), each ``empty``
    when there are no values."""
    array = np.asarray(values, dtype=float)
    return {name: _STATISTICS[name](array) if array.size else empty for name in names}


def run_length(
    impacts: Sequence[dict[str, Any]],
    t: np.ndarray,
    height: np.ndarray,
    floor: float = TABLE_TOP,
    counts: Callable[[dict[str, Any]], bool] | None = None,
) -> int:
    """Consecutive impacts from the first one: those before the ball first falls below ``floor``
    (m) after the first impact, up to the first that ``counts`` refuses (e.g. a set without a
    plan). ``t`` (T,) and ``height`` (T,) are the logged times (s) and ball heights (m)."""
    if not impacts:
        return 0
    below = np.nonzero((t > float(impacts[0]["t"])) & (height < floor))[0]
    end = float(t[below[0]]) if below.size else math.inf
    length = 0
    for impact in impacts:
        if float(impact["t"]) >= end or (counts is not None and not counts(impact)):
            break
        length += 1
    return length


def groups(rows: Sequence[Row], column: str) -> dict[str, list[Row]]:
    """The rows by their value of ``column`` (as text), in the order first seen."""
    out: dict[str, list[Row]] = {}
    for row in rows:
        out.setdefault(str(row[column]), []).append(row)
    return out


def table(caption: str, header: Sequence[tuple[str, str]], lines: Sequence[Sequence[str]]) -> str:
    """A markdown table under ``caption``: ``header`` is (title, alignment) per column, the
    alignment ``---`` (left) or ``---:`` (right)."""
    out = [caption, "", "| " + " | ".join(title for title, _ in header) + " |"]
    out.append("| " + " | ".join(align for _, align in header) + " |")
    out.extend("| " + " | ".join(cells) + " |" for cells in lines)
    return "\n".join(out) + "\n"
