"""Does the out-of-reach single Panda settle? (``python bench/settle.py [--seconds 10]``)

The bench's scenario 1 (:func:`bench.bounded_cases.make_single_panda`: position > orientation >
posture toward a target 2 m away, the velocity and position limits) run closed loop for
``--seconds`` at 2 ms, wbc and embodik's prioritized velocity solver side by side in one process
(alternating in blocks of 50 ticks). Printed for each: over the last second, the median of
``|q_dot|`` (rad/s, all joints and ticks, and of the per-tick largest entry); the largest share
of ticks on which one joint's command changes sign (commands below 1e-6 rad/s count as 0); for wbc, level 0's active-set steps per tick
(median over the run); and the median tick (us) with the ratio wbc / embodik of the same run.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:
    sys.path.insert(0, str(HERE.parent))

from bench.bounded_cases import make_embodik_panda, make_single_panda  # noqa: E402

DT = 0.002
BLOCK = 50
#: Commands below this (rad/s) have no sign: a settled arm's round-off (~1e-14) is not a flip.
SIGN_DEADBAND = 1e-6


def motion_figures(commands: NDArray[np.float64], last: int) -> dict[str, float]:
    """Settling figures of a (ticks, nv) command log over its ``last`` ticks."""
    tail = commands[-last:]
    signs = np.sign(np.where(np.abs(tail) > SIGN_DEADBAND, tail, 0.0))
    flips = np.mean((signs[1:] * signs[:-1]) < 0.0, axis=0)
    return {
        "median |q_dot|": float(np.median(np.abs(tail))),
        "median max|q_dot|": float(np.median(np.abs(tail).max(axis=1))),
        "sign flips (worst joint)": float(flips.max()),
    }


def wbc_stepper(
    band: float | None = None,
) -> tuple[Callable[[], float], list[NDArray[np.float64]], list[int]]:
    wbc = make_single_panda(DT, singularity_band=band)
    commands: list[NDArray[np.float64]] = []
    steps: list[int] = []

    def step() -> float:
        start = time.perf_counter()
        wbc.config.update(wbc.q)
        result = wbc.controller.compute_velocity(wbc.config, DT)
        elapsed = time.perf_counter() - start
        commands.append(np.array(result.q_dot))
        steps.append(result.solution.levels[0].iterations)
        wbc.q = wbc.config.integrate(result.q_dot, DT)
        return elapsed

    return step, commands, steps


def embodik_stepper() -> tuple[Callable[[], float], list[NDArray[np.float64]]]:
    embodik_panda = make_embodik_panda(DT)
    commands: list[NDArray[np.float64]] = []

    def step() -> float:
        start = time.perf_counter()
        velocity = embodik_panda.command()
        elapsed = time.perf_counter() - start
        commands.append(velocity)
        embodik_panda.advance(velocity)
        return elapsed

    return step, commands


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated time")
    parser.add_argument("--no-embodik", action="store_true", help="wbc alone (no tick ratio)")
    parser.add_argument(
        "--band",
        type=float,
        default=None,
        help="wbc's singularity_band (default: the controller's; 0: exact levels)",
    )
    args = parser.parse_args(argv)
    ticks = round(args.seconds / DT)
    last = round(1.0 / DT)
    wbc_step, wbc_commands, level0_steps = wbc_stepper(args.band)
    methods: dict[str, tuple[Callable[[], float], list[NDArray[np.float64]]]] = {
        "wbc": (wbc_step, wbc_commands)
    }
    if not args.no_embodik:
        methods["embodik"] = embodik_stepper()
    times: dict[str, list[float]] = {name: [] for name in methods}
    for done in range(0, ticks, BLOCK):
        for name, (step, _) in methods.items():
            for _ in range(min(BLOCK, ticks - done)):
                times[name].append(step())
    for name, (_, commands) in methods.items():
        figures = motion_figures(np.array(commands), last)
        tick = float(np.median(times[name][last:])) * 1e6
        parts = ", ".join(f"{key} {value:.3f}" for key, value in figures.items())
        print(f"{name}: {parts}; median tick {tick:.1f} us")
    print(f"wbc level 0 active-set steps per tick: median {np.median(level0_steps):.0f}, "
          f"mean {np.mean(level0_steps):.2f}")  # fmt: skip
    if "embodik" in times:
        ratio = np.median(times["wbc"][last:]) / np.median(times["embodik"][last:])
        print(f"median tick wbc / embodik (same process): {ratio:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
