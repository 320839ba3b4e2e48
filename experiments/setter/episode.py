"""One ball-setting episode: ball and robot stepped together, everything recorded."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robots import DualPanda
from wbc import PositionLimit
from wbc.solver import condition_number

from .ball import BallState, BallWorld, ballistic_state, step_ball
from .contact import PaddleContact, detect_paddle_contact, resolve_paddle_contact
from .scenarios import Throw
from .setter import BallSetter, PlanRecord, SetterSettings

#: Task names in the order of the condition-number columns of the log.
TASK_NAMES = ("closed_chain", "normal", "position", "posture")
#: With no plan, look for one again this often (s): e.g. after a missed ball bounced.
REPLAN_PERIOD = 0.25

Observer = Callable[[float, BallSetter, BallState], None]


@dataclass
class EpisodeLog:
    """Time series (one row per tick) and events of an episode; see :meth:`summary`."""

    settings: SetterSettings
    throw: Throw
    world: BallWorld
    arrays: dict[str, np.ndarray]
    impacts: list[dict[str, Any]] = field(default_factory=list)
    plans: list[dict[str, Any]] = field(default_factory=list)
    statuses: dict[str, int] = field(default_factory=dict)
    wall_time: float = 0.0

    @property
    def ticks(self) -> int:
        """Number of control ticks run."""
        return int(self.arrays["t"].shape[0])

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary (see the README for each key)."""
        a = self.arrays
        stacked = a["condition_stacked"]
        finite = stacked[np.isfinite(stacked)]
        reachable = bool(self.plans) and bool(self.plans[0]["reachable"])
        first = self.impacts[0] if self.impacts else None
        return {
            "throw": self.throw.as_dict(),
            "settings": {k: getattr(self.settings, k) for k in self.settings.__dataclass_fields__},
            "gravity": self.world.gravity,
            "reachable": reachable,
            "caught": first is not None,
            "impacts": self.impacts,
            "bounces": len(self.impacts),
            "xy_speed_after_first_impact": None if first is None else first["xy_speed_after"],
            "plans": self.plans,
            "closed_chain_error_max": float(
                max(np.max(a["chain_position_error"]), np.max(a["chain_rotation_error"]))
            ),
            "closed_chain_position_error_max": float(np.max(a["chain_position_error"])),
            "closed_chain_rotation_error_max": float(np.max(a["chain_rotation_error"])),
            "joint_limit_violation_max": float(np.max(a["joint_limit_violation"])),
            "condition_number": {
                "mean": float(np.mean(finite)) if finite.size else None,
                "std": float(np.std(finite)) if finite.size else None,
            },
            "ticks": self.ticks,
            "unsolved_ticks": int(np.sum(~a["solved"])),
            "statuses": self.statuses,
            "tick_time_median": float(np.median(a["tick_time"])),
            "tick_time_p95": float(np.percentile(a["tick_time"], 95)),
            "real_time_factor": float(a["t"][-1] + self.settings.dt) / self.wall_time
            if self.wall_time > 0
            else None,
        }


def run_episode(
    robot: DualPanda,
    throw: Throw,
    settings: SetterSettings | None = None,
    world: BallWorld | None = None,
    duration: float = 20.0,
    observer: Observer | None = None,
    *,
    stop_after_impacts: int | None = None,
    stop_below: float | None = None,
    record_conditions: bool = True,
) -> EpisodeLog:
    """Throw the ball and run the setter for ``duration`` seconds (at ``settings.dt``).

    ``observer(t, setter, ball)`` is called after every tick (e.g. a viewer). Returns the log.

    Early stops, for sweeps (off by default): ``stop_after_impacts=N`` ends the episode on the
    tick of the N-th paddle impact; ``stop_below=h`` ends it on the first tick the ball is below
    height ``h`` (m), e.g. the table top: the run of consecutive bounces is over.
    ``record_conditions=False`` skips the per-tick condition-number SVDs (the condition columns
    stay NaN). The log then holds only the ticks that ran.
    """
    settings = settings or SetterSettings()
    world = world or BallWorld()
    dt = settings.dt
    n_ticks = max(1, round(duration / dt))
    setter = BallSetter(robot, settings, world.gravity)
    limits = PositionLimit(robot.model)
    ball = BallState(throw.p0, throw.v0)
    log = EpisodeLog(
        settings, throw, world, _allocate(n_ticks, robot.model.nq, len(setter.controller.levels))
    )
    a = log.arrays
    log.plans.append(_plan_entry(setter.replan(0.0, ball), 0.0))
    last_plan_attempt = 0.0
    start = time.perf_counter()
    ran = n_ticks
    center_after, normal_after = setter.paddle_center(), setter.paddle_normal()
    for k in range(n_ticks):
        t = k * dt
        tick_start = time.perf_counter()
        center_before, normal_before = center_after, normal_after
        result = setter.step(t)
        center_after, normal_after = setter.paddle_center(), setter.paddle_normal()
        contact = detect_paddle_contact(
            ball, dt, world.gravity, center_before, normal_before, center_after, normal_after,
            robot.paddle_radius,
        )  # fmt: skip
        if contact is not None:
            new_ball = resolve_paddle_contact(ball, dt, world.gravity, contact)
            log.impacts.append(
                _impact_entry(t, ball, dt, world.gravity, contact, setter.active_plan)
            )
            log.plans.append(_plan_entry(setter.replan(t + dt, new_ball), t + dt))
            last_plan_attempt = t + dt
        else:
            new_ball = step_ball(ball, dt, world)
            expired = setter.active_plan is None or t > setter.active_plan.impact_time + 0.1
            if expired and t - last_plan_attempt >= REPLAN_PERIOD:
                record = setter.replan(t + dt, new_ball)
                last_plan_attempt = t
                if record is not None and record.reachable:
                    log.plans.append(_plan_entry(record, t + dt))
        a["tick_time"][k] = time.perf_counter() - tick_start
        _record_tick(
            a, k, t, setter, result, ball, limits, (center_after, normal_after), record_conditions
        )
        ball = new_ball
        for status in result.solution.statuses:
            log.statuses[status] = log.statuses.get(status, 0) + 1
        if observer is not None:
            observer(t, setter, ball)
        if (stop_after_impacts is not None and len(log.impacts) >= stop_after_impacts) or (
            stop_below is not None and float(ball.position[2]) < stop_below
        ):
            ran = k + 1
            break
    log.wall_time = time.perf_counter() - start
    if ran < n_ticks:
        log.arrays = {name: array[:ran] for name, array in a.items()}
    return log


def _allocate(n: int, nq: int, n_levels: int) -> dict[str, np.ndarray]:
    vectors = ("paddle_position", "paddle_normal", "ball_position", "ball_velocity")
    arrays: dict[str, np.ndarray] = {name: np.zeros((n, 3)) for name in vectors}
    arrays.update(
        t=np.zeros(n), q=np.zeros((n, nq)), q_dot=np.zeros((n, nq)),
        residuals=np.zeros((n, n_levels)), condition_tasks=np.full((n, len(TASK_NAMES)), np.nan),
        condition_stacked=np.zeros(n), chain_position_error=np.zeros(n),
        chain_rotation_error=np.zeros(n), joint_limit_violation=np.zeros(n),
        solved=np.zeros(n, dtype=bool), tick_time=np.zeros(n), solve_time=np.zeros(n),
        target_position=np.zeros((n, 3)), target_normal=np.zeros((n, 3)),
    )  # fmt: skip
    return arrays


def _record_tick(
    a,
    k,
    t,
    setter: BallSetter,
    result,
    ball: BallState,
    limits: PositionLimit,
    paddle: tuple[np.ndarray, np.ndarray],
    conditions: bool = True,
) -> None:
    """Row ``k``: the state after the tick (q, paddle centre and normal) and the diagnostics."""
    config = setter.config
    a["t"][k] = t
    a["q"][k] = config.q
    a["q_dot"][k] = result.q_dot
    a["paddle_position"][k] = paddle[0]
    a["paddle_normal"][k] = paddle[1]
    a["ball_position"][k] = ball.position
    a["ball_velocity"][k] = ball.velocity
    a["target_position"][k] = setter.position.target_position
    a["target_normal"][k] = setter.normal.target_normal
    a["residuals"][k] = result.residuals
    a["solved"][k] = result.solution.solved
    a["solve_time"][k] = result.timings.solve
    if conditions:
        jacobians = dict(zip(result.level_names, result.jacobians, strict=True))
        for column, name in enumerate(TASK_NAMES):
            if name in jacobians:
                a["condition_tasks"][k, column] = condition_number(jacobians[name])
        a["condition_stacked"][k] = condition_number(
            np.vstack([jacobians["closed_chain"], jacobians["normal"], jacobians["position"]])
        )
    else:
        a["condition_stacked"][k] = np.nan
    chain_error = setter.chain.compute_error(config)
    a["chain_position_error"][k] = np.linalg.norm(chain_error[:3])
    a["chain_rotation_error"][k] = np.linalg.norm(chain_error[3:])
    a["joint_limit_violation"][k] = limits.violation(config.q)


def _impact_entry(
    t: float,
    ball: BallState,
    dt: float,
    gravity: float,
    contact: PaddleContact,
    plan: PlanRecord | None,
) -> dict[str, object]:
    before = ballistic_state(ball, contact.fraction * dt, gravity).velocity
    after = resolve_paddle_contact(ball, dt, gravity, contact)
    # velocity just after the bounce: the end-of-tick velocity with gravity's share taken back
    velocity_after = after.velocity + np.array([0.0, 0.0, gravity * (1.0 - contact.fraction) * dt])
    entry: dict[str, object] = {
        "t": float(t + contact.fraction * dt),
        "point": contact.point.tolist(),
        "position_error": float(contact.offset),
        "velocity_before": before.tolist(),
        "velocity_after": velocity_after.tolist(),
        "xy_speed_after": float(np.linalg.norm(velocity_after[:2])),
        "normal": contact.normal.tolist(),
    }
    if plan is not None:
        entry["planned_point"] = plan.plan.point.tolist()
        entry["desired_normal"] = plan.plan.desired_normal.tolist()
        entry["normal_error"] = float(
            np.arccos(np.clip(contact.normal @ plan.plan.desired_normal, -1.0, 1.0))
        )
    return entry


def _plan_entry(record: PlanRecord | None, t: float) -> dict[str, object]:
    if record is None:
        return {"t": t, "found": False, "reachable": False}
    return {
        "t": record.t,
        "found": True,
        "reachable": record.reachable,
        "impact_time": record.impact_time,
        "point": record.plan.point.tolist(),
        "desired_normal": record.plan.desired_normal.tolist(),
        "height_fallback": record.plan.used_height_fallback,
        "reach_position_error": record.reach_position_error,
        "reach_normal_error": record.reach_normal_error,
    }
