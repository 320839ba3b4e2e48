"""One endurance episode in MuJoCo (issue 29) and its flat row: :class:`EnduranceJob`.

A seeded random throw (``make_throw("random", g, seed)``) set again and again to an apex
``height`` m above each impact, seen by a camera, for ``duration`` s in the MuJoCo world with the
collision reflex on. ``nominal``: the world is the setter's model; ``mismatch``: the world's own
restitution, camera latency and drops and servo stiffness differ (:data:`MISMATCH`). The joints'
armature and damping (Menagerie's) are the world's in both, unknown to the setter.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from experiments.setter.stats import TABLE_TOP
from experiments.setter.studies.sweep import SetterModels

from .options import SimOptions

if TYPE_CHECKING:
    from experiments.setter.rally_episode import RallyLog, RallyRun

#: The conditions: the world's restitution (None: the model's), camera latency (s), share of
#: pictures dropped, servo stiffness scale.
CONDITIONS: dict[str, dict[str, float | None]] = {
    "nominal": {"world_restitution": None, "latency": 0.01, "drop": 0.0, "stiffness_scale": 1.0},
    "mismatch": {"world_restitution": 0.75, "latency": 0.02, "drop": 0.05, "stiffness_scale": 0.8},
}
#: The impact keys the contact's per-impact statistics are read from, when the world reports
#: them (s and m); else the row's contact columns are NaN.
CONTACT_KEYS = {"contact_duration": "contact_duration", "contact_depth": "contact_depth"}
#: Bounces after which the restitution estimate is checked.
ESTIMATE_BOUNCES = 10


@dataclass(frozen=True)
class EnduranceJob:
    """One endurance episode (plain, picklable data; a :class:`~experiments.setter.studies.sweep.Job`)."""

    condition: str = "nominal"
    seed: int = 0
    duration: float = 300.0
    gravity: float = 9.81
    restitution: float = 0.8
    height: float = 0.6
    noise: float = 0.003
    rate: float = 100.0
    #: Where the episode's log is kept (:func:`log_paths`; None: not kept), not in the row.
    log_folder: str | None = None

    @property
    def key(self) -> tuple[str, int, float]:
        """What names the job's row (:func:`key_of_row`)."""
        return self.condition, self.seed, float(self.duration)

    def run(self, models: SetterModels) -> dict[str, Any]:
        """Run the episode in this process; its row."""
        return run_endurance_job(self, models)


def key_of_row(row: dict[str, Any]) -> tuple[str, int, float]:
    """The :attr:`EnduranceJob.key` of a row."""
    return str(row["condition"]), int(row["seed"]), float(row["duration"])


def _numbers(values: list[float]) -> str:
    return " ".join(f"{value:.6g}" for value in values)


def _quantile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def run_endurance_job(job: EnduranceJob, models: SetterModels) -> dict[str, Any]:
    """Run one job in this process with ``models`` and return its row; with a
    ``job.log_folder``, keep the episode's log there (:func:`keep_log`)."""
    log = start_endurance_episode(job, models).finish()
    row = endurance_row(job, log)
    if job.log_folder is not None:
        keep_log(job, log)
    return row


def log_paths(job: EnduranceJob) -> tuple[Path, Path]:
    """Where :func:`keep_log` writes the job's log in ``job.log_folder``: its time series
    (``.npz``) and its summary (``.json``), named by the row's key."""
    stem = f"{job.condition}_seed{job.seed}_{job.duration:g}s"
    folder = Path(job.log_folder or ".")
    return folder / f"{stem}.npz", folder / f"{stem}.json"


def keep_log(job: EnduranceJob, log: RallyLog) -> None:
    """The episode's time series (every column of the log: the weld force, the reflex ratio,
    the tracking errors...) and its summary (impacts, plans, the reflex) in ``job.log_folder``."""
    from experiments.setter.record.storage import save_json, save_log_arrays

    arrays, summary = log_paths(job)
    arrays.parent.mkdir(parents=True, exist_ok=True)
    save_log_arrays(arrays, log)
    save_json(summary, log.summary())


def start_endurance_episode(job: EnduranceJob, models: SetterModels) -> RallyRun:
    """The job's rally episode in MuJoCo, set up and not run (:class:`RallyRun`: run it at
    once with ``finish()``, or in parts)."""
    from experiments.setter.act.setter import SetterSettings
    from experiments.setter.physics.ball import BallWorld
    from experiments.setter.physics.scenarios import make_throw
    from experiments.setter.plan.set_plan import SetGoal
    from experiments.setter.rally_episode import RallyOptions, start_rally_episode
    from experiments.setter.sense.sensing import CameraSettings

    from .signals import make_simulator

    world = CONDITIONS[job.condition]
    camera = CameraSettings(job.noise, job.rate, float(world["latency"] or 0.0),
                            float(world["drop"] or 0.0))  # fmt: skip
    settings = SetterSettings()
    ball_world = BallWorld(gravity=job.gravity, restitution=job.restitution)
    return start_rally_episode(
        models.robot, make_throw("random", job.gravity, job.seed),
        RallyOptions(SetGoal(height=job.height), camera, job.seed), settings, ball_world,
        job.duration, stop_below=TABLE_TOP, record_conditions=False,
        simulator=make_simulator("mujoco", models.robot, ball_world, settings.dt,
                                 sim_options(job)),
        collision_model=models.collision_model,
    )  # fmt: skip


def sim_options(job: EnduranceJob) -> SimOptions:
    """The MuJoCo world's own values in the job's condition (the reflex on)."""
    world = CONDITIONS[job.condition]
    return SimOptions(world["world_restitution"], float(world["stiffness_scale"] or 1.0))


def endurance_row(job: EnduranceJob, log: RallyLog) -> dict[str, Any]:
    """The job's row from its finished episode's log."""
    from .signals import signal_summary

    world = CONDITIONS[job.condition]
    options = sim_options(job)
    dt = log.settings.dt
    summary = log.summary()
    physics = signal_summary(log.arrays, log.impacts)
    # the apex against the plan: the logged ball's highest point after each set, minus the
    # planned impact point's height, minus H (None: the ball met the paddle or the log ended)
    heights = [float(h) for h in summary["measured_apex_height_errors"] if h is not None]
    force = physics["internal_force"]
    reflex = summary["reflex"] or {}
    estimates = summary["restitution_estimates"]
    e_world = options.restitution if options.restitution is not None else job.restitution
    contact = {
        f"{name}_max": max(
            (float(i[key]) for i in summary["impacts"] if i.get(key) is not None), default=math.nan
        )
        for name, key in CONTACT_KEYS.items()
    }
    sim_time = log.ticks * dt
    return {
        **{name: value for name, value in asdict(job).items() if name != "log_folder"},
        **{name: value for name, value in world.items()},
        "sim_time": sim_time,
        "wall_time": log.wall_time,
        "full_duration": sim_time >= job.duration - dt / 2,
        "impacts": summary["bounces"],
        "consecutive_sets": summary["consecutive_sets"],
        "reflex": bool(summary["reflex"]),
        "kept": summary["reflex"] is None and sim_time >= job.duration - dt / 2,
        "reflex_time": reflex.get("time", math.nan),
        "reflex_arm": reflex.get("arm", ""),
        "reflex_component": reflex.get("component", ""),
        "reflex_value": reflex.get("value", math.nan),
        "reflex_threshold": reflex.get("threshold", math.nan),
        "reflex_ratio_max": physics["reflex_ratio_max"],
        "internal_force_p50": force["p50"],
        "internal_force_p99": force["p99"],
        "internal_force_max": force["max"],
        "internal_force_p95_per_minute": _numbers(force["p95_per_minute"]),
        "internal_force_slope_minute": force["slope_minute"],
        "internal_force_p95_per_10s": _numbers(force["p95_per_10s"]),
        "internal_force_slope_10s": force["slope_10s"],
        "apex_height_errors": _numbers(heights),
        "apex_error_median": _quantile([abs(h) for h in heights], 50),
        "apex_error_p95": _quantile([abs(h) for h in heights], 95),
        "apex_error_signed_median": _quantile(heights, 50),
        **contact,
        "restitution_world": e_world,
        "restitution_estimate": estimates[-1] if estimates else math.nan,
        "restitution_estimate_after_10": (
            estimates[ESTIMATE_BOUNCES - 1] if len(estimates) >= ESTIMATE_BOUNCES else math.nan
        ),
        "pictures_dropped": (summary["camera_pictures"] or {}).get("dropped", 0),
        "torque_demand_ratio_max": physics["torque_demand_ratio_max"],
        "executable": summary["executable"],
    }
