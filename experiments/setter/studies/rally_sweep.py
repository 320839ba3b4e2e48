"""The rally study's jobs and rows (issue 14): one seeded random throw at one sensing level.

A :class:`RallyJob` is plain, picklable data (a :class:`~experiments.setter.studies.sweep.Job`):
:func:`~experiments.setter.studies.sweep.run_job` runs it in whichever process receives it (a local pool
or Dask) and returns one flat row.
The per-impact apex errors travel in the row as space-separated numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from experiments.mujoco.signals import make_simulator, signal_summary
from experiments.setter.act.setter import SetterSettings
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import make_throw
from experiments.setter.plan.set_plan import SetGoal
from experiments.setter.rally_episode import RallyOptions, start_rally_episode
from experiments.setter.sense.sensing import CameraSettings
from experiments.setter.stats import TABLE_TOP

from .sweep import SetterModels

#: Sensing levels of the study: exact ball state, then a camera with this noise (m).
EXACT = "exact"


@dataclass(frozen=True)
class RallyJob:
    """One rally episode: the throw (seed), the world, the set goal and the sensing.

    ``noise`` None: exact ball state (no camera); else the camera's noise (m) at ``rate`` Hz and
    ``latency`` s. The camera's noise is seeded by ``seed`` too.
    """

    seed: int = 0
    noise: float | None = None
    gravity: float = 9.81
    restitution: float = 0.8
    height: float = 0.6
    rate: float = 100.0
    latency: float = 0.01
    duration: float = 15.0
    limits: str = "panda"
    sim: str = "kinematic"

    @property
    def level(self) -> str:
        """``exact`` or the noise in mm, e.g. ``3mm``."""
        return EXACT if self.noise is None else f"{1e3 * self.noise:g}mm"

    @property
    def min_sets(self) -> int:
        """Impacts that count as having kept the rally for the whole episode (one a second)."""
        return int(self.duration)

    @property
    def key(self) -> tuple[str, int, float]:
        """What names the job's row in a checkpointed run (:func:`key_of_row`): a resumed study
        of another duration reruns its rows."""
        return self.level, self.seed, float(self.duration)

    def run(self, models: SetterModels) -> dict[str, Any]:
        """Run the episode in this process; its row."""
        return run_rally_job(self, models)


def key_of_row(row: dict[str, Any]) -> tuple[str, int, float]:
    """The :attr:`RallyJob.key` of a row."""
    return str(row["level"]), int(row["seed"]), float(row["duration"])


def _numbers(values: list[float]) -> str:
    return " ".join(f"{value:.6g}" for value in values)


def run_rally_job(job: RallyJob, models: SetterModels, observer: Any = None) -> dict[str, Any]:
    """Run one job in this process with ``models`` and return its row (``observer``: called
    every tick, e.g. the replay's scene)."""
    camera = None if job.noise is None else CameraSettings(job.noise, job.rate, job.latency)
    settings = SetterSettings(limits=job.limits)
    ball_world = BallWorld(gravity=job.gravity, restitution=job.restitution)
    robot = models.robot
    log = start_rally_episode(
        robot,
        make_throw("random", job.gravity, job.seed),
        RallyOptions(SetGoal(height=job.height), camera, job.seed),
        settings,
        ball_world,
        job.duration,
        observer,
        stop_below=TABLE_TOP,
        record_conditions=False,
        simulator=make_simulator(job.sim, robot, ball_world, settings.dt),
        collision_model=models.collision_model,
    ).finish()
    summary = log.summary()
    physics = signal_summary(log.arrays, log.impacts)
    sets = [impact for impact in summary["impacts"] if impact.get("apex_target") is not None]
    reachable = bool(summary["plans"]) and bool(summary["plans"][0]["reachable"])
    return {
        "level": job.level,
        **asdict(job),
        "reachable": reachable,
        "caught": summary["caught"],
        "impacts": summary["bounces"],
        "consecutive_sets": summary["consecutive_sets"],
        "kept": summary["consecutive_sets"] >= job.min_sets and summary["reflex"] is None,
        "reflex": summary["reflex"] is not None,
        "longest_in_band": summary["longest_in_band"],
        "apex_height_errors": _numbers([i["apex_height_error"] for i in sets]),
        "apex_xy_errors": _numbers([i["apex_xy_error"] for i in sets]),
        "measured_apex_height_errors": _numbers(
            [math.nan if v is None else v for v in summary["measured_apex_height_errors"]]
        ),
        "revisions": summary["revisions"],
        "executable": summary["executable"],
        "acceleration_ratio_max": summary["acceleration_ratio_max"],
        "jerk_ratio_max": summary["jerk_ratio_max"],
        "closed_chain_error_max": summary["closed_chain_error_max"],
        **_physics_columns(physics),
        "sim_time": log.ticks * log.settings.dt,
        "wall_time": log.wall_time,
    }


def _physics_columns(physics: dict[str, Any]) -> dict[str, Any]:
    """The MuJoCo statistics of a row (NaN for a kinematic run)."""
    if physics["torque_ratio_max"] is None:  # a kinematic run: every physics key None
        return dict.fromkeys(PHYSICS_COLUMNS, math.nan)
    return {
        "torque_ratio_max": physics["torque_ratio_max"],
        "torque_demand_ratio_max": physics["torque_demand_ratio_max"],
        "tracking_error_max": physics["tracking_error"]["max"],
        "weld_force_p95": physics["weld_force"]["p95"],
        "weld_force_max": physics["weld_force"]["max"],
        "weld_torque_p95": physics["weld_torque"]["p95"],
        "contact_duration_max": physics["contact_duration"]["max"],
        "contact_depth_max": physics["contact_depth"]["max"],
        "extra_physics_steps": physics["extra_physics_steps"],
        "coarse_contact_steps": physics["coarse_contact_steps"],
    }


#: The MuJoCo columns of a row.
PHYSICS_COLUMNS = (
    "torque_ratio_max", "torque_demand_ratio_max", "tracking_error_max", "weld_force_p95",
    "weld_force_max", "weld_torque_p95", "contact_duration_max", "contact_depth_max",
    "extra_physics_steps", "coarse_contact_steps",
)  # fmt: skip


def finite_column(rows: Sequence[dict[str, Any]], column: str) -> list[float]:
    """The finite numbers of ``column`` over ``rows`` (a kinematic row's NaN left out)."""
    values = [float(row[column]) for row in rows if row.get(column) is not None]
    return [value for value in values if math.isfinite(value)]


def physics_statistics(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The MuJoCo columns over ``rows``: the largest torque ratios (|tau| / tau_max, after and
    before the clamp), servo tracking error (rad), weld force (N, the per-episode p95's median
    and max, the largest) and weld torque (N.m, the largest per-episode p95); None without a
    MuJoCo row (a kinematic run)."""

    def top(values: list[float], fn: Any = np.max) -> float | None:
        return float(fn(values)) if values else None

    weld_p95 = finite_column(rows, "weld_force_p95")
    return {
        "torque_ratio_max": top(finite_column(rows, "torque_ratio_max")),
        "torque_demand_ratio_max": top(finite_column(rows, "torque_demand_ratio_max")),
        "tracking_error_max": top(finite_column(rows, "tracking_error_max")),
        "weld_force_p95": {"median": top(weld_p95, np.median), "max": top(weld_p95)},
        "weld_force_max": top(finite_column(rows, "weld_force_max")),
        "weld_torque_p95_max": top(finite_column(rows, "weld_torque_p95")),
    }


def errors_of(row: dict[str, Any], column: str) -> list[float]:
    """The per-impact numbers of ``column`` (``apex_height_errors`` or ``apex_xy_errors``)."""
    text = row.get(column)
    if text is None or (isinstance(text, float) and math.isnan(text)):
        return []
    return [float(value) for value in str(text).split()]
