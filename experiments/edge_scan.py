"""How the ``edge`` throw was found: ``python -m experiments.edge_scan``.

The report's throw family p0 = (1.5, 0, 1.5), v0 = (v_x, 0, 0.85) is scanned over v_x: a slower
v_x meets the paddle farther out (+x). For each throw the planner's impact point is computed
from the home paddle centre and the setter's reachability probe (the hierarchy itself, normal
first, bounded QP, 2 s from home) reports how close it gets to the point while facing the
desired normal. The grip's reach ends where the probe's position error leaves zero; ``edge``
(v_x = -0.40) lies 5 cm beyond it. Writes ``scan.md`` and ``scan.csv`` into ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from experiments.cli import OUT, OneLineParser, check_outputs
from experiments.setter.record.storage import write_bytes_atomically


def scan(vx_values: Sequence[float]) -> list[dict[str, float]]:
    """One row per v_x: impact point, distances, probe errors."""
    from experiments.setter.act.setter import BallSetter, SetterSettings
    from experiments.setter.physics.ball import BallState
    from experiments.setter.plan.planner import plan_impact
    from experiments.setter.studies.sweep import get_robot

    setter = BallSetter(get_robot(), SetterSettings(), 1.0)
    rows = []
    for vx in vx_values:
        ball = BallState(np.array([1.5, 0.0, 1.5]), np.array([vx, 0.0, 0.85]))
        plan = plan_impact(ball, setter.home_center, 1.0, 1.5)
        if plan is None:
            continue
        reachable, position_error, normal_error = setter.check_reachable(
            plan.point, plan.desired_normal
        )
        rows.append(
            {
                "v0_x": float(vx),
                "impact_x": float(plan.point[0]),
                "impact_z": float(plan.point[2]),
                "distance_from_bases_midpoint": float(np.linalg.norm(plan.point - [0, 0, 1])),
                "probe_position_error": position_error,
                "probe_normal_error": normal_error,
                "reachable": reachable,
            }
        )
    return rows


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = OneLineParser(
        prog="python -m experiments.edge_scan",
        description="How the edge throw was found: the report's throw family scanned over "
        "v_x, each impact point probed with the setter's reachability check. Writes scan.md "
        "and scan.csv into --out.",
    )
    parser.add_argument("--out", type=Path, default=OUT / "edge_scan", help="output folder")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    parser = build_parser()
    args = parser.parse_args(argv)
    check_outputs(parser, folders=[("--out", args.out)])
    from experiments.setter.studies.checkpoint import rows_to_csv

    rows = scan(np.round(np.arange(-0.60, -0.345, 0.01), 3).tolist())
    lines = [
        "Throws p0 = (1.5, 0, 1.5), v0 = (v_x, 0, 0.85), g = 1; probe = the setter's "
        "reachability check (normal first, 2 s from home).\n",
        "| v0_x | impact x | impact z | distance from bases' midpoint (m) "
        "| probe position error (m) | probe normal error (rad) | reachable |",
        "| ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['v0_x']:.2f} | {r['impact_x']:.3f} | {r['impact_z']:.3f} "
            f"| {r['distance_from_bases_midpoint']:.3f} | {r['probe_position_error']:.4f} "
            f"| {r['probe_normal_error']:.4f} | {r['reachable']} |"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    write_bytes_atomically(args.out / "scan.md", ("\n".join(lines) + "\n").encode())
    write_bytes_atomically(args.out / "scan.csv", rows_to_csv(rows))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
