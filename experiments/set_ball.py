"""Run one ball-setting episode: ``python -m experiments.set_ball --help``."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.cli import OneLineParser, check_duration, check_outputs, natural
from experiments.franka.backend import RobotModel
from experiments.mujoco.signals import (
    SIMS,
    add_sim_arguments,
    signal_rows,
    sim_options,
    sim_refusal,
)
from experiments.setter.act.setter import LIMIT_MODES, ORDERINGS, SETTER_SOLVERS, SetterSettings
from experiments.setter.errors import ScenarioError
from experiments.setter.interruption import Interruption
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import SCENARIOS, Throw, make_throw
from experiments.setter.plan.plausible import throw_problem
from experiments.setter.set_reach import planned_impacts
from wbc import (
    WbcError,  #: The longest control period (s): the task gain (20/s) times dt must stay <= 1, or a tick
)

#: overshoots its target and the paddle turns too far within one tick.
MAX_DT = 1.0 / SetterSettings.task_gain


def build_parser() -> argparse.ArgumentParser:
    """The command line (every option has a default: the report's scenario)."""
    parser = OneLineParser(
        prog="python -m experiments.set_ball",
        description="Dual-arm Panda sets a ball straight up with a strict task hierarchy.",
    )
    parser.add_argument("--scenario", choices=SCENARIOS, default="report", help="the throw")
    parser.add_argument("--p0", type=float, nargs=3, metavar=("X", "Y", "Z"), help="ball start (m)")
    parser.add_argument(
        "--v0", type=float, nargs=3, metavar=("X", "Y", "Z"), help="ball velocity (m/s)"
    )
    parser.add_argument(
        "--gravity", type=float, default=None,
        help="m/s^2 (default: the report world's 1.0; 9.81 with --virtual-ball)",
    )  # fmt: skip
    parser.add_argument(
        "--seed", type=natural, default=None,
        help="seed of --scenario random and of the camera noise (default: 0)",
    )  # fmt: skip
    parser.add_argument(
        "--restitution", type=float, default=None, metavar="E",
        help="ball restitution at the paddle and the table, in [0, 1] (default 1)",
    )  # fmt: skip
    goal = parser.add_mutually_exclusive_group()
    goal.add_argument(
        "--set-height",
        type=float,
        metavar="H",
        help="set: send the ball to an apex H m straight above each impact",
    )
    goal.add_argument("--set-target", type=float, nargs=3, metavar=("X", "Y", "Z"),
                      help="set: send the ball to this apex point (m, world)")  # fmt: skip
    parser.add_argument(
        "--ball-noise",
        type=float,
        metavar="SIGMA",
        help="set: camera noise per axis (m); the setter sees only the camera",
    )
    parser.add_argument(
        "--camera-rate",
        type=float,
        metavar="HZ",
        help="set: camera rate (default 100 Hz with a camera)",
    )
    parser.add_argument(
        "--latency",
        type=float,
        metavar="S",
        help="set: camera latency (default 0.01 s with a camera)",
    )
    parser.add_argument(
        "--camera-drop", type=float, metavar="P",
        help="set: the share of camera pictures lost, in [0, 1) (seeded)",
    )  # fmt: skip
    parser.add_argument(
        "--no-restitution-estimate", action="store_true",
        help="set: keep the model's --restitution (no online estimate from the camera)",
    )  # fmt: skip
    parser.add_argument(
        "--ordering", choices=ORDERINGS, default="normal-first", help="which task comes first"
    )
    parser.add_argument("--no-posture", action="store_true", help="drop the posture level")
    parser.add_argument("--solver", choices=SETTER_SOLVERS, default="qp", help="the hierarchy")
    parser.add_argument(
        "--robot-model", choices=ROBOT_MODELS, default=None,
        help="the Franka generation: panda (FER; with --robot-ip: libfranka 0.9 through panda-py) "
        "or fr3 (pylibfranka); the qp's published limits follow it (default panda; with "
        "--robot-ip it must be given)",
    )  # fmt: skip
    parser.add_argument(
        "--limits", choices=LIMIT_MODES,
        help="qp joint limits: the --robot-model's published ones by default (panda or fr3: "
        "position, velocity, acceleration, jerk, the FR3's velocity envelope; commands that "
        "robot accepts, braking to rest at the end) or ideal (position and velocity only)",
    )  # fmt: skip
    parser.add_argument(
        "--no-collision-avoidance", action="store_true",
        help="drop the qp hierarchy's collision avoidance (velocity dampers on the arm-arm, "
        "table, paddle and obstacle pairs, in the top level with the closed chain)",
    )  # fmt: skip
    parser.add_argument("--paddle-radius", type=float, default=0.15, help="m")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    parser.add_argument(
        "--sim", choices=SIMS, default="kinematic",
        help="the world: kinematic (q follows the command, the ball bounces by the contact "
        "rule) or mujoco (Panda dynamics and joint servo, welded paddle, MuJoCo's bounce)",
    )  # fmt: skip
    add_sim_arguments(parser)
    parser.add_argument(
        "--robot-ip", nargs=2, metavar=("LEFT", "RIGHT"),
        help="run on two real arms at these addresses, one process per arm (homing first; the "
        "dry run without --virtual-ball; docs/real-robot.md); needs "
        "--i-have-cleared-the-workspace",
    )  # fmt: skip
    parser.add_argument(
        "--realtime", choices=("enforce", "ignore"), default="enforce",
        help="with --robot-ip: libfranka's real-time check (ignore: for the FCI emulators only)",
    )  # fmt: skip
    parser.add_argument(
        "--virtual-ball", action="store_true",
        help="with --robot-ip: set a ball that flies in the main process, bouncing off the "
        "paddle where the measured q puts it, seen through a camera model (defaults: g 9.81, "
        "restitution 0.8, --set-height 0.6, --scenario random, a 3 mm 100 Hz 10 ms camera)",
    )  # fmt: skip
    parser.add_argument("--stall-at", type=float, nargs=2, help=argparse.SUPPRESS)
    parser.add_argument(
        "--i-have-cleared-the-workspace", action="store_true",
        help="confirm that the checks of docs/real-robot.md are done (with --robot-ip)",
    )  # fmt: skip
    parser.add_argument(
        "--dt", type=float, default=0.002, help=f"control period (s), at most {MAX_DT:g}"
    )
    parser.add_argument("--json", type=Path, help="write the summary here")
    parser.add_argument("--log", type=Path, help="write the time series here (.npz)")
    parser.add_argument("--html", type=Path, help="write an offline replay page here")
    parser.add_argument("--plots", type=Path, help="write the figures into this folder")
    parser.add_argument("--viewer", action="store_true", help="stream live to a meshcat page")
    parser.add_argument(
        "--wait-for-browser",
        type=float,
        nargs="?",
        const=120.0,
        metavar="SECONDS",
        help="viewer: start once a browser shows the page (default 120 s, then exit 2)",
    )
    parser.add_argument(
        "--start-delay", type=float, default=0.0, metavar="S", help="viewer: wait S s more first"
    )
    parser.add_argument(
        "--keep-open", action="store_true", help="viewer: serve the page on until Ctrl-C"
    )
    return parser


def check_robot_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Real robots only with the workspace confirmed, in whole 1 kHz cycles, with their model
    named and no simulator: refused before any connection is attempted. ``--feedback``
    defaults to ``setpoint`` on a pair (docs/real-robot.md, "What the setter reads"), else to
    ``chain-setpoint``."""
    if args.feedback is None:
        args.feedback = "chain-setpoint" if args.robot_ip is None else "setpoint"
    if args.robot_ip is None:
        if args.i_have_cleared_the_workspace:
            parser.error("--i-have-cleared-the-workspace confirms a run on --robot-ip LEFT RIGHT")
        if args.virtual_ball:
            parser.error("--virtual-ball is for a pair: it needs --robot-ip LEFT RIGHT")
        return
    if not args.i_have_cleared_the_workspace:
        parser.error(
            "--robot-ip moves two real arms: read docs/real-robot.md, do its checks, then add "
            "--i-have-cleared-the-workspace"
        )
    if args.sim != "kinematic":
        parser.error(f"--robot-ip drives real arms: it takes no --sim (got --sim {args.sim})")
    cycles = args.dt / 0.001
    if abs(cycles - round(cycles)) > 1e-9:
        parser.error(f"--robot-ip needs a --dt of whole 1 ms cycles, got {args.dt:g}")
    if args.robot_model is None:  # a wrong backend would only fail once connected
        parser.error(
            "--robot-ip needs --robot-model: fr3 (Franka Research 3, pylibfranka) or panda "
            "(FER, libfranka 0.9 through panda-py)"
        )
    if args.solver != "qp":
        parser.error("--robot-ip needs --solver qp (commands the robot accepts)")


#: ``--robot-model``'s choices (:class:`~experiments.franka.backend.RobotModel`).
ROBOT_MODELS = tuple(model.value for model in RobotModel)


def check_limits_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """``--limits`` follows ``--robot-model`` (its published limits) unless given; a published
    table of the other generation, or ``ideal`` on an FR3 (checked against the Panda's), is
    refused."""
    if args.robot_model is None:  # given with --robot-ip (check_robot_arguments)
        args.robot_model = "panda"
    if args.robot_model != "panda" and args.sim != "kinematic":
        parser.error(
            f"--sim {args.sim} simulates Pandas (their dynamics, servo and limits): "
            f"--robot-model {args.robot_model} runs on --sim kinematic or --robot-ip"
        )
    if args.limits is None:
        args.limits = args.robot_model
    elif args.limits == "ideal" and args.robot_model != "panda":
        parser.error(
            "--limits ideal checks the commands against a Panda's: use --robot-model panda"
        )
    elif args.limits != "ideal" and args.limits != args.robot_model:
        parser.error(
            f"--limits {args.limits} are another robot's than --robot-model {args.robot_model}: "
            f"drop --limits (it follows --robot-model) or give --limits {args.robot_model}"
        )
    if args.robot_ip is not None and args.limits != args.robot_model:
        parser.error(
            f"--robot-ip needs --limits {args.robot_model} (the {args.robot_model}'s published "
            "limits: commands the robot accepts)"
        )


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse, before anything is built or simulated, what would fail later (``parser.error``:
    one line on stderr, status 2)."""
    if not np.isfinite(args.dt) or not 0 < args.dt <= MAX_DT:
        size = "too large" if args.dt > MAX_DT else "not > 0"
        parser.error(
            f"--dt {args.dt:g} s is {size}: the control period must be in (0, {MAX_DT:g}] s"
        )
    if args.virtual_ball:  # the rally's world unless told otherwise
        args.gravity = 9.81 if args.gravity is None else args.gravity
        args.restitution = 0.8 if args.restitution is None else args.restitution
        if args.set_height is None and args.set_target is None:
            args.set_height = 0.6
        if args.ball_noise is None and args.camera_rate is None and args.latency is None:
            args.ball_noise, args.camera_rate, args.latency = 0.003, 100.0, 0.01
        if args.scenario == "report":
            args.scenario = "random"
    args.gravity = 1.0 if args.gravity is None else args.gravity
    check_duration(parser, args.duration, args.dt)
    check_robot_arguments(parser, args)
    check_limits_arguments(parser, args)
    camera = any(
        v is not None for v in (args.ball_noise, args.camera_rate, args.latency, args.camera_drop)
    )
    goal = args.set_height is not None or args.set_target is not None
    if args.seed is not None and args.scenario != "random" and not camera:
        parser.error(
            f"--seed only applies to --scenario random or a camera (got --scenario "
            f"{args.scenario} and no --ball-noise/--camera-rate/--latency)"
        )
    if camera and not goal:
        parser.error(
            "--ball-noise, --camera-rate, --latency and --camera-drop need --set-height or "
            "--set-target"
        )
    if args.restitution is not None and not 0.0 <= args.restitution <= 1.0:
        parser.error(f"--restitution must lie in [0, 1], got {args.restitution}")
    for option, value, lowest in (("--set-height", args.set_height, 0.01),
                                  ("--ball-noise", args.ball_noise, 0.0),
                                  ("--latency", args.latency, 0.0)):  # fmt: skip
        if value is not None and not (np.isfinite(value) and value >= lowest):
            parser.error(f"{option} must be a finite number >= {lowest:g}, got {value}")
    if args.camera_rate is not None and not (
        np.isfinite(args.camera_rate) and args.camera_rate > 0
    ):
        parser.error(f"--camera-rate must be a finite number > 0, got {args.camera_rate}")
    try:
        world = _world(args)
        implausible = throw_problem(_throw(args), world)  # before any solve: bounded cost
        if implausible is not None:
            parser.error(implausible)
        options = sim_options(args)
        e_world = world.restitution if options.restitution is None else options.restitution
        refusal = sim_refusal(
            args.sim, args.dt, args.scenario, args.solver, args.limits, e_world, world.gravity,
        )  # fmt: skip
        if refusal is not None:
            parser.error(refusal)
        rally = _rally(args)
        if rally is not None:  # the arms' reach is asked once they are built
            impacts = planned_impacts(_throw(args), world, rally.goal)
            if isinstance(impacts, str):
                parser.error(f"{_goal(args)}: {impacts}")
    except ScenarioError as error:
        parser.error(str(error))
    check_outputs(
        parser,
        files=[("--json", args.json), ("--log", args.log), ("--html", args.html)],
        folders=[("--plots", args.plots)],
    )


def _world(args: argparse.Namespace) -> BallWorld:
    restitution = 1.0 if args.restitution is None else args.restitution
    return BallWorld(gravity=args.gravity, restitution=restitution)


def _throw(args: argparse.Namespace) -> Throw:
    throw = make_throw(args.scenario, args.gravity, 0 if args.seed is None else args.seed)
    if args.p0 is None and args.v0 is None:
        return throw
    return Throw(
        np.array(args.p0) if args.p0 is not None else throw.p0,
        np.array(args.v0) if args.v0 is not None else throw.v0,
        "custom",
    )


def _rally(args: argparse.Namespace) -> Any:
    """The rally's options, or None without a set goal (today's setter)."""
    if args.set_height is None and args.set_target is None:
        return None
    from experiments.setter.plan.set_plan import SetGoal
    from experiments.setter.rally_episode import RallyOptions
    from experiments.setter.sense.sensing import CameraSettings

    goal = SetGoal(args.set_height, None if args.set_target is None else tuple(args.set_target))
    camera = None
    if any(v is not None for v in (args.ball_noise, args.camera_rate, args.latency,
                                   args.camera_drop)):  # fmt: skip
        camera = CameraSettings(
            args.ball_noise or 0.0,
            100.0 if args.camera_rate is None else args.camera_rate,
            0.01 if args.latency is None else args.latency,
            args.camera_drop or 0.0,
        )
    seed = 0 if args.seed is None else args.seed
    return RallyOptions(goal, camera, seed, not args.no_restitution_estimate)


def _goal(args: argparse.Namespace) -> str:
    """The set goal's option as typed, for messages."""
    if args.set_target is not None:
        return "--set-target " + " ".join(f"{c:g}" for c in args.set_target)
    return f"--set-height {args.set_height:g}"


def print_summary(summary: dict[str, Any]) -> None:
    """A short table on stdout."""
    condition = summary["condition_number"]
    rows = [
        ("throw", f"{summary['throw']['name']}: p0={summary['throw']['p0']} v0={summary['throw']['v0']}"),
        ("reachable", _reachable(summary)),
        ("caught", summary["caught"]),
        ("impacts (bounces)", summary["bounces"]),
        ("x-y speed after 1st impact (m/s)", _number(summary["xy_speed_after_first_impact"])),
        ("paddle position error at 1st impact (m)",
         _number(summary["impacts"][0]["position_error"] if summary["impacts"] else None)),
        ("closed-chain error max (m | rad)", _number(summary["closed_chain_error_max"])),
        ("joint-limit violation max (rad)", _number(summary["joint_limit_violation_max"])),
        ("executable on a Panda", summary["executable"]),
        ("max |value| / Panda limit: vel, acc, jerk",
         ", ".join(_number(summary[f"{k}_ratio_max"]) for k in ("velocity", "acceleration", "jerk"))),
        ("first violation", _violation(summary["first_violation"])),
        ("braking ticks (closed-chain error max)",
         f"{summary['braking_ticks']} ({_number(summary['braking_chain_error_max'])})"),
        ("cond [J_p; J_s; J_t] mean +/- std",
         "n/a" if condition["mean"] is None else f"{condition['mean']:.2f} +/- {condition['std']:.3f}"),
        ("closest collision pair (m)", _closest(summary.get("collision_distance_min"))),
        ("ticks (unsolved)", f"{summary['ticks']} ({summary['unsolved_ticks']})"),
        ("tick time median (ms)", f"{1e3 * summary['tick_time_median']:.3f}"),
    ]  # fmt: skip
    if summary.get("consecutive_sets") is not None:
        height, sideways = summary["apex_height_error"], summary["apex_xy_error"]
        rows += [
            ("consecutive sets (longest in band)",
             f"{summary['consecutive_sets']} ({summary['longest_in_band']})"),
            ("|apex height error| median / p95 (m)",
             f"{_number(height['median'])} / {_number(height['p95'])}"),
            ("measured apex - plan: |median| / p95, bias (m)", _measured(summary)),
            ("apex x-y error median / p95 (m)",
             f"{_number(sideways['median'])} / {_number(sideways['p95'])}"),
            ("plan revisions", summary["revisions"]),
        ]  # fmt: skip
    rows += signal_rows(summary)
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"{name:<{width}}  {value}")


def _measured(summary: dict[str, Any]) -> str:
    """The measured apexes against the plan: |error| median / p95, and the signed median."""
    error = summary["measured_apex_height_error"]
    return (
        f"{_number(error['median'])} / {_number(error['p95'])}, "
        f"{_number(summary['measured_apex_height_bias'])}"
    )


def _reachable(summary: dict[str, Any]) -> str:
    """The first plan's reachability, with a hint when a named throw meets another gravity."""
    name, gravity = summary["throw"]["name"], summary.get("gravity", 1.0)
    if summary["reachable"] or name in ("random", "custom") or gravity == 1.0:
        return str(summary["reachable"])
    return f"False (the {name} throw is made for g = 1: at g = {gravity:g} try --scenario random)"


def _closest(closest: dict[str, Any] | None) -> str:
    if closest is None:
        return "n/a"
    first, second = closest["pair"]
    return f"{closest['distance']:.4f} ({first} - {second} at t = {closest['t']:.3f} s)"


def _violation(violation: dict[str, Any] | None) -> str:
    if violation is None:
        return "none"
    return (
        f"{violation['limit']} of joint {violation['joint']} at t = {violation['time']:.4g} s: "
        f"{violation['value']:.4g} (limit {violation['bound']:.4g})"
    )


def _number(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.4g}"


def interrupted_line(
    interruption: Interruption, summary: dict[str, Any], written: list[Path | None]
) -> str:
    """The one line an interrupted run prints: the signal, when, the braking, the files."""
    files = ", ".join(str(path) for path in written if path is not None)
    return (
        f"interrupted by {interruption.signal.name if interruption.signal else '?'} at "
        f"t = {summary['ticks'] * summary['settings']['dt']:.3f} s: braked to rest in "
        f"{summary['braking_ticks']} ticks; " + (f"wrote {files}" if files else "nothing written")
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (2 for a bad argument)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    check_arguments(parser, args)
    # SIGINT/SIGTERM end the episode through its braking (exit 128 + N), in every simulated world
    # (--sim franka's lockstep arms too); a real pair (--robot-ip) stops its arm processes itself.
    own = args.robot_ip is None
    interruption = Interruption() if own else None
    try:
        with interruption or contextlib.nullcontext():
            return _run(args, interruption) if args.robot_ip is None else _run_pair(args)
    except (ScenarioError, WbcError) as error:
        parser.error(str(error))  # the parser's prefix: one for every error of the tool


def _settings(args: argparse.Namespace) -> SetterSettings:
    return SetterSettings(
        ordering=args.ordering,
        posture=not args.no_posture,
        solver=args.solver,
        dt=args.dt,
        limits=args.limits,
        collision_avoidance=not args.no_collision_avoidance,
        feedback=args.feedback,
    )


def _run_pair(args: argparse.Namespace) -> int:
    """``--robot-ip``: the run on a pair, one process per arm (experiments/franka/set_pair.py)."""
    from experiments.franka.set_pair import PairRun, run_set_pair
    from robots import load_dual_panda

    if args.realtime == "ignore":
        print("real time is not enforced (--realtime ignore): for the FCI emulators only")
    run = PairRun(
        robot=load_dual_panda(paddle_radius=args.paddle_radius), settings=_settings(args),
        world=_world(args), throw=_throw(args), rally=_rally(args),
        goal_option=_goal(args) if _rally(args) is not None else "",
        duration=args.duration, addresses=tuple(args.robot_ip), model=args.robot_model,
        realtime=args.realtime == "enforce", virtual_ball=args.virtual_ball,
        stall=None if args.stall_at is None else tuple(args.stall_at), json=args.json,
        log=args.log,
    )  # fmt: skip
    summary, status = run_set_pair(run)
    print_pair_summary(summary)
    if args.json:
        print(f"wrote {args.json}")
    return status


def print_pair_summary(summary: dict[str, Any]) -> None:
    """The pair run's lines on stdout: how it ended, the sets, each arm's figures."""
    rows = [("ended", summary["ended"])]
    if "stop" in summary:
        stop = summary["stop"]
        rows.append(("stopped by", f"the {stop['arm']} arm ({stop['reason']}): {stop['message']}"))
    if "consecutive_sets" in summary:
        rows.append(("consecutive sets", summary["consecutive_sets"]))
    rows.append(("impacts", summary.get("pair_impacts")))
    for arm, figures in summary.get("arms", {}).items():
        rows.append((f"{arm}: success_rate_min / cycle_compute_p99 (s)",
                     f"{_number(figures['success_rate_min'])} / "
                     f"{_number(figures['cycle_compute_p99'])}"))  # fmt: skip
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"{name:<{width}}  {value}")


def _run(args: argparse.Namespace, interruption: Interruption | None = None) -> int:
    from experiments.mujoco.signals import make_simulator, signal_summary, world_options
    from experiments.setter.act.setter import BallSetter
    from experiments.setter.episode import run_episode
    from experiments.setter.physics.scenarios import pole_collision_model
    from experiments.setter.rally_episode import RALLY_KEYS, start_rally_episode
    from experiments.setter.record.collisions import closest_approach
    from experiments.setter.record.plots import write_episode_figures
    from experiments.setter.record.storage import save_json, save_log_arrays
    from experiments.setter.set_reach import set_goal_problem
    from robots import load_dual_panda

    settings = _settings(args)
    world = _world(args)
    throw = _throw(args)
    rally = _rally(args)
    robot = load_dual_panda(paddle_radius=args.paddle_radius)
    if rally is not None:  # refused before the run if the arms cannot hold the paddle there
        problem = set_goal_problem(
            BallSetter(robot, settings, world.gravity), throw, world, rally.goal, _goal(args)
        )
        if problem is not None:
            raise ScenarioError(problem)
    options = sim_options(args)
    simulator = make_simulator(args.sim, robot, world, args.dt, options)
    collision_model = (
        pole_collision_model(robot, visual=True) if args.scenario == "collision" else None
    )
    scene = None
    live = args.viewer or args.keep_open or args.wait_for_browser is not None
    live = live or args.start_delay != 0.0  # every viewer flag implies --viewer
    if live or args.html:
        from experiments.setter.record.scene import SetterScene

        scene = SetterScene(robot, live, args.html is not None, apexes=rally is not None)
        if live:
            print(f"meshcat viewer: {scene.url}", flush=True)
    try:
        if scene is not None and live:
            scene.wait_for_watcher(args.wait_for_browser, args.start_delay)
        if rally is None:
            log = run_episode(
                robot, throw, settings, world, args.duration, observer=scene,
                collision_model=collision_model, record_conditions=True, simulator=simulator,
                interrupt=interruption,
            )  # fmt: skip
        else:
            log = start_rally_episode(
                robot, throw, rally, settings, world, args.duration, scene,
                record_conditions=True, simulator=simulator, interrupt=interruption,
            ).finish()  # fmt: skip
        finish = getattr(simulator, "finish", None)
        if finish is not None:  # the driver's last command: motion finished, at rest
            finish()
        summary = {**dict.fromkeys(RALLY_KEYS), **log.summary(), "sim": args.sim,
                   "world_options": world_options(args.sim, options),
                   **signal_summary(log.arrays, log.impacts)}  # fmt: skip
        closest = closest_approach(robot, log.arrays["q"], collision_model)
        summary["collision_distance_min"] = {
            "distance": closest.distance, "pair": [closest.first, closest.second],
            "t": closest.sample * settings.dt,
        }  # fmt: skip
        if args.json:
            save_json(args.json, summary)
        if args.log:
            save_log_arrays(args.log, log)
        if interruption is not None and interruption.signal is not None:
            print(interrupted_line(interruption, summary, [args.json, args.log]), flush=True)
            return interruption.exit_status
        figures = write_episode_figures(log, robot.model, args.plots) if args.plots else []
        print_summary(summary)
        for path in (args.json, args.log, *figures):
            if path is not None:
                print(f"wrote {path}")
        if scene is not None and args.html:
            scene.save_replay(str(args.html))  # last: a viewer failure loses nothing else
            print(f"wrote {args.html}")
        if scene is not None and args.keep_open:
            if interruption is not None:
                interruption.release()  # Ctrl-C ends the serving, as it says
            print(f"episode over; serving {scene.url} until Ctrl-C", flush=True)
            scene.keep_open()
    finally:
        if scene is not None:
            scene.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
