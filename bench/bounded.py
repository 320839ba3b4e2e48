"""Bench of the bounded scenarios (``python bench/bounded.py [--quick] [--scenario N ...]
[--episode-dt S] [--episode-duration S]``): ticks where the box binds. Every figure is measured side by side in one process, the methods alternating in blocks;
medians, p95 and p99 in microseconds, ratios of medians from the same run.

1. single Panda, target out of reach (velocity limits saturate): wbc vs embodik vs pink;
2. random bounded 4-level problems (14 variables, rows 6/2/3/14) with a reused solver vs DAQP's
   prioritized mode (a speed anchor: not exactly lexicographic);
3. the dual Panda's moving targets under the Panda's MotionLimit at 1 kHz;
4. the g = 9.81 ball episode (the report throw, the setter's defaults but ``dt``: 2 ms and 10 s
   by default; issue 37's figure is ``--episode-dt 0.001 --episode-duration 30``) vs pink's
   tick on the dual Panda's moving targets (in blocks of 50 ticks between the episode's,
   through its observer): the control tick (targets, ``compute_velocity``, configuration
   update: what pink's tick does) and the whole episode step (also the ball, contacts and
   replanning), with the share of control ticks over 1 ms;
5. one bounded level vs one warm ProxQP of the same size (the single Panda's levels).
"""

from __future__ import annotations

import argparse
import ctypes
import sys
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:
    sys.path.insert(0, str(HERE.parent))

from bench.bounded_cases import (  # noqa: E402
    FAR_TARGET,
    HAND,
    make_embodik_panda,
    make_single_panda,
    random_bounded_problem,
    single_panda_model,
)
from wbc import LevelStatus, LexicographicSolver  # noqa: E402

Stats = dict[str, float]
#: Ticks each method runs before the next takes over (scenario 4: episode and pink).
BLOCK = 50


def stats(values: list[float]) -> Stats:
    a = np.asarray(values) * 1e6
    return {"median": float(np.median(a)), "p95": float(np.percentile(a, 95)),
            "p99": float(np.percentile(a, 99))}  # fmt: skip


def alternate(
    steps: dict[str, Callable[[], float]], ticks: int, warmup: int, block: int
) -> dict[str, Stats]:
    times: dict[str, list[float]] = {name: [] for name in steps}
    done = 0
    while done < ticks + warmup:
        for name, step in steps.items():
            for k in range(done, min(done + block, ticks + warmup)):
                elapsed = step()
                if k >= warmup:
                    times[name].append(elapsed)
        done += block
    return {name: stats(values) for name, values in times.items()}


class LevelCount:
    """Share of levels by status (reaching the QP = active set or ProxQP)."""

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter()

    def add(self, levels: Any) -> None:
        for level in levels:
            self.counts[level.status.value] += 1

    def line(self) -> str:
        total = sum(self.counts.values()) or 1
        bounded = (
            self.counts[LevelStatus.SOLVED_ACTIVE_SET.value]
            + self.counts[LevelStatus.SOLVED_QP.value]
        )
        parts = ", ".join(f"{k} {v / total:.1%}" for k, v in sorted(self.counts.items()))
        return f"levels reaching the QP (active set or ProxQP): {bounded / total:.1%} ({parts})"


def single_panda(ticks: int, warmup: int, block: int) -> tuple[dict[str, Stats], str]:
    import pink
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask, PostureTask

    dt = 0.002
    wbc = make_single_panda(dt)
    count = LevelCount()

    def wbc_step() -> float:
        start = time.perf_counter()
        wbc.config.update(wbc.q)
        result = wbc.controller.compute_velocity(wbc.config, dt)
        elapsed = time.perf_counter() - start
        count.add(result.solution.levels)
        wbc.q = wbc.config.integrate(result.q_dot, dt)
        return elapsed

    embodik_panda = make_embodik_panda(dt)
    model, q0, _ = single_panda_model()
    rotation = np.array(wbc.config.get_transform_frame_to_world(HAND).rotation)

    def embodik_step() -> float:
        start = time.perf_counter()
        velocity = embodik_panda.command()
        elapsed = time.perf_counter() - start
        embodik_panda.advance(velocity)
        return elapsed

    configuration = pink.Configuration(model, model.createData(), q0)
    import pinocchio as pin

    frame = FrameTask(HAND, position_cost=1.0, orientation_cost=1e-2, gain=20.0 * dt)
    frame.set_target(pin.SE3(rotation, FAR_TARGET))
    posture = PostureTask(cost=1e-4, gain=10.0 * dt)
    posture.set_target(q0)
    limits = [ConfigurationLimit(model), VelocityLimit(model)]
    q_p = [q0.copy()]
    pink_failures = [0]

    def pink_step() -> float:
        start = time.perf_counter()
        configuration.update(q_p[0])
        try:
            velocity = pink.solve_ik(
                configuration, [frame, posture], dt, solver="proxqp", limits=limits,
                safety_break=False,
            )  # fmt: skip
        except pink.exceptions.NoSolutionFound:
            pink_failures[0] += 1
            velocity = np.zeros(model.nv)
        elapsed = time.perf_counter() - start
        q_p[0] = configuration.integrate(velocity, dt)
        return elapsed

    figures = alternate(
        {"wbc": wbc_step, "embodik": embodik_step, "pink": pink_step}, ticks, warmup, block
    )
    return figures, f"{count.line()}; pink found no solution on {pink_failures[0]} ticks"


def random_problems(count: int, repeats: int) -> tuple[dict[str, Stats], str]:
    import daqp

    rng = np.random.default_rng(12)
    problems = [random_bounded_problem(rng) for _ in range(count)]
    solver = LexicographicSolver()
    levels_count = LevelCount()
    stacked = []
    for levels, lower, upper in problems:
        A = np.vstack([a for a, _ in levels])
        b = np.concatenate([v for _, v in levels])
        n = A.shape[1]
        breaks = (n + np.cumsum([a.shape[0] for a, _ in levels])).astype(ctypes.c_int)
        stacked.append((A, np.concatenate([upper, b]), np.concatenate([lower, b]),
                        np.zeros(n + A.shape[0], dtype=ctypes.c_int),
                        np.concatenate([[n], breaks]).astype(ctypes.c_int), n))  # fmt: skip
    index = [0, 0]

    def wbc_step() -> float:
        levels, lower, upper = problems[index[0] % count]
        index[0] += 1
        start = time.perf_counter()
        result = solver.solve(levels, lower, upper)
        elapsed = time.perf_counter() - start
        levels_count.add(result.levels)
        return elapsed

    def daqp_step() -> float:
        A, high, low, sense, breaks, n = stacked[index[1] % count]
        index[1] += 1
        start = time.perf_counter()
        daqp.solve(1e-9 * np.eye(n), np.zeros(n), A, high, low, sense, breaks)
        return time.perf_counter() - start

    figures = alternate(
        {"wbc": wbc_step, "daqp_prioritized": daqp_step}, count * repeats, count, count
    )
    return figures, levels_count.line()


def motion_limits(ticks: int, warmup: int) -> tuple[dict[str, Stats], str]:
    from bench.scenario import dual_panda_case, make_wbc, timed_wbc_tick
    from robots.panda_limits import panda_motion_limit
    from wbc import Controller

    setup = make_wbc(dual_panda_case(), "qp")
    setup.controller = Controller(
        setup.config, setup.tasks.stack(4), limits=[panda_motion_limit(setup.config.model)]
    )
    dt = 0.001
    count = LevelCount()

    def step() -> float:
        elapsed, _, result = timed_wbc_tick(setup, dt)
        count.add(result.solution.levels)
        return elapsed

    return alternate({"wbc_motion_1khz": step}, ticks, warmup, ticks), count.line()


def episode(duration: float, dt: float = 0.002) -> tuple[dict[str, Stats], str]:
    from bench.scenario import dual_panda_case, make_pink, timed_pink_tick
    from experiments.setter.act.setter import SetterSettings
    from experiments.setter.episode import run_episode
    from experiments.setter.physics.ball import BallWorld
    from experiments.setter.physics.scenarios import make_throw
    from robots.dual_panda import load_dual_panda

    pink_setup = make_pink(dual_panda_case())
    pink_times: list[float] = []

    def pink_ticks(count: int, record: bool = True) -> None:
        for _ in range(count):
            elapsed = timed_pink_tick(pink_setup)
            if record:
                pink_times.append(elapsed)

    ticks = [0]

    def alternate_with_pink(t: float, setter: Any, ball: Any) -> None:
        """The episode's observer: after every ``BLOCK`` episode ticks, ``BLOCK`` pink ticks
        (the episode times its own ticks without the observer)."""
        ticks[0] += 1
        if ticks[0] % BLOCK == 0:
            pink_ticks(BLOCK)

    pink_ticks(200, record=False)  # warm-up
    log = run_episode(load_dual_panda(), make_throw("report", 9.81), SetterSettings(dt=dt),
                      BallWorld(gravity=9.81), duration=duration,
                      observer=alternate_with_pink)  # fmt: skip
    control = log.arrays["control_time"]
    figures = {"episode_control_tick_g9.81": stats(list(control)),
               "episode_step_g9.81": stats(list(log.arrays["tick_time"])),
               "pink_dual_panda_tick": stats(pink_times)}  # fmt: skip
    pink = figures["pink_dual_panda_tick"]["median"]
    control_figures = figures["episode_control_tick_g9.81"]
    note = (
        f"dt {dt * 1e3:g} ms, {duration:g} s, {control.shape[0]} ticks; control tick median / "
        f"pink median {control_figures['median'] / pink:.3f}, p99 / pink median "
        f"{control_figures['p99'] / pink:.3f}; control ticks over 1 ms: "
        f"{np.mean(control > 1e-3):.2%} ({int(np.sum(control > 1e-3))})"
    )
    return figures, note


SCENARIOS = (1, 2, 3, 4)


def report(
    quick: bool,
    scenarios: tuple[int, ...] = SCENARIOS,
    episode_dt: float = 0.002,
    episode_duration: float | None = None,
) -> str:
    """The bounded scenarios' markdown section (``scenarios``: which of them; scenario 4's
    episode at ``episode_dt`` s for ``episode_duration`` s, 3 or 10 s by ``quick`` when None)."""
    ticks, warmup = (600, 100) if quick else (4000, 300)
    lines = [
        "## Bounded scenarios (`python bench/bounded.py" + (" --quick" if quick else "") + "`)",
        "",
    ]

    def table(title: str, figures: dict[str, Stats], note: str, base: str) -> None:
        lines.extend([f"### {title}", "", note, "", "| method | median us | p95 us | p99 us | median / " + base + " |",
                      "|---|---|---|---|---|"])  # fmt: skip
        for name, s in figures.items():
            ratio = s["median"] / figures[base]["median"] if base in figures else float("nan")
            lines.append(
                f"| {name} | {s['median']:.1f} | {s['p95']:.1f} | {s['p99']:.1f} | {ratio:.2f} |"
            )
        lines.append("")

    if 1 in scenarios:
        figures, note = single_panda(ticks, warmup, BLOCK)
        table("1. single Panda, target out of reach (dt 2 ms)", figures, note, "embodik")
    if 2 in scenarios:
        figures, note = random_problems(100 if quick else 300, 3 if quick else 10)
        table(
            "2. random bounded 4-level problems, reused solver", figures, note, "daqp_prioritized"
        )
    if 3 in scenarios:
        figures, note = motion_limits(ticks, warmup)
        table(
            "3. dual Panda moving targets, Panda MotionLimit, 1 kHz", figures, note,
            "wbc_motion_1khz",
        )  # fmt: skip
    if 4 in scenarios:
        duration = episode_duration if episode_duration is not None else (3.0 if quick else 10.0)
        figures, note = episode(duration, episode_dt)
        table(
            "4. g = 9.81 episode (control tick and whole step) vs pink's dual Panda tick",
            figures,
            note,
            "pink_dual_panda_tick",
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python bench/bounded.py", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )  # fmt: skip
    parser.add_argument("--quick", action="store_true", help="fewer ticks and problems")
    parser.add_argument(
        "--scenario", type=int, action="append", choices=SCENARIOS,
        help="run only this scenario (repeatable; all when omitted)",
    )  # fmt: skip
    parser.add_argument("--episode-dt", type=float, default=0.002, help="scenario 4's dt (s)")
    parser.add_argument(
        "--episode-duration", type=float, default=None,
        help="scenario 4's simulated seconds (default: 10, 3 with --quick)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if not 0.0 < args.episode_dt <= 0.002:
        parser.error(f"--episode-dt must be in (0, 0.002] s, got {args.episode_dt:g}")
    if args.episode_duration is not None and not args.episode_duration > 0.0:
        parser.error(f"--episode-duration must be > 0 s, got {args.episode_duration:g}")
    scenarios = tuple(sorted(set(args.scenario))) if args.scenario else SCENARIOS
    print(report(args.quick, scenarios, args.episode_dt, args.episode_duration))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
