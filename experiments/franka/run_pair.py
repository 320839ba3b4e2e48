"""A whole run on a pair (``set_ball --robot-ip LEFT RIGHT``): connect, configure, home, set,
stop, and write what happened, whatever ends it.

:func:`run_pair` starts both arm processes, configures both arms (collision thresholds, joint
impedance, each arm's share of the paddle through ``set_load``), homes them to the setter's
start through their own arm processes, then runs the episode through :class:`PairWorld`. Ctrl-C,
SIGTERM, a stop of either arm or any exception: both arms ramp to zero within their limits and
finish their motions, the arm processes write their cycle logs, and the summary is written with
``ended`` (``completed``, ``interrupted``, ``stopped``, ``failed``) and, per arm, how its motion
ended, ``success_rate_min`` and ``cycle_compute_p99`` (s, from the state's arrival in the cycle
to the command's return).
"""

from __future__ import annotations

import gc
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from experiments.setter.errors import ScenarioError
from robots import DualPanda
from robots.dual_panda import PADDLE_MASS

from .arm_process import ArmConnection
from .arm_state import ARMS
from .backend import ArmConfiguration, Load, RobotModel
from .errors import RobotStoppedError
from .fr3_backend import RealtimeKernelError
from .homing import home
from .limits import arm_limits
from .pair import ArmPair
from .pair_world import PairWorld, RunInterruptedError, StopSignals
from .panda import CARTESIAN_THRESHOLDS, FRANKA_STIFFNESS, JOINT_THRESHOLDS

#: Cycles logged per arm beyond the episode's own (homing, braking, margins), s at 1 kHz.
LOG_MARGIN = 120.0
#: The first cycles of a motion left out of ``success_rate_min``: libfranka's rate is the share
#: of the last 100 commands that arrived, so it starts from 0 (s).
RATE_WARMUP = 0.1


@dataclass(frozen=True)
class PairOptions:
    """A pair run's options: the two ``addresses`` (left, right), the robots' ``model``, whether
    real time is enforced (``realtime``), the cycle logs' folder, and the stall test hook."""

    addresses: tuple[str, str]
    model: RobotModel = RobotModel.FR3
    realtime: bool = True
    log_folder: Path = Path("out") / "pair"
    stall: tuple[float, float] | None = None


def paddle_load(robot: DualPanda) -> Load:
    """Each arm's share of the paddle: half its mass (:data:`robots.dual_panda.PADDLE_MASS`) at
    the paddle's centre, ``paddle_radius`` along the hand's approach axis, as a thin disk."""
    mass, r = 0.5 * PADDLE_MASS, robot.paddle_radius
    axial, transverse = 0.5 * mass * r * r, 0.25 * mass * r * r
    inertia = ((transverse, 0.0, 0.0), (0.0, transverse, 0.0), (0.0, 0.0, axial))
    return Load(mass, (0.0, 0.0, r), inertia)


def arm_summary(path: Path, ending: Any) -> dict[str, Any]:
    """One arm's figures from its cycle log: cycles, ``success_rate_min`` (after the first
    :data:`RATE_WARMUP` s of each motion), ``cycle_compute_p99`` (s) and how it ended."""
    summary: dict[str, Any] = {"ending": None if ending is None else ending.as_dict()}
    if not path.exists():
        return {**summary, "cycles": 0, "success_rate_min": None, "cycle_compute_p99": None}
    data = np.load(path)
    cycles, columns = data["cycles"], list(data["columns"])
    if len(cycles) == 0:
        return {**summary, "cycles": 0, "success_rate_min": None, "cycle_compute_p99": None}
    motion = cycles[:, columns.index("motion")]
    clock = cycles[:, columns.index("time")]
    warm = np.zeros(len(cycles), dtype=bool)
    for m in np.unique(motion):
        rows = motion == m
        warm[rows] = clock[rows] - clock[rows][0] >= RATE_WARMUP
    rates = cycles[warm, columns.index("success_rate")]
    compute = cycles[:, columns.index("compute")]
    return {
        **summary,
        "cycles": len(cycles),
        "success_rate_min": float(np.min(rates)) if rates.size else None,
        "cycle_compute_p99": float(np.percentile(compute, 99)),
        "log": str(path),
    }


def run_pair(
    options: PairOptions,
    robot: DualPanda,
    dt: float,
    episode: Callable[[PairWorld], Any],
    duration: float,
    ball: Any = None,
    camera: Any = None,
    seed: int = 0,
) -> tuple[str, dict[str, Any], Any]:
    """Run ``episode(world)`` on the pair (module docstring). Returns ``ended``, the pair's part
    of the summary and the episode's log (None when it did not end by itself)."""
    connections = [
        ArmConnection(arm, address, options.model, options.realtime)
        for arm, address in zip(ARMS, options.addresses, strict=True)
    ]
    capacity = math.ceil((duration + LOG_MARGIN) * 1000.0)
    pair = ArmPair(connections, options.log_folder, capacity)
    configuration = ArmConfiguration(
        JOINT_THRESHOLDS, CARTESIAN_THRESHOLDS, FRANKA_STIFFNESS, paddle_load(robot)
    )
    part: dict[str, Any] = {"robot_model": str(options.model), "realtime": options.realtime}
    ended, log, world = "completed", None, None
    with StopSignals() as signals:
        try:
            pair.start()
            pair.configure([configuration, configuration])
            signals.check()
            homing = home(pair, robot.q_home, arm_limits(options.model))
            part["homing"] = {"duration": homing.duration, "error": homing.error}
            print(
                f"homed both arms in {homing.duration:.1f} s (largest joint error "
                f"{homing.error:.4f} rad); running for {duration:g} s",
                flush=True,
            )
            signals.check()
            world = PairWorld(pair, dt, signals, ball, camera, seed, options.stall)
            # what exists now (the models, the compiled kernels, the warm-up's garbage) leaves
            # the collector's generations: a full collection during the set scans only what the
            # set allocates (a full one over everything took ~0.1 s, a stalled setter)
            gc.collect()
            gc.freeze()
            try:
                log = episode(world)  # an arm's stop or a signal ends it, with its log
            finally:
                gc.unfreeze()
            if world.halt is not None:
                raise world.halt
            world.finish()
        except RunInterruptedError as interrupted:
            ended, part["signal"] = "interrupted", interrupted.name
        except RobotStoppedError as stopped:
            ended = "stopped"
            part["stop"] = {"arm": stopped.arm, "reason": str(stopped.reason),
                            "message": stopped.message}  # fmt: skip
        except (RealtimeKernelError, ScenarioError):
            raise
        except Exception as error:  # any other failure: the arms still stop, the JSON is written
            ended, part["error"] = "failed", f"{type(error).__name__}: {error}"
        finally:
            endings = pair.stop_motion()
            pair.close()
    part["arms"] = {
        arm: arm_summary(path, ending)
        for arm, path, ending in zip(ARMS, pair.log_paths, endings, strict=True)
    }
    if world is not None:
        part["pair_ticks"], part["pair_impacts"] = world.ticks, world.impacts
        part["setter_time_max"] = world.setter_time_max
    return ended, part, log


def exit_status(ended: str, signal_name: str | None) -> int:
    """0 for a completed run, 130 after SIGINT, 143 after SIGTERM, 1 otherwise."""
    if ended == "completed":
        return 0
    if ended == "interrupted":
        return 130 if signal_name == "SIGINT" else 143
    return 1


def addresses(values: Sequence[str]) -> tuple[str, str]:
    """The two addresses, left then right."""
    if len(values) != 2:
        raise ScenarioError(f"--robot-ip takes two addresses (left, right), got {len(values)}")
    return values[0], values[1]
