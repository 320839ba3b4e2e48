"""``set_ball --robot-ip``: the setter's episode on a pair through :func:`~.run_pair.run_pair`,
and its summary, written whatever ended the run."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from experiments.setter.act.setter import BallSetter, SetterSettings
from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import Throw, make_throw, pole_collision_model
from robots import DualPanda

from .backend import RobotModel
from .limits import arm_limits
from .pair_world import PairWorld, VirtualBall, play_margin
from .run_pair import PairOptions, exit_status, run_pair

#: The kinematic episode (s) run before the arms move, and the one past the pole after it.
WARM_UP = 2.0
COLLISION_WARM_UP = 1.0
#: How much of a setter period one tick may spend rehearsing a new plan's approach on a pair
#: (``SetterSettings.planning_budget``, unless set): the robots do not wait for the setter.
PLANNING_SHARE = 0.5


@dataclass(frozen=True)
class PairRun:
    """What ``set_ball`` asks of a pair run (its arguments, resolved)."""

    robot: DualPanda
    settings: SetterSettings
    world: BallWorld
    throw: Throw
    rally: Any
    goal_option: str
    duration: float
    addresses: tuple[str, ...]
    model: str = "fr3"
    realtime: bool = True
    virtual_ball: bool = False
    stall: tuple[float, ...] | None = None
    json: Path | None = None
    log: Path | None = None


def run_set_pair(run: PairRun) -> tuple[dict[str, Any], int]:
    """Home, set (a virtual ball, or the dry run), stop; write ``run.json``. Returns the summary
    and the exit status (0 completed, 130 after Ctrl-C, 143 after SIGTERM, 1 stopped)."""
    from experiments.setter.episode import run_episode
    from experiments.setter.rally_episode import start_rally_episode
    from experiments.setter.record.storage import save_json, save_log_arrays
    from experiments.setter.set_reach import set_goal_problem

    robot, rally = run.robot, run.rally
    limits = arm_limits(RobotModel(run.model))
    settings = replace(
        run.settings, position_margin=max(run.settings.position_margin,
                                          play_margin(limits.velocity, run.settings.dt)),
        planning_budget=run.settings.planning_budget or PLANNING_SHARE * run.settings.dt,
    )  # fmt: skip
    if rally is not None:
        problem = set_goal_problem(
            BallSetter(robot, settings, run.world.gravity), run.throw, run.world, rally.goal,
            run.goal_option,
        )  # fmt: skip
        if problem is not None:
            raise ScenarioError(problem)
    folder = (run.log.parent if run.log is not None else Path("out")) / "pair"
    stall = None if run.stall is None else (float(run.stall[0]), float(run.stall[1]))
    options = PairOptions(
        (run.addresses[0], run.addresses[1]), RobotModel(run.model), run.realtime, folder, stall
    )
    ball = VirtualBall(robot, run.world) if run.virtual_ball else None

    def episode(world: PairWorld | None, duration: float = run.duration) -> Any:
        if rally is None:
            return run_episode(robot, run.throw, settings, run.world, duration, simulator=world)
        return start_rally_episode(
            robot, run.throw, rally, settings, run.world, duration, simulator=world,
            sensor=None if world is None else world.sensor,
        ).finish()  # fmt: skip

    # Warm up first, in the kinematic world, through two impacts: the setter's compiled kernels
    # load (or compile) now, not in the middle of the arms' motion. The set may not bring a
    # collision pair within reach or a joint near its envelope before the motion, so a short
    # episode past the pole does (the kernels of those rows: a cold one compiles for ~1 s, and
    # a setter stalled that long is braked by the arms' watchdog).
    try:
        episode(None, min(run.duration, WARM_UP))
        run_episode(
            robot, make_throw("collision", run.world.gravity), settings, run.world, COLLISION_WARM_UP,
            collision_model=pole_collision_model(robot),
        )  # fmt: skip
    except KeyboardInterrupt:  # before any arm process: nothing moves, nothing to stop
        interrupted: dict[str, Any] = {"ended": "interrupted", "signal": "SIGINT"}
        if run.json is not None:
            save_json(run.json, interrupted)
        return interrupted, 130

    camera = None if rally is None else rally.camera
    seed = 0 if rally is None else rally.seed
    ended, part, log = run_pair(
        options, robot, settings.dt, episode, run.duration, ball, camera, seed
    )
    summary: dict[str, Any] = {}
    if log is not None:
        summary.update(log.summary())
    summary["ended"] = ended  # the pair's: an arm's stop is "stopped" (the log's "aborted")
    summary.update(part)
    summary["virtual_ball"] = run.virtual_ball
    if run.json is not None:
        save_json(run.json, summary)
    if run.log is not None and log is not None:
        save_log_arrays(run.log, log)
    return summary, exit_status(ended, part.get("signal"))
