"""Where wbc's collision tick goes (``python bench/collision_phases.py [--quick]``).

bench/collision.py's wbc run (same robot, pairs, gains, limits, targets, closed loop), alone,
each tick split into its phases with public calls only:

* ``update``: :meth:`~wbc.Configuration.update` (the kinematics, once);
* ``collision rows``: :meth:`~wbc.constraints.CollisionAvoidance.compute_inequalities`, called
  first (the controller's own call then hits its per-revision cache);
* ``tasks``: the rest of the controller's assembly (``TickResult.timings.assembly``);
* ``limits``: :meth:`~wbc.Controller.bounds`, timed on a separate call (the controller
  computes them again inside its solve phase);
* ``solver``: ``TickResult.timings.solve`` minus ``limits``: the lexicographic solve;
* ``rest``: the command check, the history and the result.

The extra calls make each tick a little longer than bench/collision.py's: compare shares.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:
    sys.path.insert(0, str(HERE.parent))

from bench.bounded_cases import HAND, ORIENTATION_GAIN, POSITION_GAIN, POSTURE_GAIN  # noqa: E402
from bench.collision import CENTRES, DT, INFLUENCE, PAIRS, Q0, SAFETY, XI, target  # noqa: E402
from examples.panda_avoid import build  # noqa: E402

PHASES = ("update", "collision rows", "tasks", "limits", "solver", "rest")


def phases(scenario: str, ticks: int, warmup: int) -> dict[str, np.ndarray]:
    """Per phase, its time (s) at each measured tick, and ``total``, their sum."""
    import wbc
    from wbc.constraints import CollisionAvoidance

    model, geometry, _ = build()
    config = wbc.Configuration(model, Q0)
    position = wbc.PositionTask(config, HAND, gain=POSITION_GAIN)
    orientation = wbc.OrientationTask(config, HAND, gain=ORIENTATION_GAIN)
    posture = wbc.PostureTask(config, gain=POSTURE_GAIN)
    avoidance = CollisionAvoidance(model, geometry, PAIRS, SAFETY, INFLUENCE, XI)
    controller = wbc.Controller(config, [avoidance, position, orientation, posture])
    q = Q0.copy()
    times = {name: np.empty(ticks) for name in PHASES}
    for k in range(ticks + warmup):
        position.set_target(target(scenario, k))
        start = time.perf_counter()
        config.update(q)
        updated = time.perf_counter()
        avoidance.compute_inequalities(config, DT)
        rows = time.perf_counter()
        controller.bounds(config, DT)
        limits = time.perf_counter()
        result = controller.compute_velocity(config, DT)
        end = time.perf_counter()
        q = np.asarray(config.integrate(result.q_dot, DT))
        if k >= warmup:
            tick = result.timings
            split = (
                updated - start, rows - updated, tick.assembly, limits - rows,
                tick.solve - (limits - rows), (end - limits) - tick.assembly - tick.solve,
            )  # fmt: skip
            for name, value in zip(PHASES, split, strict=True):
                times[name][k - warmup] = value
    times["total"] = sum(times[name] for name in PHASES)
    return times


def report(quick: bool) -> str:
    """A markdown table: per scenario, each phase's median (us) and its share of the tick."""
    ticks, warmup = (1500, 300) if quick else (6000, 300)
    lines = [
        "| scenario | " + " | ".join(PHASES) + " | total |",
        "|---|" + "---|" * (len(PHASES) + 1),
    ]
    for scenario in CENTRES:
        times = phases(scenario, ticks, warmup)
        total = float(np.median(times["total"]))
        cells = [
            f"{np.median(times[name]) * 1e6:.1f} ({np.median(times[name]) / total:.0%})"
            for name in PHASES
        ]
        lines.append(f"| {scenario} | " + " | ".join(cells) + f" | {total * 1e6:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    print(report("--quick" in (argv if argv is not None else sys.argv[1:])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
