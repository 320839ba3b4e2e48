"""What an episode records: one row per tick, the impacts and plans, and the JSON summary.

The summary checks the logged command stream the way a real Panda would
(:func:`command_check`): against the Panda's published limits whatever limits the setter ran
with, so the ``panda`` and ``ideal`` modes can be compared.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from experiments.setter.act.setter import BallSetter, PlanRecord, SetterSettings
from experiments.setter.physics.ball import BallState, BallWorld
from experiments.setter.physics.scenarios import Throw
from experiments.setter.physics.world import Impact
from experiments.setter.stats import run_length
from wbc import KinematicLimits, TickResult, check_commands
from wbc.checks import CommandCheck
from wbc.limits import VelocityEnvelope
from wbc.solver import condition_numbers

#: Task names in the order of the condition-number columns of the log.
TASK_NAMES = ("closed_chain", "normal", "position", "posture")
#: How an episode's control ticks end (the summary's ``ended``): ``completed`` (every tick of
#: the duration ran), ``stopped`` (the episode's stop rule: the ball below the table, or the
#: N-th impact of a sweep), ``reflex`` (the world's reflex stopped the robot: no braking),
#: ``interrupted`` (SIGINT or SIGTERM: the braking follows, or on a pair the arms' own),
#: ``aborted`` (a real arm's motion aborted: the arms stopped themselves, no braking).
ENDINGS = ("completed", "stopped", "reflex", "interrupted", "aborted")


@dataclass
class EpisodeLog:
    """Time series (one row per tick, the braking ticks last) and events; see :meth:`summary`.

    ``q_start`` is the configuration before the first tick; ``limits`` the Panda's published
    limits the command stream is checked against.
    """

    settings: SetterSettings
    throw: Throw
    world: BallWorld
    arrays: dict[str, np.ndarray]
    q_start: np.ndarray
    limits: KinematicLimits
    impacts: list[dict[str, Any]] = field(default_factory=list)
    plans: list[dict[str, Any]] = field(default_factory=list)
    #: Per level of the stack (0: the top), the number of ticks that ended in each status.
    level_statuses: list[dict[str, int]] = field(default_factory=list)
    wall_time: float = 0.0
    #: Whether each tick records the tasks' condition numbers (SVDs; else NaN columns).
    record_conditions: bool = False
    #: The world's reflex that ended the episode (:meth:`Reflex.as_dict`), else None.
    reflex: dict[str, Any] | None = None
    #: The arms' position-based velocity envelope the checker also applies (an FR3's), or None.
    envelope: VelocityEnvelope | None = None
    #: How the control ticks ended: one of :data:`ENDINGS`.
    ended: str = "completed"
    _check: CommandCheck | None = field(default=None, repr=False)

    def record_impact(self, impact: Impact, plan: PlanRecord | None) -> None:
        """Log an impact the world reported, with the plan active then."""
        self.impacts.append(impact_entry(impact, plan))

    def count_statuses(self, statuses: Sequence[str]) -> None:
        """Count one tick's status of each level (``statuses[i]``: level ``i``'s)."""
        while len(self.level_statuses) < len(statuses):
            self.level_statuses.append({})
        for counts, status in zip(self.level_statuses, statuses, strict=False):
            counts[status] = counts.get(status, 0) + 1

    def record_plan(self, record: PlanRecord | None, t: float, revision: bool = False) -> None:
        """Log a plan made at ``t`` (None: no impact ahead; ``revision``: a revised plan)."""
        self.plans.append({**plan_entry(record, t), "revision": revision})

    def settle_plan(self, record: PlanRecord) -> None:
        """The verdict on a plan logged provisionally (the setter rehearsed its approach over
        several ticks, :meth:`~experiments.setter.act.setter.BallSetter.deliberate`): the newest entry
        made at ``record.t`` takes the probes' answer."""
        for entry in reversed(self.plans):
            if entry["t"] == record.t:
                entry.update(plan_entry(record, record.t))
                return
        self.record_plan(record, record.t)

    def run_length(
        self, floor: float, counts: Callable[[dict[str, Any]], bool] | None = None
    ) -> int:
        """Consecutive impacts before the ball falls below ``floor`` (m) after the first one,
        up to the first that ``counts`` refuses (:func:`~experiments.setter.stats.run_length`)."""
        a = self.arrays
        return run_length(self.impacts, a["t"], a["ball_position"][:, 2], floor, counts)

    @property
    def ticks(self) -> int:
        """Number of control ticks (the braking ticks after them not counted; the arrays have
        ``ticks + braking_ticks`` rows)."""
        return int(np.sum(~self.arrays["braking"]))

    @property
    def braking_ticks(self) -> int:
        """Number of braking ticks logged after the control ticks."""
        return int(np.sum(self.arrays["braking"]))

    def command_check(self) -> CommandCheck:
        """The logged commands checked against the arms' published limits (and envelope), from
        rest (cached)."""
        if self._check is None:
            self._check = command_check(
                self.arrays, self.q_start, self.settings.dt, self.limits, self.envelope
            )
        return self._check

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary (docs/outputs.md gives each key and its unit)."""
        a = self.arrays
        stacked = a["condition_stacked"]
        finite = stacked[np.isfinite(stacked)]
        reachable = bool(self.plans) and bool(self.plans[0]["reachable"])
        first = self.impacts[0] if self.impacts else None
        check = self.command_check()
        braking = a["braking"]
        chain = np.maximum(a["chain_position_error"], a["chain_rotation_error"])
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
            "ended": self.ended,
            "reflex": self.reflex,
            "closed_chain_error_max": float(np.max(chain)),
            "closed_chain_position_error_max": float(np.max(a["chain_position_error"])),
            "closed_chain_rotation_error_max": float(np.max(a["chain_rotation_error"])),
            "joint_limit_violation_max": float(np.max(a["joint_limit_violation"])),
            "executable": check.executable,
            "velocity_ratio_max": check.velocity_ratio_max,
            "acceleration_ratio_max": check.acceleration_ratio_max,
            "jerk_ratio_max": check.jerk_ratio_max,
            "command_violations": check.violation_count,
            "first_violation": asdict(check.violations[0]) if check.violations else None,
            "last_command_max": float(np.max(np.abs(a["q_dot"][-1]))) if len(braking) else None,
            "braking_ticks": self.braking_ticks,
            "braking_chain_error_max": float(np.max(chain[braking], initial=0.0)),
            "condition_number": {
                "mean": float(np.mean(finite)) if finite.size else None,
                "std": float(np.std(finite)) if finite.size else None,
            },
            "ticks": self.ticks,
            "unsolved_ticks": int(np.sum(~a["solved"])),
            "level_statuses": self.level_statuses,
            "tick_time_median": float(np.median(a["tick_time"])),
            "tick_time_p95": float(np.percentile(a["tick_time"], 95)),
            "control_time_median": float(np.median(a["control_time"])),
            "control_time_p95": float(np.percentile(a["control_time"], 95)),
            "real_time_factor": float(a["t"][-1] + self.settings.dt) / self.wall_time
            if self.wall_time > 0
            else None,
        }


def command_check(
    arrays: dict[str, np.ndarray],
    q_start: np.ndarray,
    dt: float,
    limits: KinematicLimits,
    envelope: VelocityEnvelope | None = None,
) -> CommandCheck:
    """The logged ``q_dot`` stream under the robot's rules (from rest, ending at rest), with the
    position at which each command was issued (the row before's ``q``; ``q_start`` first), and
    the ``envelope`` at those positions when given."""
    q_dot = arrays["q_dot"]
    issued = np.vstack([q_start[None, :], arrays["q"][:-1]])
    return check_commands(q_dot, dt, limits, issued if len(q_dot) else q_start, envelope=envelope)


def checker_limits(setter: BallSetter) -> KinematicLimits:
    """The published limits of the setter's arms (``settings.robot_model``'s: the Panda's unless
    ``fr3``), the checker's reference; their envelope is ``setter.motion_limit.envelope``."""
    return setter.motion_limit.limits


def allocate_arrays(n: int, nq: int, n_levels: int) -> dict[str, np.ndarray]:
    """The log's columns for ``n`` ticks."""
    vectors = ("paddle_position", "paddle_normal", "ball_position", "ball_velocity")
    arrays: dict[str, np.ndarray] = {name: np.zeros((n, 3)) for name in vectors}
    arrays.update(
        t=np.zeros(n), q=np.zeros((n, nq)), q_dot=np.zeros((n, nq)),
        residuals=np.zeros((n, n_levels)), condition_tasks=np.full((n, len(TASK_NAMES)), np.nan),
        condition_stacked=np.zeros(n), chain_position_error=np.zeros(n),
        chain_rotation_error=np.zeros(n), joint_limit_violation=np.zeros(n),
        solved=np.zeros(n, dtype=bool), tick_time=np.zeros(n), control_time=np.zeros(n),
        solve_time=np.zeros(n),
        target_position=np.zeros((n, 3)), target_normal=np.zeros((n, 3)),
        braking=np.zeros(n, dtype=bool),
    )  # fmt: skip
    return arrays


def record_state(
    a: dict[str, np.ndarray],
    k: int,
    t: float,
    setter: BallSetter,
    q_dot: np.ndarray,
    ball: BallState,
    paddle: tuple[np.ndarray, np.ndarray],
) -> None:
    """Row ``k``: the state after the tick (q, paddle, ball, targets, chain); the joint-limit
    violation column is filled for all rows at once (:meth:`PositionLimit.violations`)."""
    config = setter.config
    a["t"][k] = t
    a["q"][k] = config.q
    a["q_dot"][k] = q_dot
    a["paddle_position"][k] = paddle[0]
    a["paddle_normal"][k] = paddle[1]
    a["ball_position"][k] = ball.position
    a["ball_velocity"][k] = ball.velocity
    a["target_position"][k] = setter.position.target_position
    a["target_normal"][k] = setter.normal.target_normal
    chain_error = setter.chain.compute_error(config)
    position_error, rotation_error = chain_error[:3], chain_error[3:]
    a["chain_position_error"][k] = math.sqrt(float(position_error @ position_error))
    a["chain_rotation_error"][k] = math.sqrt(float(rotation_error @ rotation_error))


def record_signals(rows: dict[str, np.ndarray], k: int, signals: Mapping[str, Any]) -> None:
    """Row ``k`` of a world's extra columns ``signals`` (:attr:`WorldStep.signals`), each
    allocated, NaN, on its first appearance."""
    for name, value in signals.items():
        column = rows.get(name)
        if column is None:
            column = rows[name] = np.full((len(rows["t"]), *np.shape(value)), np.nan)
        column[k] = value


def braking_rows(arrays: dict[str, np.ndarray], n: int) -> dict[str, np.ndarray]:
    """``n`` rows of the columns of ``arrays`` for braking ticks: ``braking`` True, no
    residuals nor condition numbers (NaN), a world's extra columns NaN until recorded."""
    rows = allocate_arrays(n, arrays["q"].shape[1], arrays["residuals"].shape[1])
    rows["residuals"][:] = np.nan
    rows["condition_stacked"][:] = np.nan
    rows["braking"][:] = True
    for name, column in arrays.items():
        if name not in rows:
            rows[name] = np.full((n, *column.shape[1:]), np.nan)
    return rows


#: Ticks whose Jacobians :class:`ConditionRecorder` keeps before one batch of SVDs.
CONDITION_BATCH = 256


class ConditionRecorder:
    """The per-tick condition numbers of :data:`TASK_NAMES` and of the stacked
    ``[J_closed_chain; J_normal; J_position]``, written into the log's ``condition_tasks``
    ``(n, 4)`` and ``condition_stacked`` ``(n,)`` columns.

    Each tick keeps a copy of the problem's stacked Jacobian; every :data:`CONDITION_BATCH`
    ticks (and at :meth:`flush`) their condition numbers are computed in one batch
    (:func:`wbc.solver.condition_numbers`, the same ``gesdd`` values as one call per matrix).
    """

    def __init__(self, arrays: dict[str, np.ndarray]) -> None:
        self._arrays = arrays
        self._rows: list[int] = []
        self._jacobians: np.ndarray | None = None
        self._levels: tuple[tuple[str, ...], tuple[int, ...]] | None = None

    def record(self, k: int, result: TickResult) -> None:
        """Keep row ``k``'s Jacobians (the tick's stacked ``A``)."""
        stacked = result.problem.A
        levels = (result.level_names, tuple(result.problem.layout.row_starts.tolist()))
        if (
            self._jacobians is None
            or levels != self._levels
            or (stacked.shape != self._jacobians.shape[1:])
        ):
            self.flush()
            self._jacobians = np.empty((CONDITION_BATCH, *stacked.shape))
            self._levels = levels
        self._jacobians[len(self._rows)] = stacked
        self._rows.append(k)
        if len(self._rows) == CONDITION_BATCH:
            self.flush()

    def flush(self) -> None:
        """Write the condition numbers of the rows kept so far."""
        if not self._rows or self._jacobians is None or self._levels is None:
            return
        rows, jacobians = self._rows, self._jacobians[: len(self._rows)]
        names, starts = self._levels
        blocks = {name: jacobians[:, starts[i] : starts[i + 1]] for i, name in enumerate(names)}
        for column, name in enumerate(TASK_NAMES):
            if name in blocks:
                self._arrays["condition_tasks"][rows, column] = condition_numbers(blocks[name])
        stacked = np.concatenate([blocks["closed_chain"], blocks["normal"], blocks["position"]], 1)
        self._arrays["condition_stacked"][rows] = condition_numbers(stacked)
        self._rows = []


def record_diagnostics(
    a: dict[str, np.ndarray],
    k: int,
    result: TickResult,
    conditions: ConditionRecorder | None = None,
) -> None:
    """Row ``k``: the controller's residuals, status and solve time; the condition numbers
    through ``conditions`` (None: NaN)."""
    a["residuals"][k] = result.residuals
    a["solved"][k] = result.solution.solved
    a["solve_time"][k] = result.timings.solve
    if conditions is not None:
        conditions.record(k, result)
    else:
        a["condition_stacked"][k] = np.nan


def impact_entry(impact: Impact, plan: PlanRecord | None) -> dict[str, object]:
    """The log entry of one paddle impact (as the world made it) and the plan active then."""
    entry: dict[str, object] = {
        "t": float(impact.t),
        "point": impact.point.tolist(),
        "position_error": float(impact.offset),
        "velocity_before": impact.velocity_before.tolist(),
        "velocity_after": impact.velocity_after.tolist(),
        "xy_speed_after": float(np.linalg.norm(impact.velocity_after[:2])),
        "normal": impact.normal.tolist(),
        "paddle_velocity": impact.paddle_velocity.tolist(),
    }
    duration, depth = impact.contact_duration, impact.contact_depth  # None: no physics
    entry["contact_duration"] = None if duration is None else float(duration)
    entry["contact_depth"] = None if depth is None else float(depth)
    entry.update(planned_point=None, desired_normal=None, normal_error=None)  # no plan: null
    if plan is not None:
        entry["planned_point"] = plan.plan.point.tolist()
        entry["desired_normal"] = plan.plan.desired_normal.tolist()
        entry["normal_error"] = float(
            np.arccos(np.clip(impact.normal @ plan.plan.desired_normal, -1.0, 1.0))
        )
    return entry


def plan_entry(record: PlanRecord | None, t: float) -> dict[str, object]:
    """The log entry of one plan (``found`` False: no impact ahead, the plan's fields null)."""
    if record is None:
        empty = dict.fromkeys(("impact_time", "point", "desired_normal", "height_fallback",
                               "reach_position_error", "reach_normal_error", "in_time"))  # fmt: skip
        return {"t": t, "found": False, "reachable": False, **empty}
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
        "in_time": record.in_time,
    }
