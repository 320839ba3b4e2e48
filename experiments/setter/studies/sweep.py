"""The one sweep module: many episodes as jobs on a local process pool or Dask, resumable (the
Monte Carlo sweep, the rally study, the soak, the report's scans; their statistics are
:mod:`experiments.setter.stats`).

A job is plain, picklable data with a ``run(models)`` method (:class:`Job`): :func:`run_job` runs
it in whichever process receives it, with that process's :func:`setter_models` (loaded once per
process, so once per worker), and returns one flat row (a dict of numbers and strings). The rows
depend only on the jobs, never on the executor or the order of completion: :func:`run_jobs`
returns them in the order of the jobs; :func:`~experiments.setter.studies.checkpoint.run_checkpointed`
writes them to a CSV file as they come (``resume`` skips the rows already there) within an
optional time budget. Only the timing columns (:data:`TIMING_COLUMNS`) differ from run to run.
"""

from __future__ import annotations

import contextlib
import functools
import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any, Protocol

import pinocchio as pin
from tqdm import tqdm

from robots import DualPanda, load_dual_panda, setter_collision_model

#: Columns that measure the machine, not the experiment.
TIMING_COLUMNS = ("wall_time", "ticks_per_second", "tick_time_median")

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


def comparable(rows: Sequence[Row]) -> list[Row]:
    """Rows without the timing columns (what must not depend on the executor)."""
    return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in rows]
