"""Where a pole beside the table makes the setter's arms collide: ``python -m experiments.collision_scan``.

A vertical pole (a box, 5 x 5 cm, standing on the table under the left arm) of a few heights is
placed at each point of a small grid; for each, the report throw runs with and without the collision avoidance, and the closest approach
of the setter's pairs (recomputed from the logged configurations) is recorded. The chosen
``collision`` scenario (:data:`experiments.setter.physics.scenarios.COLLISION_POLE`) is a pole where,
without avoidance, some pair comes within 5 mm.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from experiments.cli import OneLineParser, check_outputs
from experiments.setter.act.setter import SetterSettings
from experiments.setter.episode import run_episode
from experiments.setter.physics.scenarios import make_throw, pole_collision_model
from experiments.setter.record.collisions import closest_approach
from experiments.setter.record.storage import write_bytes_atomically
from robots import load_dual_panda


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.collision_scan",
        description="Scan pole positions beside the table; report the closest approach of the "
        "setter's collision pairs with and without collision avoidance (report throw).",
    )
    parser.add_argument("--out", type=Path, default=Path("out/results/collision_scan"),
                        help="folder for scan.md")  # fmt: skip
    parser.add_argument("--duration", type=float, default=4.0, help="simulated seconds each")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not 0.0 < args.duration <= 60.0:
        parser.error(f"--duration must be in (0, 60] s, got {args.duration}")
    check_outputs(parser, folders=[("--out", args.out)])
    robot = load_dual_panda()
    throw = make_throw("report", 1.0, 0)
    lines = ["| pole x, y (m) | height (m) | closest without (mm) | closest with (mm) | "
             "bounces with |", "| --- | --- | --- | --- | --- |"]  # fmt: skip
    for x, y in ((0.10, -0.70), (0.15, -0.65)):
        for height in (0.33, 0.35, 0.37):
            row = [f"{x:.2f}, {y:.2f}", f"{height:.2f}"]
            for avoid in (False, True):
                model = pole_collision_model(robot, (x, y), height)
                settings = SetterSettings(collision_avoidance=avoid)
                log = run_episode(robot, throw, settings, duration=args.duration,
                                  record_conditions=False, collision_model=model)  # fmt: skip
                closest = closest_approach(robot, log.arrays["q"], model)
                row.append(f"{closest.distance * 1e3:.1f} ({closest.first}-{closest.second})")
            row.append(str(len(log.impacts)))
            lines.append("| " + " | ".join(row) + " |")
            print(lines[-1], flush=True)
    write_bytes_atomically(args.out / "scan.md", ("\n".join(lines) + "\n").encode())
    print(f"wrote {args.out / 'scan.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
