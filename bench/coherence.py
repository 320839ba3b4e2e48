"""What temporal coherence saves in the setter's collision rows
(``python bench/coherence.py [--duration 20] [--passes 3]``).

Runs the report throw (kinematic world, defaults) for ``--duration`` s, then replays its logged
configurations through two :class:`~wbc.constraints.CollisionAvoidance` of the setter's pairs,
coherence on and off, in alternating passes in one process. Prints the median time per
configuration (us) of ``Configuration.update`` alone and of update plus the rows for each, the
ratio on / off of the rows' share, the share of configurations with no pair to measure, and
checks that both give the same rows on every configuration.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:
    sys.path.insert(0, str(HERE.parent))

from experiments.setter.episode import run_episode  # noqa: E402
from experiments.setter.physics.scenarios import make_throw  # noqa: E402
from robots import load_dual_panda, setter_collision_model  # noqa: E402
from wbc import Configuration  # noqa: E402
from wbc.constraints import CollisionAvoidance  # noqa: E402

DT = 0.002


def timed_pass(
    config: Configuration, positions: NDArray[np.float64], avoidance: CollisionAvoidance | None
) -> float:
    """Seconds per configuration of ``config.update`` (and the rows, if ``avoidance``)."""
    start = time.perf_counter()
    for q in positions:
        config.update(q)
        if avoidance is not None:
            avoidance.compute_inequalities(config, DT)
    return (time.perf_counter() - start) / len(positions)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="report throw (s)")
    parser.add_argument("--passes", type=int, default=3, help="alternating passes")
    args = parser.parse_args(argv)
    robot = load_dual_panda()
    log = run_episode(robot, make_throw("report", 1.0), duration=args.duration)
    positions = np.asarray(log.arrays["q"])
    geometry = setter_collision_model(robot)
    on = CollisionAvoidance(robot.model, geometry)
    off = CollisionAvoidance(robot.model, geometry, coherence=False)
    config = Configuration(robot.model)
    idle = 0
    for q in positions:  # the same rows, and how often no pair needs measuring
        config.update(q)
        rows_on, bounds_on = on.compute_inequalities(config, DT)
        idle += on.pairs_examined == 0
        rows_off, bounds_off = off.compute_inequalities(config, DT)
        if not (np.array_equal(rows_on, rows_off) and np.array_equal(bounds_on, bounds_off)):
            print("coherence changed the rows", file=sys.stderr)
            return 1
    times: dict[str, list[float]] = {"update": [], "on": [], "off": []}
    for _ in range(args.passes):
        times["update"].append(timed_pass(config, positions, None))
        times["on"].append(timed_pass(config, positions, on))
        times["off"].append(timed_pass(config, positions, off))
    update, with_on, with_off = (float(np.median(times[k])) for k in ("update", "on", "off"))
    print(f"{len(positions)} configurations, {len(on.pairs)} pairs; rows identical")
    print(f"update alone {1e6 * update:.1f} us; update + rows: coherence on {1e6 * with_on:.1f} "
          f"us, off {1e6 * with_off:.1f} us")  # fmt: skip
    print(f"rows' share on / off: {(with_on - update) / (with_off - update):.3f}; "
          f"no pair to measure on {idle / len(positions):.1%} of configurations")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
