"""The episode job of the Monte Carlo sweep, the soak and the ordering study: a throw (scenario and
seed), the setter's settings, the duration and the stop rules, run by
:func:`~experiments.setter.studies.sweep.run_job`; its row is :func:`summary_row`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from experiments.setter.act.setter import SetterSettings
from experiments.setter.episode import run_episode
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import make_throw
from experiments.setter.record.episode_log import EpisodeLog
from experiments.setter.stats import TABLE_TOP

from .sweep import SetterModels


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

    @property
    def key(self) -> tuple[Any, ...]:
        """What names the job's row in a checkpointed run (:func:`key_of_row`)."""
        return (self.config_name, self.seed, float(self.gravity), self.max_bounces, self.limits)

    def episode(self, models: SetterModels) -> EpisodeLog:
        """Run the episode in this process; its log."""
        settings = SetterSettings(
            ordering=self.ordering, posture=self.posture, solver=self.solver,
            attempt_unreachable=self.attempt_unreachable, limits=self.limits,
        )  # fmt: skip
        return run_episode(
            models.robot, make_throw(self.scenario, self.gravity, self.seed), settings,
            BallWorld(gravity=self.gravity), self.duration,
            stop_after_impacts=self.max_bounces, stop_below=self.stop_below,
            record_conditions=self.record_conditions, collision_model=models.collision_model,
        )  # fmt: skip

    def run(self, models: SetterModels) -> dict[str, Any]:
        """Run the episode in this process; its row (:func:`summary_row`)."""
        return summary_row(self, self.episode(models))


def key_of_row(row: dict[str, Any]) -> tuple[Any, ...]:
    """The :attr:`EpisodeJob.key` of a row (rows written before the limits column: ideal)."""
    limits = row.get("limits") or "ideal"
    return (row["config"], int(row["seed"]), float(row["gravity"]), row["max_bounces"], limits)


def summary_row(job: EpisodeJob, log: EpisodeLog) -> dict[str, Any]:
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
        "normal_error": math.nan
        if first is None or first["normal_error"] is None
        else first["normal_error"],
        "bounces": log.run_length(TABLE_TOP),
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
