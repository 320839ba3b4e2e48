"""One rally episode (issue 14): sets to a chosen apex, again and again, seen by a camera.

Like :func:`~experiments.setter.episode.run_episode`, with: the paddle's restitution (the
world's) and velocity at each impact, :class:`~experiments.setter.act.set_setter.SetSetter` as the
setter, and a :class:`~experiments.setter.sense.belief.BallBelief` between the true ball (which the
world flies) and the setter (which plans on the estimate and revises as it improves). Each
impact's entry has the apex predicted from the true post-impact velocity, the target apex and
their difference; the summary adds the run of consecutive sets, the apex errors' quantiles and
the apexes the ball reached in the log against the plan (:func:`measured_apex_errors`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from experiments.setter.act.set_setter import SetSetter
from experiments.setter.act.setter import PlanRecord, SetterSettings
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import Throw
from experiments.setter.physics.world import Impact, World, start_world
from experiments.setter.plan.set_plan import SetGoal, SetPlan, apex_of
from experiments.setter.record.episode_log import (
    EpisodeLog,
    allocate_arrays,
    checker_limits,
    impact_entry,
)
from experiments.setter.sense.ball_sensor import BallSensor
from experiments.setter.sense.belief import BallBelief
from experiments.setter.sense.sensing import CameraSettings
from robots import DualPanda

from .episode import stop_rule
from .loop import EpisodeLoop
from .stats import quantiles
from .tick import Observer

#: The apex band of a good set (MotrixLab's bounce-ball task): +-10 cm in height, 5 cm sideways.
BAND_HEIGHT = 0.10
BAND_XY = 0.05
#: The statistics of an episode's apex errors (None without sets).
APEX_STATISTICS = ("median", "p95", "max")


@dataclass(frozen=True)
class RallyOptions:
    """The set goal, the camera (None: exact ball state), the noise's seed, and whether the
    setter estimates the restitution online from the camera's bounces (from its model's)."""

    goal: SetGoal
    camera: CameraSettings | None = None
    seed: int = 0
    estimate_restitution: bool = True

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        camera = None if self.camera is None else self.camera.as_dict()
        return {"goal": self.goal.as_dict(), "camera": camera, "seed": self.seed,
                "estimate_restitution": self.estimate_restitution}  # fmt: skip


@dataclass
class RallyLog(EpisodeLog):
    """An episode log whose summary adds the rally's keys (see :func:`rally_summary`)."""

    rally: RallyOptions | None = None
    table_top: float = 1.0
    #: The online restitution estimate after each bounce it learnt from (empty: none).
    restitution_estimates: list[float] = field(default_factory=list)
    #: The camera's pictures taken and dropped (None: exact sensing).
    camera_pictures: dict[str, int] | None = None
    #: The impacts the camera belief found (``t`` s, ``late``), in time order; empty in exact
    #: sensing (not in the summary: docs/sensing.md).
    found_impacts: list[dict[str, Any]] = field(default_factory=list)

    def record_impact(self, impact: Impact, plan: PlanRecord | None) -> None:
        """Log an impact with the apex the ball flies to (:func:`set_impact_entry`)."""
        self.impacts.append(set_impact_entry(impact, plan, self.world.gravity))

    def summary(self) -> dict[str, Any]:
        """The episode's summary and the rally's."""
        return {**super().summary(), **rally_summary(self)}


def consecutive_sets(log: EpisodeLog, floor: float) -> int:
    """Sets (impacts of a set plan) from the first impact on, before the ball first falls below
    ``floor`` or meets the paddle without a plan (e.g. bouncing on a paddle sent home)."""
    return log.run_length(floor, lambda impact: impact.get("apex_target") is not None)


#: The keys :func:`rally_summary` adds to an episode's summary (None in an episode without a set
#: goal, where they do not apply).
RALLY_KEYS = (
    "rally", "consecutive_sets", "longest_in_band", "apex_height_error", "apex_xy_error",
    "measured_apex_height_errors", "measured_apex_height_error", "measured_apex_height_bias",
    "revisions", "restitution_model", "restitution_estimates", "camera_pictures",
)  # fmt: skip


def rally_summary(log: RallyLog) -> dict[str, Any]:
    """``consecutive_sets``, the longest run of impacts in the apex band, the apex errors'
    quantiles (absolute height error, x-y error; m) and the number of plan revisions."""
    sets = [impact for impact in log.impacts if impact.get("apex_target") is not None]
    heights = [abs(impact["apex_height_error"]) for impact in sets]
    sideways = [impact["apex_xy_error"] for impact in sets]
    run = longest = 0
    for impact in log.impacts:
        good = (
            impact.get("apex_target") is not None
            and abs(impact["apex_height_error"]) <= BAND_HEIGHT
        )
        run = run + 1 if good and impact["apex_xy_error"] <= BAND_XY else 0
        longest = max(longest, run)
    measured = measured_apex_errors(log)
    reached = [value for value in measured if value is not None]
    return {
        "rally": None if log.rally is None else log.rally.as_dict(),
        "consecutive_sets": consecutive_sets(log, log.table_top),
        "longest_in_band": longest,
        "apex_height_error": quantiles(heights, APEX_STATISTICS, None),
        "apex_xy_error": quantiles(sideways, APEX_STATISTICS, None),
        "measured_apex_height_errors": measured,
        "measured_apex_height_error": quantiles(np.abs(reached), APEX_STATISTICS, None),
        "measured_apex_height_bias": float(np.median(reached)) if reached else None,
        "revisions": sum(1 for plan in log.plans if plan.get("revision")),
        "restitution_model": log.world.restitution,
        "restitution_estimates": log.restitution_estimates,
        "camera_pictures": log.camera_pictures,
    }


def measured_apex_errors(log: EpisodeLog) -> list[float | None]:
    """For each set impact: the height of the apex the ball reached after it, minus the planned
    apex's (the planned impact point's height plus the set height), in m; None when the ball
    met the paddle again, or the log ended, before it turned over.

    The apex is the highest logged ball position between the impact and the next one, refined
    by the parabola through it and its two neighbours (exact for a ballistic flight sampled at
    a constant period).
    """
    t, height = log.arrays["t"], log.arrays["ball_position"][:, 2]
    times = [float(impact["t"]) for impact in log.impacts] + [math.inf]
    errors: list[float | None] = []
    for impact, end in zip(log.impacts, times[1:], strict=True):
        if impact.get("apex_target") is None:
            continue
        window = height[(t > impact["t"]) & (t < end)]
        top = int(np.argmax(window)) if len(window) else 0
        if not 0 < top < len(window) - 1:
            errors.append(None)
            continue
        before, peak, after = window[top - 1 : top + 2]
        curvature = before - 2.0 * peak + after
        apex = peak - (after - before) ** 2 / (8.0 * curvature) if curvature < 0 else peak
        errors.append(float(apex) - float(impact["apex_target"][2]))
    return errors


def set_impact_entry(impact: Impact, plan: PlanRecord | None, gravity: float) -> dict[str, object]:
    """The impact's entry with the apex the ball flies to, against the set plan's target."""
    entry = impact_entry(impact, plan)
    apex = apex_of(impact.point, impact.velocity_after, gravity)
    entry.update(apex=apex.tolist())
    entry.update(
        dict.fromkeys(
            (
                "apex_target",
                "apex_error",
                "apex_height_error",
                "apex_xy_error",
                "planned_paddle_velocity",
            )
        )
    )  # not a set: null
    if plan is not None and isinstance(plan.plan, SetPlan):
        error = apex - plan.plan.apex_target
        entry.update(
            apex_target=plan.plan.apex_target.tolist(),
            apex_error=error.tolist(),
            apex_height_error=float(error[2]),
            apex_xy_error=float(np.linalg.norm(error[:2])),
            planned_paddle_velocity=plan.plan.paddle_velocity.tolist(),
        )
    return entry


@dataclass
class RallyRun:
    """A rally episode under way: its loop (:class:`~experiments.setter.loop.EpisodeLoop`: run
    it in parts with ``loop.run(until)``; picklable between two ticks) and the belief."""

    loop: EpisodeLoop
    belief: BallBelief

    @property
    def log(self) -> RallyLog:
        """The episode's log so far."""
        log = self.loop.log
        assert isinstance(log, RallyLog)
        return log

    def finish(self) -> RallyLog:
        """The ticks left, the braking (:meth:`EpisodeLoop.finish`) and the rally's records."""
        self.loop.finish()
        log, belief = self.log, self.belief
        if belief.estimator is not None:
            log.restitution_estimates = list(belief.estimator.history)
        if belief.camera is not None:
            log.camera_pictures = {"taken": belief.camera.taken, "dropped": belief.camera.dropped}
        log.found_impacts = [{"t": impact.t, "late": impact.late} for impact in belief.found]
        return log


def start_rally_episode(
    robot: DualPanda,
    throw: Throw,
    rally: RallyOptions,
    settings: SetterSettings | None = None,
    world: BallWorld | None = None,
    duration: float = 20.0,
    observer: Observer | None = None,
    *,
    stop_below: float | None = None,
    record_conditions: bool = False,
    simulator: World | None = None,
    collision_model: pin.GeometryModel | None = None,
    interrupt: Callable[[], bool] | None = None,
    sensor: BallSensor | None = None,
) -> RallyRun:
    """Throw the ball and rally for ``duration`` s, then (Panda limits) brake to rest.

    ``stop_below=h`` ends the episode on the first tick the ball is below ``h`` (m): the rally
    is over. ``record_conditions=True`` records the condition numbers (else NaN columns).
    ``simulator``: the world that moves the robot and the ball; a
    :class:`~experiments.setter.physics.world.KinematicWorld` of ``world`` when omitted.
    ``collision_model``: the setter's collision geometries (:func:`robots.setter_collision_model`
    when omitted). ``interrupt``: asked after each control tick; True ends the episode through
    the braking (:class:`~experiments.setter.interruption.Interruption`). ``sensor``: where the
    setter's frames of the ball come from (None: the camera model of ``rally`` looking at the
    simulator's ball). Returns the episode set up, not run: :meth:`RallyRun.finish` runs it
    (``start_rally_episode(...).finish()``: the whole episode), ``run.loop.run(until)`` in parts.
    """
    settings = settings or SetterSettings()
    world = world or BallWorld()
    g, e = world.gravity, world.restitution
    n_ticks = max(1, round(duration / settings.dt))
    setter = SetSetter(robot, settings, g, rally.goal, e, collision_model)
    setter.controller.reset()
    arrays = allocate_arrays(n_ticks, robot.model.nq, len(setter.controller.levels))
    log = RallyLog(settings, throw, world, arrays, robot.q_home.copy(), checker_limits(setter),
                   rally=rally, table_top=world.table_top,
                   envelope=setter.motion_limit.envelope)  # fmt: skip
    log.record_conditions = record_conditions
    plant = start_world(robot, throw, world, settings.dt, simulator)
    belief = BallBelief(
        g, rally.camera, rally.seed, e if rally.estimate_restitution else None, sensor,
        robot.paddle_radius,
    )  # fmt: skip
    stop = stop_rule(None, stop_below)
    loop = EpisodeLoop(setter, belief, plant, log, n_ticks, e, observer, stop, interrupt)
    return RallyRun(loop, belief)
