"""Many episodes through a ``concurrent.futures``-style executor: a local process pool or Dask.

An :class:`EpisodeJob` is plain, picklable data (a throw by scenario and seed, the settings, the
stop rules); :func:`run_job` runs it in whichever process receives it and returns one flat row
(a dict of numbers and strings). The rows depend only on the jobs, never on the executor or the
order of completion: :func:`run_jobs` returns them in the order of the jobs. Only the timing
columns (:data:`TIMING_COLUMNS`) differ from run to run.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

#: Height of the table top (m): a ball below it after an impact has ended its run of bounces.
TABLE_TOP = 1.0
#: Columns that measure the machine, not the experiment.
TIMING_COLUMNS = ("wall_time", "ticks_per_second", "tick_time_median")

_ROBOTS: dict[float, Any] = {}


def get_robot(paddle_radius: float = 0.15) -> Any:
    """The dual Panda, loaded once per process (the home configuration takes ~1 s)."""
    if paddle_radius not in _ROBOTS:
        from robots import load_dual_panda

        _ROBOTS[paddle_radius] = load_dual_panda(paddle_radius=paddle_radius)
    return _ROBOTS[paddle_radius]


@dataclass(frozen=True)
class EpisodeJob:
    """One episode to run: the throw, the setter's settings, the duration and stop rules.

    ``max_bounces`` ends the episode on that paddle impact (1: the first impact only);
    ``stop_below`` ends it when the ball falls below that height (default: the table top), so
    ``bounces`` counts the consecutive bounces from the throw.
    """

    scenario: str = "random"
    seed: int = 0
    gravity: float = 1.0
    ordering: str = "normal-first"
    posture: bool = True
    solver: str = "qp"
    duration: float = 30.0
    max_bounces: int | None = 1
    stop_below: float | None = TABLE_TOP
    record_conditions: bool = True
    attempt_unreachable: bool = False
    limits: str = "panda"

    @property
    def config_name(self) -> str:
        """``ordering/posture-on|off/solver``."""
        return f"{self.ordering}/posture-{'on' if self.posture else 'off'}/{self.solver}"


def consecutive_bounces(log: Any, floor: float = TABLE_TOP) -> int:
    """Paddle impacts before the ball first falls below ``floor`` after the first impact."""
    if not log.impacts:
        return 0
    t = log.arrays["t"]
    z = log.arrays["ball_position"][:, 2]
    first = float(log.impacts[0]["t"])
    below = np.nonzero((t > first) & (z < floor))[0]
    end = float(t[below[0]]) if below.size else math.inf
    return sum(1 for impact in log.impacts if float(impact["t"]) < end)


def summary_row(job: EpisodeJob, log: Any) -> dict[str, Any]:
    """The flat row of one episode (see the Monte Carlo README section for each column)."""
    summary = log.summary()
    first = summary["impacts"][0] if summary["impacts"] else None
    sim_time = log.ticks * log.settings.dt
    row: dict[str, Any] = {
        "config": job.config_name,
        **asdict(job),
        "p0": " ".join(f"{v:.6f}" for v in log.throw.p0),
        "v0": " ".join(f"{v:.6f}" for v in log.throw.v0),
        "reachable": summary["reachable"],
        "caught": summary["caught"],
        "impact_time": math.nan if first is None else first["t"],
        "xy_speed_after": math.nan if first is None else first["xy_speed_after"],
        "position_error": math.nan if first is None else first["position_error"],
        "normal_error": math.nan if first is None else first.get("normal_error", math.nan),
        "bounces": consecutive_bounces(log),
        "in_time": bool(summary["plans"]) and bool(summary["plans"][0].get("in_time", False)),
        "executable": summary["executable"],
        "velocity_ratio_max": summary["velocity_ratio_max"],
        "acceleration_ratio_max": summary["acceleration_ratio_max"],
        "jerk_ratio_max": summary["jerk_ratio_max"],
        "command_violations": summary["command_violations"],
        "braking_ticks": summary["braking_ticks"],
        "braking_chain_error_max": summary["braking_chain_error_max"],
        "closed_chain_error_max": summary["closed_chain_error_max"],
        "joint_limit_violation_max": summary["joint_limit_violation_max"],
        "condition_mean": _nan(summary["condition_number"]["mean"]),
        "condition_std": _nan(summary["condition_number"]["std"]),
        "unsolved_ticks": summary["unsolved_ticks"],
        "ticks": log.ticks,
        "sim_time": sim_time,
        "wall_time": log.wall_time,
        "ticks_per_second": log.ticks / log.wall_time if log.wall_time > 0 else math.nan,
        "tick_time_median": summary["tick_time_median"],
    }
    return row


def _nan(value: float | None) -> float:
    return math.nan if value is None else float(value)


def run_job(job: EpisodeJob) -> dict[str, Any]:
    """Run one job in this process and return its row (the robot is loaded once per process)."""
    from .ball import BallWorld
    from .episode import run_episode
    from .scenarios import make_throw
    from .setter import SetterSettings

    settings = SetterSettings(
        ordering=job.ordering,
        posture=job.posture,
        solver=job.solver,
        attempt_unreachable=job.attempt_unreachable,
        limits=job.limits,
    )
    log = run_episode(
        get_robot(),
        make_throw(job.scenario, job.gravity, job.seed),
        settings,
        BallWorld(gravity=job.gravity),
        job.duration,
        stop_after_impacts=job.max_bounces,
        stop_below=job.stop_below,
        record_conditions=job.record_conditions,
    )
    return summary_row(job, log)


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
    with ProcessPoolExecutor(count, mp_context=multiprocessing.get_context("spawn")) as pool:
        try:
            yield pool
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)  # the running jobs still finish
            raise


def run_jobs(
    jobs: Sequence[Any],
    executor: Executor,
    progress: bool = True,
    on_row: Callable[[int, dict[str, Any]], None] | None = None,
    description: str = "episodes",
    function: Callable[[Any], dict[str, Any]] = run_job,
) -> list[dict[str, Any]]:
    """Run every job on ``executor``; rows in the order of ``jobs``. ``on_row(index, row)`` is
    called as each finishes (e.g. to checkpoint). A tqdm bar shows progress."""
    from tqdm import tqdm

    futures: dict[Future[dict[str, Any]], int] = {
        executor.submit(function, job): index for index, job in enumerate(jobs)
    }
    rows: list[dict[str, Any] | None] = [None] * len(jobs)
    with tqdm(total=len(jobs), desc=description, disable=not progress, smoothing=0.05) as bar:
        for future in as_completed(futures):
            index = futures[future]
            rows[index] = future.result()
            if on_row is not None:
                on_row(index, rows[index])  # type: ignore[arg-type]
            bar.update()
    return [row for row in rows if row is not None]
