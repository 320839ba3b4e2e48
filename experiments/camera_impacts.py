"""Impacts from the camera against the world's (issue 38): ``python -m experiments.camera_impacts``.

One seeded rally (``make_throw("random", 9.81, seed)``, apex 0.6 m above each impact, Panda
limits) seen by a 3 mm / 100 Hz camera with ``--latency`` and ``--drop``, in ``--sim kinematic``
or ``mujoco``, the world's restitution ``--world-restitution`` against the setter's 0.8. The
belief finds the impacts itself (docs/sensing.md); this script then pairs each world impact
(the log's, over the control ticks) with the nearest one found and writes ``camera_impacts.json`` into ``--out``: the
counts (world, found, late, unpaired), the found minus the world's times (ms) and the online
restitution estimate after ``--bounces`` bounces against the world's.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.cli import OUT, OneLineParser, check_duration, check_outputs, count, natural
from experiments.setter.record.storage import save_json

#: A found impact this close (s) to a world impact is that impact.
PAIRING = 0.01


def run(args: argparse.Namespace) -> dict[str, Any]:
    """The rally and its comparison (module docstring)."""
    from experiments.mujoco.options import SimOptions
    from experiments.mujoco.signals import make_simulator
    from experiments.setter.act.setter import SetterSettings
    from experiments.setter.physics.ball import BallWorld
    from experiments.setter.physics.scenarios import make_throw
    from experiments.setter.plan.set_plan import SetGoal
    from experiments.setter.rally_episode import RallyOptions, start_rally_episode
    from experiments.setter.sense.sensing import CameraSettings
    from experiments.setter.stats import TABLE_TOP
    from experiments.setter.studies.sweep import setter_models

    models, settings = setter_models(), SetterSettings()
    model = BallWorld(gravity=9.81, restitution=0.8)
    options = SimOptions(args.world_restitution)
    simulator = make_simulator(args.sim, models.robot, model, settings.dt, options)
    camera = CameraSettings(0.003, 100.0, args.latency, args.drop)
    log = start_rally_episode(
        models.robot, make_throw("random", 9.81, args.seed),
        RallyOptions(SetGoal(height=0.6), camera, args.seed), settings, model, args.duration,
        stop_below=TABLE_TOP, simulator=simulator, collision_model=models.collision_model,
    ).finish()  # fmt: skip
    control_end = log.ticks * settings.dt  # the belief senses the control ticks, not the braking
    world = [float(impact["t"]) for impact in log.impacts if impact["t"] < control_end]
    found = log.found_impacts
    offsets = [
        min((f["t"] - t for f in found), key=abs, default=math.inf) for t in world
    ]  # found minus world (s)
    paired = [offset for offset in offsets if abs(offset) <= PAIRING]
    estimates = log.restitution_estimates
    e_world = 0.8 if args.world_restitution is None else args.world_restitution
    after = estimates[args.bounces - 1] if len(estimates) >= args.bounces else None
    return {
        "sim": args.sim, "seed": args.seed, "duration": args.duration, "latency": args.latency,
        "drop": args.drop, "ended": log.ended, "world_impacts": len(world),
        "found_impacts": len(found), "late": sum(1 for f in found if f["late"]),
        "unpaired_world": len(world) - len(paired),
        "offset_ms": {q: 1e3 * float(np.percentile(paired, p)) if paired else None
                      for q, p in (("min", 0), ("median", 50), ("max", 100))},
        "restitution_world": e_world, "bounces": args.bounces,
        "restitution_estimate": after,
        "restitution_error": None if after is None else after - e_world,
        "sets": log.summary()["consecutive_sets"],
    }  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.camera_impacts",
        description="A camera rally: the impacts the belief finds against the world's, and the "
        "restitution from the frames. Writes camera_impacts.json into --out.",
    )
    parser.add_argument("--sim", choices=("kinematic", "mujoco"), default="kinematic")
    parser.add_argument("--seed", type=natural, default=0, help="the throw's and camera's seed")
    parser.add_argument("--duration", type=float, default=12.0, help="rally (s)")
    parser.add_argument("--latency", type=float, default=0.02, help="camera latency (s)")
    parser.add_argument("--drop", type=float, default=0.05, help="share of frames dropped")
    parser.add_argument("--world-restitution", type=float, default=0.75, help="the world's")
    parser.add_argument("--bounces", type=count, default=10, help="bounces before the check")
    parser.add_argument("--out", type=Path, default=OUT / "camera_impacts", help="output folder")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    parser = build_parser()
    args = parser.parse_args(argv)
    check_duration(parser, args.duration, 0.002)
    if not (math.isfinite(args.latency) and args.latency >= 0):
        parser.error(f"--latency must be a finite number >= 0, got {args.latency}")
    if not 0.0 <= args.drop < 1.0:
        parser.error(f"--drop must lie in [0, 1), got {args.drop}")
    if not 0.0 <= args.world_restitution <= 1.0:
        parser.error(f"--world-restitution must lie in [0, 1], got {args.world_restitution}")
    check_outputs(parser, folders=[("--out", args.out)])
    args.out.mkdir(parents=True, exist_ok=True)
    result = run(args)
    save_json(args.out / "camera_impacts.json", result)
    for key, value in result.items():
        print(f"{key:24s} {value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
