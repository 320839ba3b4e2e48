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
With embodik installed (the ``bench`` extra) its tick on the same scene takes turns with wbc's
in blocks of 50, and the table also gives the part of wbc's tick outside the solver
(``update``, ``collision rows``, ``tasks``, ``rest``) against embodik's whole tick.
"""

from __future__ import annotations

import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:
    sys.path.insert(0, str(HERE.parent))

from bench.bounded_cases import HAND, ORIENTATION_GAIN, POSITION_GAIN, POSTURE_GAIN  # noqa: E402
from bench.collision import CENTRES, DT, INFLUENCE, PAIRS, Q0, SAFETY, XI, target  # noqa: E402
from examples.panda_avoid import build  # noqa: E402

PHASES = ("update", "collision rows", "tasks", "limits", "solver", "rest")
OUTSIDE_SOLVER = ("update", "collision rows", "tasks", "rest")
BLOCK = 50


def phases(
    scenario: str, ticks: int, warmup: int, beside: Callable[[], float] | None = None
) -> dict[str, np.ndarray]:
    """Per phase, its time (s) at each measured tick, and ``total``, their sum; with
    ``beside`` (a timed tick of another method), ``BLOCK`` of its ticks after every ``BLOCK`` of
    wbc's, their times as ``beside``."""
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
    other: list[float] = []
    for k in range(ticks + warmup):
        if beside is not None and k % BLOCK == 0:
            for _ in range(BLOCK):
                elapsed = beside()
                if k >= warmup:
                    other.append(elapsed)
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
    if beside is not None:
        times["beside"] = np.array(other)
    return times


def report(quick: bool) -> str:
    """A markdown table: per scenario, each phase's median (us) and its share of the tick (and
    embodik's tick beside it, when embodik is installed)."""
    ticks, warmup = (1500, 300) if quick else (6000, 300)
    try:
        from bench.collision import embodik_urdf, make_embodik
    except ImportError:  # the bench extra is not installed
        make_embodik = None  # type: ignore[assignment]
    extra = " embodik | outside the solver / embodik |" if make_embodik else ""
    lines = [
        "| scenario | " + " | ".join(PHASES) + " | total |" + extra,
        "|---|" + "---|" * (len(PHASES) + 1 + (2 if make_embodik else 0)),
    ]
    with tempfile.TemporaryDirectory() as folder:
        for scenario in CENTRES:
            beside = (
                make_embodik(scenario, embodik_urdf(Path(folder))).step if make_embodik else None
            )
            times = phases(scenario, ticks, warmup, beside)
            total = float(np.median(times["total"]))
            cells = [
                f"{np.median(times[name]) * 1e6:.1f} ({np.median(times[name]) / total:.0%})"
                for name in PHASES
            ]
            line = f"| {scenario} | " + " | ".join(cells) + f" | {total * 1e6:.1f} |"
            if beside is not None:
                embodik = float(np.median(times["beside"]))
                outside = float(np.median(sum(times[name] for name in OUTSIDE_SOLVER)))
                line += f" {embodik * 1e6:.1f} | {outside / embodik:.2f} |"
            lines.append(line)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    print(report("--quick" in (argv if argv is not None else sys.argv[1:])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
