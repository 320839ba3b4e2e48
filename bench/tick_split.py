"""Where the dual-Panda control tick spends its time, part by part (``python -m bench.tick_split``).

The bench's 4-level dual-Panda stack (``bench/scenario.py``), with the model's limits at 500 Hz
and with the Panda's motion limit at 1 kHz; the parts of :meth:`wbc.Controller.compute_velocity`
are called one by one, as it calls them, and timed: the assembly, the limits' Python pre-pass
(:meth:`wbc.limits.LimitTable.prepare` and the box's arrays; the table itself is evaluated inside
the solver's compiled call), the solver (and of it the time inside its one compiled call,
:func:`wbc.solver.tick.solve_tick`, measured by a wrapper; the rest is the solver's Python), and
the tail (the command, the history, the per-level times). ``Controller.bounds`` (the pre-pass and
the table's kernel in a call of its own, as a caller outside the tick gets the box) is timed
after each tick. Medians over ``--ticks`` ticks after 200 warm-up ticks, in microseconds; on a
shared machine read the shares, not the figures.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

import wbc.solver.lexicographic as lexicographic
from bench.scenario import DT, dual_panda_case, make_wbc
from robots.panda_limits import panda_motion_limit
from wbc import Box, Controller

PARTS = (
    "assembly", "bounds (pre-pass)", "solver", "solver inside solve_tick", "solver Python",
    "tail", "Controller.bounds alone",
)  # fmt: skip
WARM = 200


def _timed(function: Callable[..., Any], spent: list[float]) -> Callable[..., Any]:
    def timed(*args: Any) -> Any:
        start = time.perf_counter()
        result = function(*args)
        spent[0] += time.perf_counter() - start
        return result

    return timed


def split(motion: bool, ticks: int) -> dict[str, float]:
    """The median of every part (us) over ``ticks`` ticks (after :data:`WARM`)."""
    setup = make_wbc(dual_panda_case(), "qp")
    dt = DT
    if motion:
        setup.controller = Controller(
            setup.config, setup.tasks.stack(4), limits=[panda_motion_limit(setup.config.model)]
        )
        dt = 0.001
    controller = setup.controller
    inside = [0.0]
    entry = lexicographic.solve_tick
    lexicographic.solve_tick = _timed(entry, inside)
    rows = []
    try:
        for tick in range(WARM + ticks):
            setup.set_targets()
            setup.config.update(setup.q)
            start = time.perf_counter()
            problem = controller._assembly.assemble(setup.config, dt)
            assembled = time.perf_counter()
            if controller._limit_table.has_pre_pass:
                controller._limit_table.prepare(setup.config, dt, controller.history)
            bounds = Box(np.empty(controller.nv), np.empty(controller.nv))
            bounded = time.perf_counter()
            before = inside[0]
            solution = controller._solve(problem, bounds, dt, setup.config)
            solved = time.perf_counter()
            q_dot, _ = controller._command(solution, bounds)
            controller.history.record(q_dot, dt)
            solution.solve_times  # noqa: B018 (the tick's per-level times, as the controller reads them)
            done = time.perf_counter()
            controller.bounds(setup.config, dt)
            alone = time.perf_counter() - done
            setup.q = setup.config.integrate(q_dot, dt)
            setup.t += dt
            if tick >= WARM:
                compiled = inside[0] - before
                rows.append(
                    (assembled - start, bounded - assembled, solved - bounded, compiled,
                     solved - bounded - compiled, done - solved, alone)
                )  # fmt: skip
    finally:
        lexicographic.solve_tick = entry
    medians = np.median(np.array(rows), axis=0) * 1e6
    return dict(zip(PARTS, medians.tolist(), strict=True))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ticks", type=int, default=2000, help="ticks measured (>= 10)")
    args = parser.parse_args(argv)
    if args.ticks < 10:
        parser.error(f"--ticks must be at least 10, got {args.ticks}")
    for motion in (False, True):
        parts = split(motion, args.ticks)
        scene = "Panda motion limit, 1 kHz" if motion else "model's limits, 500 Hz"
        print(f"dual Panda, 4 levels, {scene} (median us):")
        for name, value in parts.items():
            print(f"  {name:26s} {value:7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
